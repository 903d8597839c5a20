#!/bin/bash
# The PA-LOCO line to ship, again (issue 13), with the student distilled under left-right mirror augmentation
# (student.mirror_augmentation, on in the cpu preset since commit 36a7740) and the raw action clipped at 10
# (env.action_clip, since 5189eba; the student's run folder of this script was started anew then, its first
# run at 100 having diverged: experiments/student_action_clip/): pipeline_ship.sh's stages into new run
# folders (*_gen6u; pipeline_ship.sh's were lost at a session change), then the suites, into ship_mirror/. The
# mirror-fix teacher (runs/teacher/paloco_gen6m1, carried) trained 150 more iterations, a student (250) and a
# residual (100) from it. Run from anywhere; a finished stage (its policy.pt present) is not run again, a stopped
# one resumes; each stage's folder is kept in carried_runs/ when it stops.
. "$(dirname "$0")/stage.sh"
ship=$out/ship_mirror
mkdir -p $ship

stage teacher runs/teacher/paloco_gen6u --variant paloco --preset cpu --init-from runs/teacher/paloco_gen6m1 \
  --iterations 150 || exit 1
stage student runs/student/paloco_gen6u --variant paloco --teacher runs/teacher/paloco_gen6u --iterations 250 || exit 1
stage residual runs/residual/paloco_gen6u --student runs/student/paloco_gen6u --iterations 100 || exit 1
# Exported from the run folders rather than copied: policy files carry their training env's action clip (kwargs
# action_clip) since the export learnt it, after these stages had written theirs.
python -m training.export --run runs/teacher/paloco_gen6u --out $ship/paloco_teacher.pt || exit 1
python -m training.export --run runs/student/paloco_gen6u --out $ship/mefa.pt || exit 1
python -m training.export --run runs/residual/paloco_gen6u --out $ship/paloco.pt || exit 1
for name in mefa paloco paloco_teacher; do
  python -m training.evaluation.suite --policy $ship/$name.pt --out $ship
  echo "suite $name done $(date)"
done
