#!/usr/bin/env bash
# One finished line's evaluations, into evaluations/LINE/seed_S/ as analysis.paper's `seeds` experiment reads them:
# - each deployable policy of the line (sefa and robust: the student; paloco: the student as mefa and the residual as
#   paloco): training.evaluation.suite's cases, its ship check (training.evaluation.ship_check: the shipped policies'
#   regressions, NAME_ship_check.json), and the Drake pendulum at 2.2 and 4.6 kg (50 trials each);
# - the line's teacher: the impact protocol at 16.6 and 25.5 N s intact and with each of its privileged channels
#   blinded (training.evaluate --blind), the same 50 trials, so that `python -m training.evaluation.paired` compares
#   them trial by trial; and a 40 N side force intact and force-blinded for the teachers that sense forces.
# The policies evaluated are exported from the line's run folders into evaluations/LINE/seed_S/policies/ (ignored by
# git: the run folders make them again). A case whose file exists is skipped, so the script resumes.
#   bash experiments/controlled_replication/evaluate_line.sh VARIANT SEED
set -euo pipefail
variant=${1:?usage: evaluate_line.sh paloco|sefa|robust SEED}; seed=${2:?usage: evaluate_line.sh VARIANT SEED}
case "$variant" in paloco|sefa|robust) ;; *) echo "evaluate_line.sh: unknown variant '$variant' (paloco, sefa, robust)" >&2; exit 2;; esac
cd "$(dirname "$0")/../.."
here=experiments/controlled_replication
line="$here/lines/${variant}_seed${seed}"
last_stage=student; [ "$variant" = paloco ] && last_stage=residual
if [ ! -f "$line/$last_stage/policy.pt" ]; then
  echo "evaluate_line.sh: $line is not a finished line (no $last_stage/policy.pt); run $here/run.sh first" >&2; exit 2
fi

export_policy() {  # stage, file
  [ -f "$2" ] || python -m training.export --run "$line/$1" --out "$2"
}
failed=0
save() {  # file, command...: the command's JSON line into file, unless the file exists; a failure is named, the
  # other cases still run, and the script exits 1 at the end (the same command later runs what is missing)
  local file=$1; shift
  [ -s "$file" ] && return 0
  if "$@" > "$file.partial"; then
    mv "$file.partial" "$file"; echo "$file: $(head -c 200 "$file")"
  else
    rm -f "$file.partial"; failed=1; echo "evaluate_line.sh: $file was not written (its command failed, above)" >&2
  fi
}
ship_check() {  # name, folder, policy: the ship check's JSON line (exit status 1 with that line is its verdict)
  local file="$2/${1}_ship_check.json" status=0
  [ -s "$file" ] && return 0
  python -m training.evaluation.ship_check --policy "$3" --name "$1" --suite "$2" --json > "$file.partial" || status=$?
  # A crash exits 1 too, but writes no verdict: only a line with "passed" in it is one.
  if [ "$status" -gt 1 ] || ! grep -q '"passed": ' "$file.partial"; then
    rm -f "$file.partial"; failed=1; echo "evaluate_line.sh: the ship check of $1 stopped (status $status)" >&2
    return 0
  fi
  mv "$file.partial" "$file"; echo "$file: $(head -c 200 "$file")"
}
deployable() {  # name, stage
  local name=$1 folder="$here/evaluations/$1/seed_${seed}"
  mkdir -p "$folder/policies"
  local policy="$folder/policies/$name.pt"
  export_policy "$2" "$policy"
  python -m training.evaluation.suite --policy "$policy" --name "$name" --out "$folder"
  ship_check "$name" "$folder" "$policy"
  for mass in 2.2 4.6; do
    save "$folder/${name}_eval_drake_pendulum_${mass/./_}.json" python -m paloco_drake.evaluate --policy "$policy" \
      --protocol pendulum --pendulum-mass "$mass" --trials 50 --json
  done
}
teacher_ablations() {  # name (the line's folder), channels...
  local name=$1 folder="$here/evaluations/$1/seed_${seed}"; shift
  mkdir -p "$folder/policies"
  local policy="$folder/policies/${name}_teacher.pt"
  export_policy teacher "$policy"
  local prefix="$folder/${name}_teacher_eval"
  for impulse in 16.6 25.5; do
    local case="impact_${impulse/./_}"
    save "${prefix}_${case}.json" python -m training.evaluate --policy "$policy" --lateral-impulse "$impulse" \
      --trials 50 --json
    for channel in "$@"; do
      save "${prefix}_${case}_blind_${channel}.json" python -m training.evaluate --policy "$policy" \
        --lateral-impulse "$impulse" --trials 50 --blind "$channel" --json
    done
  done
  if [ "$variant" != robust ]; then
    save "${prefix}_side_force_40.json" python -m training.evaluate --policy "$policy" --num-envs 32 --duration 12 \
      --constant-force 0 40 0 --force-window 3 12 --json
    save "${prefix}_side_force_40_blind_force.json" python -m training.evaluate --policy "$policy" --num-envs 32 \
      --duration 12 --constant-force 0 40 0 --force-window 3 12 --blind force --json
  fi
}

case "$variant" in
  paloco) deployable mefa student; deployable paloco residual; teacher_ablations paloco force terrain state ;;
  sefa) deployable sefa student; teacher_ablations sefa force terrain state ;;
  robust) deployable robust student; teacher_ablations robust terrain state ;;
esac
exit "$failed"
