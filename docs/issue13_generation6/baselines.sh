#!/bin/bash
# Generation 6's SEFA and Robust lines (issue 13): each teacher fine-tuned from its shipped generation-1 teacher
# under the cpu preset to the PA-LOCO teacher's total of 3257 iterations (SEFA 1000 + 2257, Robust 800 + 2457),
# then a student (250 iterations) from each, then the suites. The runs take longer than a session: run_state.sh
# save keeps a stopped run's folder in carried_runs/ (the work tree is laid anew between sessions), and this script
# continues from there. Run from anywhere; a finished stage (its policy.pt present) is not run again.
cd "$(dirname "$0")/../.." || exit 1
. .venv/bin/activate
out=docs/issue13_generation6
mkdir -p logs
$out/run_state.sh restore

teacher() {  # variant, shipped generation-1 teacher, iterations
  local dir=runs/teacher/$1_gen6
  [ -f $dir/policy.pt ] && return 0
  if ls $dir/checkpoint_*.pt > /dev/null 2>&1; then
    python -m training.train teacher --resume $dir --no-progress >> logs/teacher_$1_gen6.log 2>&1
  else
    python -m training.train teacher --variant $1 --init-from $2 --critic-warmup 30 --iterations $3 \
      --run-dir $dir --no-progress > logs/teacher_$1_gen6.log 2>&1
  fi
  local status=$?
  echo "teacher $1 stopped $(date) rc=$status"
  return $status
}

student() {  # variant
  local dir=runs/student/$1_gen6
  [ -f $dir/policy.pt ] && return 0
  if ls $dir/checkpoint_*.pt > /dev/null 2>&1; then
    python -m training.train student --resume $dir --no-progress >> logs/student_$1_gen6.log 2>&1
  else
    python -m training.train student --variant $1 --teacher runs/teacher/$1_gen6 --iterations 250 \
      --run-dir $dir --no-progress > logs/student_$1_gen6.log 2>&1
  fi
  local status=$?
  echo "student $1 stopped $(date) rc=$status"
  return $status
}

teacher sefa sefa_teacher 2257 || exit 1
teacher robust robust_teacher 2457 || exit 1
student sefa || exit 1
student robust || exit 1
cp runs/teacher/sefa_gen6/policy.pt $out/sefa_teacher.pt
cp runs/teacher/robust_gen6/policy.pt $out/robust_teacher.pt
cp runs/student/sefa_gen6/policy.pt $out/sefa.pt
cp runs/student/robust_gen6/policy.pt $out/robust.pt
for name in sefa robust sefa_teacher robust_teacher; do
  python -m training.evaluation.suite --policy $out/$name.pt --out $out
  echo "suite $name done $(date)"
done
