import os

# rsl_rl imports GitPython, which fails on a machine without git unless told to stay quiet.
os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

import torch  # noqa: E402

# The suite's closed-loop runs infer small batches (16 worlds, or one robot in Drake) while MuJoCo's batch
# threads and other processes share the two cores: torch's intra-op threads then spin against them (measured
# here under load: 96 ms a policy call of 16 worlds with 2 threads, 2.2 ms with 1).
torch.set_num_threads(1)
