#!/bin/bash
# Generation-3 PA-LOCO line after the student: residual, then the evaluation suites, one job at a time.
cd /work/main
. .venv/bin/activate
while pgrep -f "training.train student" > /dev/null; do sleep 10; done
echo "student done $(date)"
python -m training.train residual --student runs/student/paloco_gen3 --iterations 100 --run-dir runs/residual/paloco_gen3 --no-progress > runs/residual_paloco_gen3.log 2>&1
echo "residual done $(date) rc=$?"
out=docs/issue13_generation3
cp runs/teacher/paloco_gen3d/policy.pt $out/paloco_teacher.pt
cp runs/student/paloco_gen3/policy.pt $out/mefa.pt
cp runs/residual/paloco_gen3/policy.pt $out/paloco.pt
for name in paloco mefa; do
  python -m training.evaluation.suite --policy $out/$name.pt --out $out
  echo "suite $name done $(date)"
done
python -m training.evaluation.suite --policy $out/paloco_teacher.pt --out $out
echo "suite teacher done $(date)"
