# Sized for 2 CPU cores: 1024 worlds, a smaller terrain map, and reward weights that earlier CPU training
# runs on this machine found to help a Go1 learn a gait at this scale. Departures from the paper's table (training/env/config.py):
# - base_height -30 with a 0.30 m target (paper -5, 0.28 m in its authors' code): the Kp 20 PD lets the
#   trunk sink to ~0.27 m at rest, and a weak term lets policies crouch;
# - feet_air_time target 0.25 s (paper 0.5 s): the Go1's natural trot at <= 1 m/s swings ~0.25 s;
# - collision -1 on thigh and calf contacts (paper "self collision" -0.001; -1 in its authors' code);
# - dof_acc -2.5e-7 and action_rate -0.01 (the authors' code; paper -1e-7 and -0.005);
# - foot_slip -0.25 (not in the paper): penalizes feet that slide while loaded.
# - tracking_sigma 0.1 (paper 0.25): teachers with the joints randomized set their speed as a multiple of the
#   command (1.07x on the model's joints, 0.68x at damping 2); the narrower kernel made the generation-3
#   teacher walk 1.10 m/s there and 0.91 m/s at damping 2 within 400 iterations (issue 13).
# - foot_end_position 0.1 (paper 0.3): summed over four feet, the paper's weight pays up to 1.2 per second
#   for feet under the hips, more than linear tracking's 1.0; a first cpu run (1024 worlds, 250
#   iterations) settled into standing still with tracking stuck at its standing value.
# - duty_factor_floor -5 below a running duty factor of 0.4 (not in the paper): the first cpu teachers
#   (trained without it) trotted with one front foot down only 32-34 % of the time. (A floor of 0.35 with
#   trot_symmetry 0.5 was tried on the generation-3 teacher: experiments/shipped_policies_fine_tune_chain/generation3.md.)
# - force curriculum: threshold 0.6 (paper 85 %), decided every 10 s: cpu-budget teachers track at
#   0.6-0.7 on terrain with falls counted, so at 0.85 Fmax never left 5 N in the first cpu runs, and a
#   20 s interval is one decision per ~40 iterations.
env:
  noise:
    noise_level: 0.0
  num_envs: 1024
  # The policy's raw action clipped at 10 (legged_gym's, and the config's default, 100): a student rolls out
  # itself, and an early student's large actions enter o_t as its last action, where the teacher labelling it has
  # never seen them and answers with larger ones still. Distilling generation 6's PA-LOCO teacher at 100 went
  # from a behaviour loss of 2.7 to 148 in 32 iterations (episodes from 278 steps down to 55, o_t at its +-100
  # clip); at 10 it fell to 0.46 and the episodes grew to 620 steps. (The teacher's largest action at one step of
  # 1024 walking worlds: 4.3.)
  action_clip: 10.0
  commands:
    # Issue 13's straight walking: a quarter of the commands ask for a zero yaw rate exactly, and the yaw
    # rate term's kernel is narrower (0.1 instead of 0.25 (rad/s)^2); the first cpu policies turned at
    # -0.056 rad/s under a zero yaw command, which cost them under 2 % of the term.
    zero_yaw_rate_probability: 0.25
  domain_randomization:
    # Joints and motors as a real Go1's (issue 13): published Go1 models carry 1-2 N m s/rad of damping and
    # 0.2 N m of friction loss, and policies trained without them fell within seconds on such a model.
    actuators:
      joint_damping: [0.0, 2.5]
      joint_friction: [0.0, 0.3]
      # One damping and one friction draw per world: with a draw per leg, a generation-2 teacher almost never met
      # a robot damped on all four legs (all above 2 N m s/rad: 0.16 % of worlds) and walked at 0.67 m/s there.
      joint_loss_draws: world
      armature: [0.005, 0.02]
      kp_factor: [0.8, 1.2]
      kd_factor: [0.8, 1.2]
      motor_strength: [0.85, 1.15]
      action_delay_probability: 0.5
      # A quarter of the episodes on the model's joints and motors: teachers that drew every range independently
      # met that corner in ~0.5 % of the worlds and walked it at 1.12-1.20 m/s with front duty factors of 0.27-0.35
      # under a 1 m/s command (the gait criteria are measured there).
      model_joint_probability: 0.25
      # The draws reach the teacher and the critic as A_t after S_t: generation-2 teachers that could not see
      # them averaged over them and walked at 1.17 m/s on the model's joints and 0.68 m/s at damping 2 under a
      # 1 m/s command, their actions equally large in both (the joints' time constant (Kd + d) / Kp grows from
      # 0.025 s to 0.125 s at d = 2, and no torque neared its limit).
      observed: true
      # The ranges grow from the model's joints and motors (scale 0) by a fifth at each curriculum check that tracks
      # above 0.6 (training.env.config.ScaleCurriculumConfig): under the full ranges from the start, a teacher trained
      # from scratch stood still (vx 0.000 after 552 iterations), the heavily damped and weak draws making every
      # step cost more than standing.
      range_curriculum:
        start: 0.0
        step: 0.2
        tracking_threshold: 0.6
  perturbation:
    tracking_threshold: 0.6
    curriculum_interval: 10.0
    # Fmax grows only once flat pre-training has ended (not in the paper): the Robust teacher, which cannot
    # sense the forces, tracked at 0.62-0.82 under forces that grew from iteration ~510, never reached the 0.8
    # that ends flat pre-training, and so trained 1000 iterations without the terrain curriculum.
    hold_until_terrain: true
    # Kicks every 10 s (paper 15 s).
    kick_interval: 10.0
    # Each kick also starts a horizontal force pulse of 0.1 s through F_t's path, its impulse uniform up to 40 N s
    # scaled by Fmax / 60 N (not in the paper): the evaluation's 16.6-35 N s hits are 166-350 N for 0.1 s in F_t,
    # where training's constant forces reach 60 N; the velocity kicks this replaces (up to +-1.5 m/s of horizontal trunk
    # velocity per axis, the hits' 1.3-2 m/s jumps) never reached F_t, so E^F and the student's estimate of l^F had
    # never seen a hit.
    kick_max_linear_velocity_xy: 0.0
    pulse_max_impulse_xy: 40.0
    pulse_duration: 0.1
  terrain:
    # Stair risers and block edges 2.5 cm wide instead of 10 cm (the height field's riser is a ramp one sample
    # wide): on the 10 cm map a 5 cm step is a 27 degree ramp that a foot slides up, and the generation-5 PA-LOCO
    # policy that climbs 5 cm MuJoCo stairs in 97 % of 32 worlds at 0.1 m reached the top in 66 % at 0.025 m,
    # 44 % at 0.02 m and 2 of 10 in Drake, whose risers are vertical (experiments/shipped_policies_fine_tune_chain/generation6.md). The
    # rough tiles keep their 0.1 m noise. Costs 31 % of the env's steps/s on the tiles (14.9k -> 10.3k).
    horizontal_resolution: 0.025
    roughness_resolution: 0.1
    # A world that falls while its episode's constant force acts keeps its level (not in the paper, whose rule
    # demotes every fall): with Fmax at 60 N, 73 % of a generation-5 teacher's falls came inside the force window
    # (35 % of an episode), and its mean level fell from 0.93 to 0.59 in 250 iterations; 120 iterations with this
    # rule took it from 0.59 to 1.00 (experiments/shipped_policies_fine_tune_chain/generation5.md).
    keep_level_after_pushed_falls: true
    num_levels: 6
    num_columns: 12
    # The student and the residual take the teacher's terrain levels, and for 300 s of simulated time (~625
    # student iterations, more than either stage's budget here) no world is demoted while promotions go on: the
    # new policy learns on the teacher's terrain instead of undoing it with its early falls. A 60 s hold let the
    # generation-4 student's mean level fall from 0.56 to 0.25 after it (experiments/shipped_policies_fine_tune_chain/generation4.md).
    warm_start_hold: 300.0
    # Flat pre-training ends at a finished-episode tracking of 0.6 (default 0.8), as the force curriculum's
    # threshold: with the joints randomized the weakest draws (2.5 N m s/rad of damping is 25 N m at 10 rad/s,
    # more than the 23.7 N m torque limit) pull the mean down, and a fine-tuned PA-LOCO teacher tracked at
    # 0.59-0.64 for 250 iterations of flat pre-training.
    flat_tracking_threshold: 0.6
    # The tiles come one check after the actuator ranges and the shaping weights are full, so that a new policy meets
    # one new difficulty at a time.
    flat_until_curricula_complete: true
  rewards:
    base_height_target: 0.30
    tracking_sigma: 0.1
    yaw_rate_tracking_sigma: 0.1
    # The curricula keep scoring episodes with the paper's kernel, the one their thresholds were set for: scored
    # with the reward's 0.1, the generation-3 teacher's terrain level fell from 0.92 to 0.37 (experiments/shipped_policies_fine_tune_chain/generation4.md).
    curriculum_tracking_sigma: 0.25
    feet_air_time_target: 0.25
    weights:
      tracking_lin_vel: 1.0
      tracking_ang_vel: 0.5
      lin_vel_z: -2.0
      ang_vel_xy: -0.05
      orientation: -1.0
      base_height: -30.0
      dof_acc: -2.5e-7
      torques: -2.0e-4
      action_rate: -0.01
      collision: -1.0
      feet_air_time: 1.0
      foot_end_position: 0.1
      dof_pos_limits: -1.0
      foot_slip: -0.25
      duty_factor_floor: -5.0
    # Gait-style terms that make a step cost more than standing (or, foot_end_position, pay for feet under the hips
    # as standing has them) come in with tracking, a fifth at each check above 0.6, from none: a new policy first
    # learns that moving pays.
    shaping_terms: [foot_end_position, duty_factor_floor, foot_slip, action_rate, dof_acc, torques]
    shaping_curriculum:
      start: 0.0
      step: 0.2
      tracking_threshold: 0.6
