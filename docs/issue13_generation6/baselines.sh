#!/bin/bash
# Generation 6's SEFA and Robust lines (issue 13): each teacher fine-tuned from its shipped generation-1 teacher
# under the cpu preset to the shipping PA-LOCO teacher's total of 3767 iterations (pipeline_ship.sh; SEFA
# 1000 + 2767, Robust 800 + 2967), then a student (250 iterations) from each, then the suites, into ship/. The runs
# take longer than a session: run_state.sh save keeps a stopped run's folder in carried_runs/ (the work tree is laid
# anew between sessions), and this script continues from there. Run from anywhere; a finished stage (its policy.pt
# present) is not run again.
. "$(dirname "$0")/stage.sh"
ship=$out/ship
mkdir -p $ship

# SEFA's line is finished (teacher, student, suites) before Robust's teacher starts, so that a session's end
# leaves one whole line rather than two half ones.
# suite skips the cases whose file is there, so a stopped suite goes on where it stopped.
suites() {
  for name in "$@"; do
    python -m training.evaluation.suite --policy $ship/$name.pt --out $ship
    echo "suite $name done $(date)"
  done
}
stage teacher runs/teacher/sefa_gen6 --variant sefa --init-from sefa_teacher --critic-warmup 30 --iterations 2767 || exit 1
stage student runs/student/sefa_gen6 --variant sefa --teacher runs/teacher/sefa_gen6 --iterations 250 || exit 1
cp runs/teacher/sefa_gen6/policy.pt $ship/sefa_teacher.pt
cp runs/student/sefa_gen6/policy.pt $ship/sefa.pt
suites sefa sefa_teacher
stage teacher runs/teacher/robust_gen6 --variant robust --init-from robust_teacher --critic-warmup 30 \
  --iterations 2967 || exit 1
stage student runs/student/robust_gen6 --variant robust --teacher runs/teacher/robust_gen6 --iterations 250 || exit 1
cp runs/teacher/robust_gen6/policy.pt $ship/robust_teacher.pt
cp runs/student/robust_gen6/policy.pt $ship/robust.pt
suites robust robust_teacher
