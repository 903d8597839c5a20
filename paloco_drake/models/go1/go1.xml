<!--
  Unitree Go1, authored by paloco_drake from the numbers of the Unitree go1_description
  URDF and the MuJoCo Menagerie unitree_go1 model (where they differ, the Menagerie values
  are used: masses, inertias with their principal-axis rotations, joint ranges, the 35.55 N m
  knee torque and the 0.023 m foot radius). Collision geometry is primitive: a trunk box,
  one capsule per thigh and per calf, and a sphere per foot. There are no meshes, so the
  same file loads in MuJoCo (training) and in Drake (evaluation).

  This file is the MJCF subset that Drake's parser reads:
  - Actuators are plain torque motors (gear 1, ctrlrange = the torque limit). The 200 Hz PD
    lives in the Drake PdController system and in the MuJoCo env, both fed by the gains in
    constants.py, so the model carries no controller.
  - Joint armature (reflected rotor inertia, 0.01 kg m^2 in the Menagerie model) is read
    by both simulators: Drake maps it to the joint's reflected inertia. Joint damping and
    friction loss are left at zero: Drake has no joint dry friction, and the paper's
    joint-level damping is the Kd of the PD.
  - condim 3 (point contact with Coulomb friction) on every geom.
  - No collision bitmasks: Drake's parser does not implement contype/conaffinity (it warns).
    Robot-robot collisions are switched off in code by both simulators instead
    (paloco_drake.models.go1.mujoco_spec and paloco_drake.scene), so the robot collides with
    the ground and terrain only, never with itself.
  - Friction is given as one number: Drake ignores (and warns about) torsional and rolling
    friction, and MuJoCo fills them with its defaults.
  - Sensors, terrain, lights and solver options are MuJoCo-only: training/ adds them with MjSpec.
-->
<mujoco model="go1">
  <compiler angle="radian"/>

  <default>
    <geom condim="3" friction="1.0" rgba="0.15 0.15 0.15 1"/>
    <joint type="hinge" limited="true" armature="0.01" damping="0"/>
    <motor gear="1" ctrllimited="true"/>
    <default class="hip">
      <joint axis="1 0 0" range="-0.863 0.863"/>
      <motor ctrlrange="-23.7 23.7"/>
    </default>
    <default class="thigh">
      <joint axis="0 1 0" range="-0.686 4.501"/>
      <motor ctrlrange="-23.7 23.7"/>
      <geom type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.18"/>
    </default>
    <default class="calf">
      <joint axis="0 1 0" range="-2.818 -0.888"/>
      <motor ctrlrange="-35.55 35.55"/>
      <geom type="capsule" size="0.013" fromto="0 0 -0.02 0 0 -0.17"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.023" pos="0 0 -0.213" rgba="0.3 0.3 0.3 1"/>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.4">
      <freejoint name="floating_base"/>
      <inertial pos="0.0223 0.002 -0.0005" quat="-0.00342088 0.705204 0.000106698 0.708996" mass="5.204"
        diaginertia="0.0716565 0.0630105 0.0168101"/>
      <geom name="trunk_collision" type="box" size="0.1881 0.04675 0.057"/>
      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.0049166 0.00762615 -8.865e-05" quat="0.507341 0.514169 0.495027 0.482891" mass="0.68"
          diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="FR_hip_joint" class="hip"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304722 0.019315 -0.0305004" quat="0.65243 -0.0272313 0.0775126 0.753383" mass="1.009"
            diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="FR_thigh_joint" class="thigh"/>
          <geom name="FR_thigh_collision" class="thigh"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357467 0.00511118 0.722592"
              mass="0.195862" diaginertia="0.00149767 0.00148468 3.58427e-05"/>
            <joint name="FR_calf_joint" class="calf"/>
            <geom name="FR_calf_collision" class="calf"/>
            <geom name="FR_foot" class="foot"/>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.0049166 -0.00762615 -8.865e-05" quat="0.482891 0.495027 0.514169 0.507341" mass="0.68"
          diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="FL_hip_joint" class="hip"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304722 -0.019315 -0.0305004" quat="0.753383 0.0775126 -0.0272313 0.65243" mass="1.009"
            diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="FL_thigh_joint" class="thigh"/>
          <geom name="FL_thigh_collision" class="thigh"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357467 0.00511118 0.722592"
              mass="0.195862" diaginertia="0.00149767 0.00148468 3.58427e-05"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf_collision" class="calf"/>
            <geom name="FL_foot" class="foot"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.0049166 0.00762615 -8.865e-05" quat="0.495027 0.482891 0.507341 0.514169" mass="0.68"
          diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="RR_hip_joint" class="hip"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.00304722 0.019315 -0.0305004" quat="0.65243 -0.0272313 0.0775126 0.753383" mass="1.009"
            diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="RR_thigh_joint" class="thigh"/>
          <geom name="RR_thigh_collision" class="thigh"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357467 0.00511118 0.722592"
              mass="0.195862" diaginertia="0.00149767 0.00148468 3.58427e-05"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf_collision" class="calf"/>
            <geom name="RR_foot" class="foot"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.0049166 -0.00762615 -8.865e-05" quat="0.514169 0.507341 0.482891 0.495027" mass="0.68"
          diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="RL_hip_joint" class="hip"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.00304722 -0.019315 -0.0305004" quat="0.753383 0.0775126 -0.0272313 0.65243" mass="1.009"
            diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="RL_thigh_joint" class="thigh"/>
          <geom name="RL_thigh_collision" class="thigh"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00429862 0.000976676 -0.146197" quat="0.691246 0.00357467 0.00511118 0.722592"
              mass="0.195862" diaginertia="0.00149767 0.00148468 3.58427e-05"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf_collision" class="calf"/>
            <geom name="RL_foot" class="foot"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FR_hip_motor" joint="FR_hip_joint" class="hip"/>
    <motor name="FR_thigh_motor" joint="FR_thigh_joint" class="thigh"/>
    <motor name="FR_calf_motor" joint="FR_calf_joint" class="calf"/>
    <motor name="FL_hip_motor" joint="FL_hip_joint" class="hip"/>
    <motor name="FL_thigh_motor" joint="FL_thigh_joint" class="thigh"/>
    <motor name="FL_calf_motor" joint="FL_calf_joint" class="calf"/>
    <motor name="RR_hip_motor" joint="RR_hip_joint" class="hip"/>
    <motor name="RR_thigh_motor" joint="RR_thigh_joint" class="thigh"/>
    <motor name="RR_calf_motor" joint="RR_calf_joint" class="calf"/>
    <motor name="RL_hip_motor" joint="RL_hip_joint" class="hip"/>
    <motor name="RL_thigh_motor" joint="RL_thigh_joint" class="thigh"/>
    <motor name="RL_calf_motor" joint="RL_calf_joint" class="calf"/>
  </actuator>
</mujoco>
