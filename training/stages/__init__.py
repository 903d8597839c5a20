"""The training stages (teacher, student, residual): their configs (config), run folders (run_folder),
checkpoints (checkpoints), where a stage's teacher or student comes from (sources) and the runner (runner)."""
