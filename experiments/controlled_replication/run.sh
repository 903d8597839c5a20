#!/usr/bin/env bash
# The controlled replication's queue: the three lines from scratch over three seeds, one run at a time, each with
# training.pipeline under the cpu preset (one config and one budget per stage for every line), and each finished line's
# evaluations (evaluate_line.sh) before the next line trains. Seed-major, so that a stopped queue always has whole
# seeds of every line before the next seed starts. Training and evaluation are resumable, so the same command
# continues the queue where it stopped (a finished line and its existing evaluation files are skipped in seconds).
#   nohup bash experiments/controlled_replication/run.sh > logs/controlled_replication.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
for seed in ${SEEDS:-0 1 2}; do
  for variant in paloco sefa robust; do
    python -m training.pipeline --variant "$variant" --seed "$seed" --preset cpu \
      --out "experiments/controlled_replication/lines/${variant}_seed${seed}" --no-progress
    # An evaluation that fails is logged and the queue trains on (the same command later evaluates what is missing).
    bash experiments/controlled_replication/evaluate_line.sh "$variant" "$seed" \
      || echo "run.sh: the evaluations of ${variant} seed ${seed} stopped with an error (above); training goes on" >&2
  done
done