teacher:
  # The controlled replication's budget (experiments/controlled_replication/README.md): nine lines of teacher,
  # student (and residual) in about 20 hours of this 2-core machine; a run can be resumed with more.
  iterations: 1200
  checkpoint_interval: 50
  networks:
    # Leaner than the paper's [512, 256, 128]: on 2 cores the update step is a large share of an
    # iteration, and [256, 128, 64] learned a clean trot on this machine within the flat budget.
    actor_hidden: [256, 128, 64]
    critic_hidden: [256, 128, 64]
    # The terrain encoder is the largest network after the critic; [128, 64] halves its cost.
    terrain_encoder_hidden: [128, 64]
  ppo:
    # On 2 cores the PPO update is half of an iteration; 3 epochs instead of 5 buy ~40 % more samples
    # per second, which wins on wall-clock here.
    num_learning_epochs: 3
    # Every mini-batch with its left-right mirror (training.algorithms.symmetry; not in the paper): teachers
    # trained without it turned at -0.03 rad/s under a zero yaw-rate command, their front duty factors 0.35
    # right and 0.48 left. The mirror loss pulls an asymmetric policy towards its mirror image directly:
    # augmentation alone barely moves one, since a mirrored sample's PPO ratio is near 0 until the policy is
    # nearly symmetric (fine-tuning the generation-4 teacher with augmentation alone, the mirror loss rose from
    # 2.1 to 4.0 in 118 iterations, against a mean squared action of 3.3).
    mirror_augmentation: true
    # 1.0, not 0.1: at 0.1 the generation-6 teacher's mirror loss rose from 0.23 to 0.45 over 300 iterations on the
    # steep-riser map and it turned at +0.111 rad/s under a zero yaw command; 60 iterations at 1.0 took the loss to
    # 0.013 and the yaw rate to +0.001 rad/s, and its speed from 0.93 to 1.03 m/s (experiments/shipped_policies_fine_tune_chain/generation6.md).
    mirror_loss_coefficient: 1.0
