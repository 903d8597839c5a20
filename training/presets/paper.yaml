# The paper's setting: 4096 worlds, its reward table (training/config.py defaults), terrain tiles after
# flat pre-training. Every other value is the default of training/config.py.
# Its scale is one GPU's: 4096 worlds a process, 6000 iterations a stage (about 590 M steps). On the CPU path
# (C MuJoCo, 13k samples/s on 2 cores) one stage takes about 13 hours; with MuJoCo Warp on a GPU:
#   python -m training.train teacher --preset paper --backend warp --device cuda --run-dir runs/teacher/paper
# and on N GPUs of one machine (4096 worlds on each, gradients averaged):
#   torchrun --nproc-per-node N -m training.train teacher --preset paper --backend warp --device cuda \
#       --run-dir runs/teacher/paper_xN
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
