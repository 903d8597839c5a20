#!/bin/bash
# The PA-LOCO line to ship (issue 13): the mirror-fix teacher (runs/teacher/paloco_gen6m1, 60 iterations at mirror
# loss coefficient 1.0 from paloco_gen6s, carried) trained 150 more iterations under the cpu preset, a student (250
# iterations) and a residual (100) from it, then the suites, into ship/. Run from anywhere; a finished stage (its
# policy.pt present) is not run again, a stopped one resumes.
. "$(dirname "$0")/stage.sh"
ship=$out/ship
mkdir -p $ship

stage teacher runs/teacher/paloco_gen6t --variant paloco --preset cpu --init-from runs/teacher/paloco_gen6m1 \
  --iterations 150 || exit 1
stage student runs/student/paloco_gen6t --variant paloco --teacher runs/teacher/paloco_gen6t --iterations 250 || exit 1
stage residual runs/residual/paloco_gen6t --student runs/student/paloco_gen6t --iterations 100 || exit 1
cp runs/teacher/paloco_gen6t/policy.pt $ship/paloco_teacher.pt
cp runs/student/paloco_gen6t/policy.pt $ship/mefa.pt
cp runs/residual/paloco_gen6t/policy.pt $ship/paloco.pt
for name in paloco mefa paloco_teacher; do
  python -m training.evaluation.suite --policy $ship/$name.pt --out $ship
  echo "suite $name done $(date)"
done
