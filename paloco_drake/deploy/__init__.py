"""Deploy a policy file on a Go1 through the LCM bridge that Go1 labs run on the robot.

- ``messages``: the bridge's channels and messages (lcm-gen classes of ``lcmtypes/*.lcm``), checked decoding,
  and the motor-order and quaternion conventions against the project's constants;
- ``safety``: the safety state machine (damping, stand-up, walking) and its checks;
- ``controller``: the controller Diagram (the evaluation's policy systems between LCM subscribers and a publisher);
- ``sim_robot``: a simulated Go1 behind the same messages (``python -m paloco_drake.deploy.sim_robot``);
- ``message_log``: every message in and out as an LCM log file;
- ``python -m paloco_drake.deploy --policy paloco``: the controller, at real time.
"""
