#!/bin/bash
# run.sh [MORE_ITERATIONS]: does a longer residual stage win back the student's speed on damped joints (issue 13's
# damping target: >= 0.85 m/s at damping 2 + friction 0.2; the shipped mirror line's 100-iteration residual makes
# 0.786 on its student's 0.783)? The mirror line's residual run (runs/residual/paloco_gen6u, carried) is copied to
# runs/residual/paloco_gen6r and resumed MORE_ITERATIONS (default 200) further with its own config (the cpu
# preset's residual budget is 1000), then its newest checkpoint is exported
# (paloco_residual_<iteration>.pt) and evaluated on flat ground, on damped joints and under the 16.6 N s hit, into
# this folder. Resumable: a stopped run continues (SIGTERM checkpoints it).
cd "$(dirname "$0")/../../../.." || exit 1
. .venv/bin/activate
here=docs/issue13_generation6/experiments/residual_longer
source=runs/residual/paloco_gen6u
run=runs/residual/paloco_gen6r
more=${1:-200}
[[ $more =~ ^[1-9][0-9]*$ ]] || { echo "run.sh: MORE_ITERATIONS must be a positive whole number, got '$more'" >&2; exit 2; }
docs/issue13_generation6/run_state.sh restore
if [ ! -d $run ]; then
  [ -f $source/checkpoint_000100.pt ] || { echo "run.sh: $source has no checkpoint_000100.pt" >&2; exit 2; }
  mkdir -p $run && cp -r $source/config.yaml $source/train.log $source/git $source/events.out.tfevents.* \
    $source/checkpoint_000100.pt $run/
  python -m training.train residual --resume $run --iterations "$more" --no-progress >> $run/stage.log 2>&1
else
  # A stopped run goes on to its target; a finished one is taken MORE_ITERATIONS further.
  newest=$(ls $run/checkpoint_*.pt | sort | tail -1)
  target=$(sed -n 's/^target_iterations: //p' $run/config.yaml)
  if [ "$((10#$(basename "$newest" .pt | sed 's/checkpoint_//')))" -ge "$target" ]; then
    python -m training.train residual --resume $run --iterations "$more" --no-progress >> $run/stage.log 2>&1
  else
    python -m training.train residual --resume $run --no-progress >> $run/stage.log 2>&1
  fi
fi
status=$?
docs/issue13_generation6/run_state.sh save $run
[ $status -eq 0 ] || exit $status
# Named by the run's newest iteration, so that each continuation keeps its own figures.
newest=$(ls $run/checkpoint_*.pt | sort | tail -1)
iteration=$((10#$(basename "$newest" .pt | sed 's/checkpoint_//')))
python -m training.export --run $run --out $here/paloco_residual_$iteration.pt || exit 1
python -m training.evaluation.suite --policy $here/paloco_residual_$iteration.pt --out $here \
  --cases flat flat_damping_2_friction_0_2 impact_16_6
