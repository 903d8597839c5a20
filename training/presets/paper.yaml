# The paper's setting: 4096 worlds, its reward table (training/config.py defaults), terrain tiles after
# flat pre-training. Every other value is the default of training/config.py.
env:
  num_envs: 4096
teacher:
  iterations: 6000
