# Sourced by pipeline.sh and baselines.sh: goes to the repository root, activates .venv, restores the carried run
# folders (run_state.sh restore), and defines stage NAME RUN_FOLDER ARGUMENTS..., which runs one training stage into
# RUN_FOLDER: nothing when its policy.pt is there (finished), --resume when it holds a checkpoint (stopped),
# else a new run with ARGUMENTS; the folder is then kept in carried_runs/ (run_state.sh save). Logs go to
# logs/<folder>_<stage>.log; returns the stage's exit status.
stage() {
  local name=$1 dir=$2
  shift 2
  [ -f "$dir/policy.pt" ] && return 0
  local log="logs/$(basename "$dir")_$name.log"
  if ls "$dir"/checkpoint_*.pt > /dev/null 2>&1; then
    python -m training.train "$name" --resume "$dir" --no-progress >> "$log" 2>&1
  else
    python -m training.train "$name" "$@" --run-dir "$dir" --no-progress > "$log" 2>&1
  fi
  local status=$?
  echo "$name $dir stopped $(date) rc=$status"
  # Kept at once: a session's end lays the work tree anew, and the shipping line's run folders were lost that way.
  docs/issue13_generation6/run_state.sh save "$dir"
  return $status
}

cd "$(dirname "${BASH_SOURCE[0]}")/../.." || exit 1
. .venv/bin/activate
out=docs/issue13_generation6
mkdir -p logs
$out/run_state.sh restore
