# The paper's setting: 4096 worlds, its reward table (training/config.py defaults), terrain tiles after
# flat pre-training. Every other value is the default of training/config.py.
env:
  num_envs: 4096
teacher:
  iterations: 6000
student:
  # The authors' distillation: lr 1e-4 x 0.995^(updates / 10), MSE on actions plus latents, E^H [1024, 512, 256].
  iterations: 6000
  history_hidden: [1024, 512, 256]
residual:
  # R [256, 128, 64] on (o_t, l_t), PPO as the teacher's; the critic starts from the teacher run's.
  iterations: 6000
  residual_hidden: [256, 128, 64]
