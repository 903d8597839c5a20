#!/bin/bash
# Generation 4 (the generation-3 teacher after 400 iterations at tracking_sigma 0.1): its suite, a student, a residual, their suites.
cd /work/main
. .venv/bin/activate
out=docs/issue13_generation4
python -m training.evaluation.suite --policy $out/paloco_teacher.pt --out $out
echo "suite teacher done $(date)"
python -m training.train student --variant paloco --teacher runs/teacher/paloco_gen3_sigma --iterations 200 --run-dir runs/student/paloco_gen4 --no-progress > runs/student_paloco_gen4.log 2>&1
echo "student done $(date) rc=$?"
cp runs/student/paloco_gen4/policy.pt $out/mefa.pt
python -m training.train residual --student runs/student/paloco_gen4 --iterations 60 --run-dir runs/residual/paloco_gen4 --no-progress > runs/residual_paloco_gen4.log 2>&1
echo "residual done $(date) rc=$?"
cp runs/residual/paloco_gen4/policy.pt $out/paloco.pt
for name in paloco mefa; do
  python -m training.evaluation.suite --policy $out/$name.pt --out $out
  echo "suite $name done $(date)"
done
