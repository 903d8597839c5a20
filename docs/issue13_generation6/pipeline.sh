#!/bin/bash
# Generation 6 (issue 13): the keep-level teacher (docs/issue13_generation5/experiment_keep_level_teacher_1637.pt)
# restored as a run (120 iterations, the first 30 training only a new critic, under paloco_teacher_restore.yaml),
# then 300 iterations on the cpu preset's 0.025 m map (steep stair risers), a student (250 iterations) and a
# residual (100) under the cpu preset, and the suites. Run from anywhere; a finished stage (its policy.pt present)
# is not run again, a stopped one resumes (run_state.sh restore brings back the folders a session carried).
. "$(dirname "$0")/stage.sh"

stage teacher runs/teacher/paloco_gen6 --variant paloco --preset $out/paloco_teacher_restore.yaml \
  --init-from docs/issue13_generation5/experiment_keep_level_teacher_1637.pt --critic-warmup 30 --iterations 120 || exit 1
stage teacher runs/teacher/paloco_gen6s --variant paloco --preset cpu --init-from runs/teacher/paloco_gen6 \
  --iterations 300 || exit 1
stage student runs/student/paloco_gen6 --variant paloco --teacher runs/teacher/paloco_gen6s --iterations 250 || exit 1
stage residual runs/residual/paloco_gen6 --student runs/student/paloco_gen6 --iterations 100 || exit 1
cp runs/teacher/paloco_gen6/policy.pt $out/paloco_teacher_restored.pt
cp runs/teacher/paloco_gen6s/policy.pt $out/paloco_teacher.pt
cp runs/student/paloco_gen6/policy.pt $out/mefa.pt
cp runs/residual/paloco_gen6/policy.pt $out/paloco.pt
for name in paloco mefa paloco_teacher; do
  python -m training.evaluation.suite --policy $out/$name.pt --out $out
  echo "suite $name done $(date)"
done
