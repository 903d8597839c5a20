# Seconds, not minutes: a handful of worlds, short episodes, a tiny terrain map on from the start.
env:
  num_envs: 16
  episode_length: 2.0
  physics:
    num_threads: 1
  commands:
    resampling_time: 1.0
  perturbation:
    curriculum_interval: 1.0
    kick_interval: 1.5
  terrain:
    mode: curriculum
    num_levels: 2
    num_columns: 6
    tile_size: 4.0
    border: 2.0
    platform_size: 1.5
    max_initial_level: 1
teacher:
  iterations: 2
  checkpoint_interval: 1
  ppo:
    num_steps_per_env: 4
    num_learning_epochs: 1
    num_mini_batches: 1
  networks:
    actor_hidden: [32, 16]
    critic_hidden: [32, 16]
    terrain_encoder_hidden: [16]
    state_encoder_hidden: [8]
    force_encoder_hidden: [8]
    single_encoder_hidden: [16]
student:
  iterations: 2
  checkpoint_interval: 1
  num_steps_per_env: 4
  gradient_length: 2
  history_hidden: [32, 16]
residual:
  iterations: 2
  checkpoint_interval: 1
  residual_hidden: [16, 8]
  critic_hidden: [32, 16]
  ppo:
    num_steps_per_env: 4
    num_learning_epochs: 1
    num_mini_batches: 1
