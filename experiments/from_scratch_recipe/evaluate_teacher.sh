#!/usr/bin/env bash
# The recipe teacher's checks: its gait on the model's joints and under the preset's ranges, the joystick's command
# range, and its force channel intact against blinded at the impact protocol and under a constant side force.
#   bash experiments/from_scratch_recipe/evaluate_teacher.sh RUN_FOLDER OUT_FOLDER [CHECKPOINT]
# Each figure is one JSON line in OUT_FOLDER/<case>.json; the policy evaluated is OUT_FOLDER/teacher.pt (exported from
# the run's newest checkpoint, or CHECKPOINT).
set -euo pipefail
run=${1:?usage: evaluate_teacher.sh RUN_FOLDER OUT_FOLDER [CHECKPOINT]}
out=${2:?usage: evaluate_teacher.sh RUN_FOLDER OUT_FOLDER [CHECKPOINT]}
mkdir -p "$out"
run=$(realpath "$run"); out=$(realpath "$out"); checkpoint=${3:+$(realpath "$3")}
cd "$(dirname "$0")/../.."  # training/ runs from the repository root
if [ -n "$checkpoint" ]; then
  python -m training.export --run "$run" --checkpoint "$checkpoint" --out "$out/teacher.pt"
else
  python -m training.export --run "$run" --out "$out/teacher.pt"
fi
policy="$out/teacher.pt"
evaluate() { local name=$1; shift; python -m training.evaluate --policy "$policy" --json "$@" > "$out/$name.json"; echo "$name: $(head -c 240 "$out/$name.json")"; }
evaluate flat --num-envs 64 --duration 10
evaluate flat_actuators_training --num-envs 64 --duration 10 --actuators training
for command in "0.5 0 0" "-0.5 0 0" "-1 0 0" "0 0.5 0" "0 -1 0" "0 0 0.5" "0 0 1" "0 0 -1"; do
  evaluate "command_${command// /_}" --num-envs 32 --duration 10 --command $command
done
for impulse in 16.6 25.5; do
  evaluate "impact_${impulse/./_}" --lateral-impulse "$impulse" --trials 50
  evaluate "impact_${impulse/./_}_blind_force" --lateral-impulse "$impulse" --trials 50 --blind force
done
evaluate side_force_40 --num-envs 32 --duration 12 --constant-force 0 40 0 --force-window 3 12
evaluate side_force_40_blind_force --num-envs 32 --duration 12 --constant-force 0 40 0 --force-window 3 12 --blind force
