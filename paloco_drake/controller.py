"""Wires a deployable policy into a DiagramBuilder as systems with named ports (one helper, from a policy file).

A ``student`` policy file (MEFA, SEFA, Robust students) becomes ObservationHistory -> HistoryEncoder ->
StudentActor -> ActionMixer; a ``residual`` file (PA-LOCO) adds the Residual between the latent and
the mixer. Any other history policy (``default_pose``, ``history_mlp``, a torch module of one's own)
runs as one TorchPolicy system. The latent, the actions and q* are ports a script can log or replace.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Multiplexer

from paloco_drake import privileged
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policies import load_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from paloco_drake.policy.teacher import MultiEncoder, RobustEncoder, SingleEncoder, TeacherPolicy
from paloco_drake.systems import ObservationHistory, TorchPolicy
from paloco_drake.systems.network import MatrixMlp, NetworkFunction, NetworkSystem, TorchNetwork
from paloco_drake.systems.student_controller import ActionMixer, HistoryEncoder, LatentActor, Residual, StudentActor

NETWORK_BACKENDS = ("matrix", "torch")
"""How the encoder, actor and residual systems evaluate their networks: numpy matrices or the torch modules."""


@dataclass
class PolicyController:
    """The controller systems; `mixer` is the zero-order hold of q* (an ActionMixer, or a TorchPolicy).

    A student has `history` and `encoder` (E^H); a teacher has `privileged_encoders` (E^T, E^S, E^F, or
    SEFA's one encoder) whose latents `latent_mux` concatenates, and no history.
    """

    history: ObservationHistory | None
    mixer: ActionMixer | TorchPolicy
    encoder: HistoryEncoder | None = None
    actor: LatentActor | None = None
    residual: Residual | None = None
    privileged_encoders: dict[str, NetworkSystem] | None = None
    latent_mux: Multiplexer | None = None

    def get_joint_target_output_port(self) -> OutputPort:
        """q*, rad, joint order (held between policy events)."""
        return self.mixer.get_joint_target_output_port()

    def get_action_output_port(self) -> OutputPort:
        """The action the next o_t reads as its last action (held)."""
        return self.mixer.get_action_output_port()

    def get_latent_output_port(self) -> OutputPort:
        """l_t: E^H(H_t) for a student, the encoders' concatenated latents for a teacher (evaluated on demand)."""
        if self.latent_mux is not None:
            return self.latent_mux.get_output_port(0)
        if self.encoder is None:
            raise RuntimeError("this policy runs as one TorchPolicy system and has no latent port")
        return self.encoder.get_latent_output_port()

    def get_student_action_output_port(self) -> OutputPort:
        if self.actor is None:
            raise RuntimeError("this policy runs as one TorchPolicy system and has no student action port")
        return self.actor.get_action_output_port()

    def get_residual_action_output_port(self) -> OutputPort:
        if self.residual is None:
            raise RuntimeError("this policy has no residual (only a residual policy file, e.g. paloco, has one)")
        return self.residual.get_action_output_port()


def _network(sequential: torch.nn.Sequential, backend: str) -> NetworkFunction:
    if backend not in NETWORK_BACKENDS:
        raise ValueError(f"unknown network backend {backend!r}; choose one of {NETWORK_BACKENDS}")
    matrices = MatrixMlp(sequential)
    return matrices if backend == "matrix" else TorchNetwork(sequential, matrices.input_size, matrices.output_size)


def add_policy_controller(
    builder: DiagramBuilder,
    policy: torch.nn.Module | str,
    observation_port: OutputPort,
    offset: float,
    period: float = constants.POLICY_TIME_STEP,
    name_prefix: str = "",
    backend: str = "matrix",
) -> PolicyController:
    """Adds the controller of `policy` (a module, a shipped name or a policy file) reading o_t from `observation_port`.

    The caller connects ``get_action_output_port()`` to the observation's last-action input.
    `offset` is the 50 Hz events' offset (evaluation.policy_event_offset).
    """
    module = load_policy(policy) if isinstance(policy, str) else policy

    def add(name: str, system):
        return builder.AddNamedSystem(f"{name_prefix}{name}", system)

    if isinstance(module, ResidualPolicy):
        student, residual_network = module.student, module.residual
    elif isinstance(module, StudentPolicy):
        student, residual_network = module, None
    else:
        history = add("observation_history", ObservationHistory(period=period, offset=offset))
        torch_policy = add("policy", TorchPolicy(module, period=period, offset=offset))
        builder.Connect(observation_port, history.get_observation_input_port())
        builder.Connect(history.get_history_output_port(), torch_policy.get_observation_history_input_port())
        return PolicyController(history=history, mixer=torch_policy)

    history = add(
        "observation_history", ObservationHistory(period=period, offset=offset, length=student.history_length)
    )
    encoder = add("history_encoder", HistoryEncoder(_network(student.history_encoder, backend), student.history_length))
    actor = add("student_actor", StudentActor(_network(student.actor, backend), student.latent_dim))
    # The clip of the module that runs (a residual clips the combined action), as its training env clipped.
    mixer = add(
        "action_mixer",
        ActionMixer(
            has_residual=residual_network is not None, period=period, offset=offset, action_clip=module.action_clip
        ),
    )
    builder.Connect(observation_port, history.get_observation_input_port())
    builder.Connect(history.get_history_output_port(), encoder.get_observation_history_input_port())
    builder.Connect(observation_port, actor.get_observation_input_port())
    builder.Connect(encoder.get_latent_output_port(), actor.get_latent_input_port())
    builder.Connect(actor.get_action_output_port(), mixer.get_student_action_input_port())
    residual = None
    if residual_network is not None:
        residual = add("residual", Residual(_network(residual_network, backend), student.latent_dim))
        builder.Connect(observation_port, residual.get_observation_input_port())
        builder.Connect(encoder.get_latent_output_port(), residual.get_latent_input_port())
        builder.Connect(residual.get_action_output_port(), mixer.get_residual_action_input_port())
    return PolicyController(history=history, mixer=mixer, encoder=encoder, actor=actor, residual=residual)


def privileged_sizes(teacher: TeacherPolicy) -> dict[str, int]:
    """The privileged groups' sizes a teacher reads (its state group is S_t, or S_t with A_t)."""
    return {
        "force": privileged.FORCE_OBSERVATION_SIZE,
        "terrain": privileged.TERRAIN_OBSERVATION_SIZE,
        "state": teacher.state_size,
    }


def add_teacher_controller(
    builder: DiagramBuilder,
    teacher: TeacherPolicy,
    observation_port: OutputPort,
    privileged_ports: dict[str, OutputPort],
    offset: float,
    period: float = constants.POLICY_TIME_STEP,
    name_prefix: str = "",
    backend: str = "matrix",
) -> PolicyController:
    """Adds pi^T(o_t, l) with l from the teacher's encoder systems, reading F_t, T_t, S_t from `privileged_ports`
    (keys force, terrain, state: e.g. ForceHistory, TerrainScan, PrivilegedState outputs; the state port carries
    A_t after S_t for a teacher whose ``state_size`` says so).

    PA-LOCO (MEFA) teachers get E^T, E^S and E^F, Robust E^T and E^S, each a system with its own latent port;
    SEFA one encoder on (T_t, S_t, F_t). The latent is l = (l^T, l^S[, l^F]), as the torch module concatenates.
    """

    def add(name: str, system):
        return builder.AddNamedSystem(f"{name_prefix}{name}", system)

    encoder = teacher.encoder
    sizes = privileged_sizes(teacher)
    encoders: dict[str, NetworkSystem] = {}
    if isinstance(encoder, SingleEncoder):
        order = ("terrain", "state", "force")
        single = NetworkSystem(
            _network(encoder.encoder, backend),
            [(f"{group}_observation", sizes[group]) for group in order],
            "latent",
        )
        encoders["all"] = add("privileged_encoder", single)
        for group in order:
            builder.Connect(privileged_ports[group], single.input_port(f"{group}_observation"))
        parts = [encoder.latent_dim]
    elif isinstance(encoder, (MultiEncoder, RobustEncoder)):
        groups = ("terrain", "state", "force") if isinstance(encoder, MultiEncoder) else ("terrain", "state")
        parts = []
        for group in groups:
            network = _network(getattr(encoder, f"{group}_encoder"), backend)
            system = add(
                f"{group}_encoder",
                NetworkSystem(network, [(f"{group}_observation", sizes[group])], f"{group}_latent"),
            )
            builder.Connect(privileged_ports[group], system.input_port(f"{group}_observation"))
            encoders[group] = system
            parts.append(network.output_size)
    else:
        raise TypeError(f"no Drake systems for the teacher encoder {type(encoder).__name__}")
    mux = add("latent", Multiplexer(parts))
    for k, system in enumerate(encoders.values()):
        builder.Connect(system.output_port(), mux.get_input_port(k))
    actor = add("teacher_actor", LatentActor(_network(teacher.actor, backend), encoder.latent_dim, "teacher_action"))
    mixer = add(
        "action_mixer", ActionMixer(has_residual=False, period=period, offset=offset, action_clip=teacher.action_clip)
    )
    builder.Connect(observation_port, actor.get_observation_input_port())
    builder.Connect(mux.get_output_port(0), actor.get_latent_input_port())
    builder.Connect(actor.get_action_output_port(), mixer.get_student_action_input_port())
    if (
        OBSERVATION_SIZE + encoder.latent_dim
        != actor.get_observation_input_port().size() + actor.get_latent_input_port().size()
    ):
        raise RuntimeError("the teacher's actor does not take (o_t, l)")
    return PolicyController(history=None, mixer=mixer, actor=actor, privileged_encoders=encoders, latent_mux=mux)
