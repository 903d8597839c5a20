#!/usr/bin/env bash
# Does a held heading in training, or a reward for the heading a hit leaves, tie the force channel's effect on LO to
# the push? Fine-tunes of the controlled replication's PA-LOCO teacher of seed 1 (lines/paloco_seed1, checkpoint 1200,
# its curricula at their state there; an arm named ..._from_seed0 starts from seed 0's instead), the same seed and budget, the cpu preset with one change per arm (ARMS below);
# then for each the impact protocol at 16.6 and 25.5 N s intact and force-blinded (the same 50 trials), the 40 N side
# force, the flat walk and the joystick's range. A finished arm (its last checkpoint) is not trained again, and an arm's
# evaluation file is skipped if it exists; an arm trained anew has its evaluations written anew.
#   bash experiments/heading_commands/fine_tune_arms.sh WORK_FOLDER [ITERATIONS] [ARM ...]
set -euo pipefail
usage="usage: fine_tune_arms.sh WORK_FOLDER [ITERATIONS] [ARM ...]"
work=$(realpath -m "${1:?$usage}"); iterations=${2:-150}
if ! [[ $iterations =~ ^[1-9][0-9]*$ ]]; then echo "fine_tune_arms.sh: ITERATIONS must be a positive integer, got '$iterations' ($usage)" >&2; exit 2; fi
shift $(( $# >= 2 ? 2 : 1 ))
arms=("$@")
[ ${#arms[@]} -gt 0 ] || arms=(control heading_hold_0_5 heading_target_0_5 heading_target_1_0 hit_heading_1 hit_heading_5
  control_from_seed0 hit_heading_5_from_seed0)
here=$(realpath "$(dirname "$0")"); cd "$here/../.."
teacher() {  # arm -> the checkpoint it starts from: seed 1's teacher, or seed 0's for an arm named ..._from_seed0
  local seed=1; [[ $1 == *_from_seed0 ]] && seed=0
  echo "experiments/controlled_replication/lines/paloco_seed${seed}/teacher/checkpoint_001200.pt"
}
mkdir -p "$work" "$here/evaluations"
preset() {  # arm -> its preset file (the cpu preset with one change; the same for the arm from seed 0)
  local arm=$1; set -- "${1%_from_seed0}"
  case "$1" in
    control) cp training/presets/cpu.yaml "$work/$arm.yaml" ;;
    # Half of the drawn commands hold the heading they are drawn at (their wz from the heading error).
    heading_hold_0_5) sed 's/^    zero_yaw_rate_probability: 0.25$/    zero_yaw_rate_probability: 0.25\n    heading_hold_probability: 0.5/' \
        training/presets/cpu.yaml > "$work/$arm.yaml"
      grep -q "heading_hold_probability: 0.5" "$work/$arm.yaml" ;;
    # The same share holds a target drawn uniformly around the heading (legged_gym's heading command), so that a
    # held heading asks for turns too.
    heading_target_0_5|heading_target_1_0) local share=${1#heading_target_}; share=${share/_/.}
      sed "s/^    zero_yaw_rate_probability: 0.25$/    zero_yaw_rate_probability: 0.25\n    heading_hold_probability: $share\n    heading_target_range: 3.141592653589793/" \
        training/presets/cpu.yaml > "$work/$arm.yaml"
      grep -q "heading_target_range: 3.141592653589793" "$work/$arm.yaml" ;;
    # The heading a hit leaves penalized for 5 s after each kick (rewards.hit_heading_window), at weight -WEIGHT.
    hit_heading_1|hit_heading_5) local weight=${1#hit_heading_}
      sed "s/^      tracking_ang_vel: 0.5$/      tracking_ang_vel: 0.5\n      hit_heading: -$weight.0/" \
        training/presets/cpu.yaml > "$work/$arm.yaml"
      grep -q "hit_heading: -$weight.0" "$work/$arm.yaml" ;;
    *) echo "fine_tune_arms.sh: unknown arm '$arm'" >&2; exit 2 ;;
  esac
}
save() {  # file, command...: the command's JSON into file unless it exists
  local file=$1; shift
  [ -s "$file" ] && return 0
  "$@" > "$file.partial" 2>> "$work/evaluate.log" && mv "$file.partial" "$file"
}
for arm in "${arms[@]}"; do preset "$arm"; done  # every arm known before any trains
last=$(printf "checkpoint_%06d.pt" $((1200 + iterations)))
for arm in "${arms[@]}"; do
  preset "$arm"
  out="$here/evaluations/$arm"
  if [ ! -e "$work/$arm/$last" ]; then
    rm -rf "$work/$arm" "$out"  # a new run: the old evaluations are not its
    python -m training.train teacher --variant paloco --init-from "$(teacher "$arm")" --preset "$work/$arm.yaml" \
      --iterations "$iterations" --seed 7 --run-dir "$work/$arm" --no-progress > "$work/$arm.log" 2>&1
  fi
  [ -e "$work/$arm/policy.pt" ] || python -m training.export --run "$work/$arm" --out "$work/$arm/policy.pt"
  policy="$work/$arm/policy.pt"
  mkdir -p "$out"
  for impulse in 16.6 25.5; do
    save "$out/impact_${impulse/./_}.json" python -m training.evaluate --policy "$policy" --lateral-impulse "$impulse" \
      --trials 50 --json
    save "$out/impact_${impulse/./_}_blind_force.json" python -m training.evaluate --policy "$policy" \
      --lateral-impulse "$impulse" --trials 50 --blind force --json
  done
  save "$out/side_force_40.json" python -m training.evaluate --policy "$policy" --num-envs 32 --duration 12 \
    --constant-force 0 40 0 --force-window 3 12 --json
  save "$out/side_force_40_blind_force.json" python -m training.evaluate --policy "$policy" --num-envs 32 \
    --duration 12 --constant-force 0 40 0 --force-window 3 12 --blind force --json
  save "$out/flat.json" python -m training.evaluate --policy "$policy" --num-envs 64 --duration 10 --json
  save "$out/command_range.json" python -m training.evaluation.command_range --policy "$policy" --json
done
