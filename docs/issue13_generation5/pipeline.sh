#!/bin/bash
# Generation 5 (the generation-4 teacher after 118 iterations with mirror augmentation and 250 more with the mirror loss, the curricula scored with their own
# kernel): the teacher's suite, a student (250 iterations), a residual (100), their suites. Run from anywhere.
cd "$(dirname "$0")/../.." || exit 1
. .venv/bin/activate
out=docs/issue13_generation5
cp runs/teacher/paloco_gen5m/policy.pt $out/paloco_teacher.pt
python -m training.evaluation.suite --policy $out/paloco_teacher.pt --out $out
echo "suite teacher done $(date)"
python -m training.train student --variant paloco --teacher runs/teacher/paloco_gen5m --iterations 250 --run-dir runs/student/paloco_gen5 --no-progress > runs/student_paloco_gen5.log 2>&1
echo "student done $(date) rc=$?"
cp runs/student/paloco_gen5/policy.pt $out/mefa.pt
python -m training.train residual --student runs/student/paloco_gen5 --iterations 100 --run-dir runs/residual/paloco_gen5 --no-progress > runs/residual_paloco_gen5.log 2>&1
echo "residual done $(date) rc=$?"
cp runs/residual/paloco_gen5/policy.pt $out/paloco.pt
for name in paloco mefa; do
  python -m training.evaluation.suite --policy $out/$name.pt --out $out
  echo "suite $name done $(date)"
done
