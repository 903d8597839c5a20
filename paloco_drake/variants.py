"""The teacher variants of the paper's comparison, named once (torch-free, so entry points can offer them fast).

- ``paloco``: PA-LOCO's multi-encoder (E^T, E^S, E^F); its student is MEFA, and MEFA + residual is PA-LOCO.
- ``sefa``: one encoder over (T_t, S_t, F_t); its student is SEFA.
- ``robust``: E^T and E^S, no force information; its student is Robust.

paloco_drake.policy.teacher maps each to its encoder module.
"""

TEACHER_VARIANTS = ("paloco", "sefa", "robust")
