"""The project's torch modules (paloco_drake.policy) adapted to rsl_rl's model interface: the teacher's actor
and privileged critic (teacher), the student and the residual actor (student)."""
