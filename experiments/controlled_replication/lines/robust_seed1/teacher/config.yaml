stage: teacher
variant: robust
env:
  num_envs: 1024
  seed: 1
  episode_length: 20.0
  spawn_height: 0.4
  spawn_random_yaw: true
  action_clip: 10.0
  physics:
    time_step: 0.005
    decimation: 4
    cone: pyramidal
    impratio: 10.0
    solver_iterations: 20
    solver_tolerance: 1.0e-08
    line_search_iterations: 20
    num_threads: 2
    backend: mujoco
    device: cpu
    arrays: auto
    warp_contacts_per_world: 32
    warp_constraints_per_world: 192
  commands:
    lin_vel_x:
    - -1.0
    - 1.0
    lin_vel_y:
    - -1.0
    - 1.0
    ang_vel_z:
    - -1.0
    - 1.0
    resampling_time: 10.0
    zero_yaw_rate_probability: 0.25
    turn_in_place_probability: 0.0
    heading_hold_probability: 0.0
    heading_target_range: 0.0
  domain_randomization:
    added_mass:
    - -1.0
    - 1.0
    com_displacement:
    - -0.03
    - 0.03
    friction:
    - 0.25
    - 1.5
    resample_on_reset: false
    actuators:
      joint_damping:
      - 0.0
      - 2.5
      abduction_damping_factor: 0.5
      joint_friction:
      - 0.0
      - 0.3
      joint_loss_draws: world
      armature:
      - 0.005
      - 0.02
      kp_factor:
      - 0.8
      - 1.2
      kd_factor:
      - 0.8
      - 1.2
      motor_strength:
      - 0.85
      - 1.15
      action_delay_probability: 0.5
      model_joint_probability: 0.25
      observed: true
      range_curriculum:
        start: 0.0
        step: 0.2
        tracking_threshold: 0.6
  noise:
    noise_level: 1.0
    height_noise: 0.1
    force_noise: 2.0
  perturbation:
    window:
    - 0.6
    - 0.95
    max_force_xy_start: 5.0
    max_force_xy_limit: 60.0
    max_force_xy_increment: 3.0
    force_z: 10.0
    tracking_threshold: 0.6
    curriculum_interval: 10.0
    hold_until_terrain: true
    kick_interval: 10.0
    kick_max_angular_velocity:
    - 2.5
    - 2.5
    - 2.5
    kick_max_linear_velocity_xy: 0.0
    pulse_max_impulse_xy: 40.0
    pulse_duration: 0.1
  terrain:
    mode: flat_then_curriculum
    num_levels: 6
    num_columns: 12
    tile_size: 8.0
    horizontal_resolution: 0.025
    border: 8.0
    proportions:
      rough_flat: 0.1
      smooth_slope: 0.1
      rough_slope: 0.25
      stairs_up: 0.2
      stairs_down: 0.2
      discrete_obstacles: 0.15
    max_initial_level: 2
    roughness:
    - 0.01
    - 0.05
    roughness_resolution: 0.1
    slope:
    - 0.0
    - 0.4
    step_height:
    - 0.03
    - 0.15
    step_width: 0.31
    stair_risers: ramp
    obstacle_height:
    - 0.03
    - 0.15
    platform_size: 3.0
    spawn_jitter: 1.0
    promote_tracking: 0.8
    demote_tracking: 0.5
    flat_tracking_threshold: 0.6
    flat_until_curricula_complete: true
    keep_level_after_pushed_falls: true
    warm_start_hold: 300.0
  rewards:
    weights:
      tracking_lin_vel: 1.0
      tracking_ang_vel: 0.5
      lin_vel_z: -2.0
      ang_vel_xy: -0.05
      orientation: -1.0
      base_height: -30.0
      dof_acc: -2.5e-07
      torques: -0.0002
      action_rate: -0.01
      collision: -1.0
      feet_air_time: 1.0
      foot_end_position: 0.1
      dof_pos_limits: -1.0
      foot_slip: -0.25
      duty_factor_floor: -5.0
    tracking_sigma: 0.1
    yaw_rate_tracking_sigma: 0.1
    curriculum_tracking_sigma: 0.25
    base_height_target: 0.3
    feet_air_time_target: 0.25
    air_time_while_turning: false
    foot_end_sigma: 0.02
    soft_dof_pos_limit: 0.95
    contact_force_threshold: 1.0
    duty_factor_floor: 0.4
    foot_clearance_target: 0.07
    duty_factor_time_constant: 1.0
    hit_heading_window: 5.0
    only_positive_total: true
    shaping_terms:
    - foot_end_position
    - duty_factor_floor
    - foot_slip
    - action_rate
    - dof_acc
    - torques
    shaping_curriculum:
      start: 0.0
      step: 0.2
      tracking_threshold: 0.6
teacher:
  iterations: 1200
  checkpoint_interval: 50
  ppo:
    num_steps_per_env: 24
    num_learning_epochs: 3
    num_mini_batches: 4
    clip_param: 0.2
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.01
    learning_rate: 0.001
    schedule: adaptive
    desired_kl: 0.01
    max_grad_norm: 1.0
    use_clipped_value_loss: true
    init_noise_std: 1.0
    mirror_augmentation: true
    mirror_loss_coefficient: 1.0
  networks:
    actor_hidden:
    - 256
    - 128
    - 64
    critic_hidden:
    - 256
    - 128
    - 64
    terrain_encoder_hidden:
    - 128
    - 64
    state_encoder_hidden:
    - 64
    - 32
    force_encoder_hidden:
    - 64
    - 32
    single_encoder_hidden:
    - 256
    - 128
init_from: null
critic_warmup_iterations: null
target_iterations: 1200