student:
  # Distillation is supervised and cheap per sample next to the 1024-world rollout with H_t; 250 iterations (the
  # shipped students', and the replication's budget) is ~6 M samples. pi^S takes the teacher's shape (the cpu
  # teacher's [256, 128, 64]).
  iterations: 250
  # Leaner than the paper's E^H [1024, 512, 256]: its first layer (2250 x 1024 = 2.3 M weights) would be most of
  # a student update on 2 cores; [512, 256, 128] keeps three layers at half the width (1.2 M weights in the
  # first). Expect a somewhat larger latent imitation error than with the paper's E^H.
  history_hidden: [512, 256, 128]
  # One gradient step per time step of the rollout (the authors' code sums 4): 24 instead of 6 Adam steps per
  # iteration for about the same compute, since the cpu budget is ~300 iterations, not the paper's 6000.
  gradient_length: 1
  # Each mini-batch with its left-right mirror, labelled with the mirror of the teacher's actions (not in the
  # paper): generation 6's student, distilled without it from a teacher that walks straight (+0.002 m/s sideways),
  # stepped left at +0.029 m/s on flat ground and +0.066 on stairs, and walked off the side of Drake's stairs.
  mirror_augmentation: true
residual:
  # The replication's budget; the shipped residual trained 400.
  iterations: 250
  # The critic is the teacher's (its shape too) when the student run names a teacher run; this is only
  # the fallback shape, the cpu teacher's.
  critic_hidden: [256, 128, 64]
  ppo:
    num_learning_epochs: 3
    # As the teacher's: the residual may correct a student that is not quite symmetric.
    mirror_augmentation: true
