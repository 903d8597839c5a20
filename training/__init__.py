"""Training in the batched MuJoCo environment: ``python -m training.<entry>`` from the repository root."""

import os

# rsl_rl imports GitPython, which refuses to import on a machine without git unless told to stay quiet.
os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
