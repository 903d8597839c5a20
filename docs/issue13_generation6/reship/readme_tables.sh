#!/bin/bash
# readme_tables.sh [FOLDER]: the policies README's tables, from the suite files of the seven policies in FOLDER
# (default paloco_drake/policies), made with training.evaluation.table: a table a case (a row per figure) for the
# walking and impact cases, the four deployable policies beside their teachers where a teacher has the case, then
# the terrain cases a row per case. Prints markdown; the README quotes it as it is.
cd "$(dirname "$0")/../../.." || exit 1
. .venv/bin/activate
folder=${1:-paloco_drake/policies}
deployable=(Robust="$folder/robust" SEFA="$folder/sefa" MEFA="$folder/mefa" PA-LOCO="$folder/paloco")
teachers=("Robust teacher=$folder/robust_teacher" "SEFA teacher=$folder/sefa_teacher" "PA-LOCO teacher=$folder/paloco_teacher")
for case in flat flat_damping_2_friction_0_2 flat_actuators_low flat_actuators_high flat_actuators_weak \
  impact_16_6 impact_25_5 impact_35; do
  echo
  python -m training.evaluation.table --case $case "${deployable[@]}" "${teachers[@]}" || exit 1
done
echo
python -m training.evaluation.table "${deployable[@]}" "${teachers[@]}" | grep -E '^\|( case |---| mujoco_stairs| drake)' ||
  exit 1
