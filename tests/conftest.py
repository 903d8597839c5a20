import os

# rsl_rl imports GitPython, which fails on a machine without git unless told to stay quiet.
os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
