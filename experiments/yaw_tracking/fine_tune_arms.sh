#!/usr/bin/env bash
# What sets how fast the recipe's teacher turns? Fine-tunes of the recipe's PA-LOCO teacher
# (experiments/controlled_replication/lines/paloco_seed0, checkpoint 1200, its curricula at their state there), the same seed
# and budget, each differing from the cpu preset in one respect (ARMS below), then the joystick's yaw commands and the
# flat walk for each. A finished arm (its policy.pt) and an existing evaluation file are skipped.
#   bash experiments/yaw_tracking/fine_tune_arms.sh WORK_FOLDER [ITERATIONS] [ARM ...]
set -euo pipefail
work=$(realpath -m "${1:?usage: fine_tune_arms.sh WORK_FOLDER [ITERATIONS] [ARM ...]}"); iterations=${2:-100}
shift $(( $# >= 2 ? 2 : 1 ))
arms=("$@"); [ ${#arms[@]} -gt 0 ] || arms=(control yaw_weight_1 turn_in_place)
here=$(realpath "$(dirname "$0")"); cd "$here/../.."
start=experiments/controlled_replication/lines/paloco_seed0/teacher/checkpoint_001200.pt
mkdir -p "$work" "$here/evaluations"
preset() {  # arm -> its preset file (the cpu preset with one change)
  case "$1" in
    control) cp training/presets/cpu.yaml "$work/control.yaml" ;;
    # The yaw-rate term weighted as the linear one.
    yaw_weight_1) sed 's/^      tracking_ang_vel: 0.5$/      tracking_ang_vel: 1.0/' training/presets/cpu.yaml > "$work/$1.yaml"
      grep -q "tracking_ang_vel: 1.0" "$work/$1.yaml" ;;
    # A tenth of the commands turn in place, and the air-time term pays for stepping under them.
    turn_in_place) sed -e 's/^    zero_yaw_rate_probability: 0.25$/    zero_yaw_rate_probability: 0.25\n    turn_in_place_probability: 0.1/' \
        -e 's/^    feet_air_time_target: 0.25$/    feet_air_time_target: 0.25\n    air_time_while_turning: true/' \
        training/presets/cpu.yaml > "$work/$1.yaml"
      grep -q "turn_in_place_probability: 0.1" "$work/$1.yaml"; grep -q "air_time_while_turning: true" "$work/$1.yaml" ;;
    # A fifth of the entropy bonus: the teacher's action noise grew from 0.75 to 0.93 (std) over its last 900 iterations.
    entropy_0_002) sed '0,/^  ppo:$/s//  ppo:\n    entropy_coef: 0.002/' training/presets/cpu.yaml > "$work/$1.yaml"
      grep -q "entropy_coef: 0.002" "$work/$1.yaml" ;;
    *) echo "fine_tune_arms.sh: unknown arm '$1'" >&2; exit 2 ;;
  esac
}
for arm in "${arms[@]}"; do
  preset "$arm"
  if [ ! -e "$work/$arm/policy.pt" ]; then
    rm -rf "$work/$arm"
    python -m training.train teacher --variant paloco --init-from "$start" --preset "$work/$arm.yaml" \
      --iterations "$iterations" --seed 7 --run-dir "$work/$arm" --no-progress > "$work/$arm.log" 2>&1
    python -m training.export --run "$work/$arm" --out "$work/$arm/policy.pt"
  fi
  for command in "0 0 0.5" "0 0 1" "0 0 -1" "1 0 0.5" "1 0 0"; do
    file="$here/evaluations/${arm}_command_${command// /_}.json"
    [ -s "$file" ] || python -m training.evaluate --policy "$work/$arm/policy.pt" --json --num-envs 32 --duration 10 \
      --command $command > "$file"
  done
done
