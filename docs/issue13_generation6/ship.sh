#!/bin/bash
# ship.sh [TARGET [NAME...]]: generation 6's policies into TARGET (default paloco_drake/policies), as the package
# ships them: NAME.pt, NAME.yaml (its run's config), NAME_curves.png/.csv (analysis.training_curves of its run) and
# NAME_eval_CASE.json (its suite; the target's older NAME_eval_* files are removed first). NAMEs default to all
# seven: the PA-LOCO line from ship_mirror/ (pipeline_ship_mirror.sh), SEFA and Robust from ship/ (baselines.sh).
# Nothing is copied unless every named policy has its file, its flat suite case and its run folder.
# PALOCO_RESIDUAL=N: paloco is the longer residual stage's export at iteration N (experiments/residual_longer/,
# run runs/residual/paloco_gen6r, whose newest checkpoint must be N so that its config and curves are the weights')
# instead of ship_mirror/paloco (100 iterations).
cd "$(dirname "$0")/../.." || exit 1
. .venv/bin/activate
g=docs/issue13_generation6
target=${1:-paloco_drake/policies}
shift
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(paloco mefa paloco_teacher sefa robust sefa_teacher robust_teacher)
declare -A prefix=(
  [paloco]=$g/ship_mirror/paloco [mefa]=$g/ship_mirror/mefa [paloco_teacher]=$g/ship_mirror/paloco_teacher
  [sefa]=$g/ship/sefa [robust]=$g/ship/robust [sefa_teacher]=$g/ship/sefa_teacher [robust_teacher]=$g/ship/robust_teacher
)
declare -A run=(
  [paloco]=runs/residual/paloco_gen6u [mefa]=runs/student/paloco_gen6u [paloco_teacher]=runs/teacher/paloco_gen6u
  [sefa]=runs/student/sefa_gen6 [robust]=runs/student/robust_gen6 [sefa_teacher]=runs/teacher/sefa_gen6
  [robust_teacher]=runs/teacher/robust_gen6
)
if [ -n "$PALOCO_RESIDUAL" ]; then
  [[ $PALOCO_RESIDUAL =~ ^[1-9][0-9]*$ ]] ||
    { echo "ship.sh: PALOCO_RESIDUAL must be a positive whole number, got '$PALOCO_RESIDUAL'" >&2; exit 2; }
  prefix[paloco]=$g/experiments/residual_longer/paloco_residual_$PALOCO_RESIDUAL
  run[paloco]=runs/residual/paloco_gen6r
fi
[ -d "$target" ] || { echo "ship.sh: target folder $target not found" >&2; exit 2; }
$g/run_state.sh restore
missing=()
for name in "${names[@]}"; do
  [ -n "${prefix[$name]}" ] || { echo "ship.sh: no policy named $name; known: ${!prefix[*]}" >&2; exit 2; }
  for file in "${prefix[$name]}.pt" "${prefix[$name]}_eval_flat.json" "${run[$name]}/config.yaml"; do
    [ -f "$file" ] || missing+=("$file")
  done
  ls "${run[$name]}"/events.out.tfevents.* > /dev/null 2>&1 || missing+=("${run[$name]}/events.out.tfevents.*")
done
if [ -n "$PALOCO_RESIDUAL" ] && [[ " ${names[*]} " == *" paloco "* ]]; then
  newest=$(ls "${run[paloco]}"/checkpoint_*.pt 2> /dev/null | sort | tail -1)
  [ "$newest" = "${run[paloco]}/checkpoint_$(printf %06d "$PALOCO_RESIDUAL").pt" ] ||
    { echo "ship.sh: ${run[paloco]}'s newest checkpoint is ${newest:-none}, not iteration $PALOCO_RESIDUAL" >&2; exit 2; }
fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "ship.sh: nothing shipped; missing: ${missing[*]}" >&2
  exit 2
fi
curves=$(mktemp -d)
trap 'rm -rf "$curves"' EXIT
# The curves first, so that a failure there leaves the target as it was.
for name in "${names[@]}"; do
  mkdir "$curves/$name"
  python -m analysis.training_curves "${run[$name]}" --out "$curves/$name" > /dev/null || exit 1
done
for name in "${names[@]}"; do
  source=${prefix[$name]}
  rm -f "$target/${name}"_eval_*.json
  cp "$source.pt" "$target/$name.pt"
  for file in "${source}"_eval_*.json; do
    cp "$file" "$target/${name}_eval_${file#"${source}"_eval_}"
  done
  cp "${run[$name]}/config.yaml" "$target/$name.yaml"
  base=$(basename "${run[$name]}")
  cp "$curves/$name/${base}_curves.png" "$target/${name}_curves.png"
  cp "$curves/$name/${base}_curves.csv" "$target/${name}_curves.csv"
  echo "shipped $name from $source (run ${run[$name]})"
done
