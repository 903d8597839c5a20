"""The simulators behind the training env: C MuJoCo's ``mujoco.batch`` (CPU) or MuJoCo Warp (GPU, or CPU for tests).

Go1MujocoEnv talks to its worlds through one small interface, ``PhysicsBatch``; everything above it
(observations, privileged groups, rewards, randomization, perturbations, curricula, resets) is one code path
over numpy (N, ...) arrays that the backend binds:

- ``bind(name)``: a live (N, ...) array over a Data field (qpos, qvel, ctrl, xfrc_applied, sensordata); a write
  to a state field is the next step's state;
- ``expand(name)``: a model field made per-world, (N, ...), live in the same way (call ``set_const`` after
  writing a field that MuJoCo derives constants from: masses, COMs, armature);
- ``reset_state(ids, state)``: worlds ids get a full integration state (``mjSTATE_INTEGRATION`` layout);
- ``forward(ids)``: the derived quantities (sensors) of worlds ids, for their current state;
- ``step(nstep)``: nstep physics steps of every world, (N,) whether a world's simulation failed in them;
- ``failures()``: (N,) worlds whose simulation blew up since the last call (a MuJoCo warning, a non-finite state,
  a contact or constraint buffer overflow).

``MujocoBatchPhysics`` is ``mujoco.batch.Batch`` as the env always used it (float64, its thread pool).
``WarpPhysics`` runs the same compiled MjModel in MuJoCo Warp (float32): on warp's CPU device its arrays are the
bound numpy arrays themselves (no copies); on a CUDA device the bound arrays are host mirrors, written to the device
before and read back after each call (about 1.3 kB a world and policy step: qpos, qvel, ctrl, xfrc_applied,
sensordata), and the physics steps of a call run as one captured CUDA graph.

With ``arrays='torch'`` a backend binds torch tensors instead: ``torch.from_numpy`` views of the Batch's arrays
(mujoco, float64), or ``warp.to_torch`` views of MuJoCo Warp's device arrays (float32, on the GPU too: nothing is
copied between host and device in the step loop); ids and the per-world failure flags are then tensors too, on the
same device. The env above runs its arithmetic on whatever the backend binds (paloco_drake.arrays).
"""

from __future__ import annotations

import contextlib
import warnings
from typing import Protocol

import mujoco
import mujoco.batch
import numpy as np
import torch

from paloco_drake.arrays import constant

BACKENDS = ("mujoco", "warp")
ARRAY_LIBRARIES = ("auto", "numpy", "torch")

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION

_SET_CONST_INPUTS = ("body_mass", "body_ipos", "body_inertia", "body_iquat", "dof_armature")
"""Fields whose change MuJoCo Warp's set_const propagates (a subset of mujoco.MjModel._setconst_inputs)."""

_SET_CONST_OUTPUTS = ("body_subtreemass", "body_invweight0", "dof_invweight0", "actuator_acc0")
"""What set_const derives from them; per-world as soon as one input is."""

WARP_UNSUPPORTED_FIELDS = ("hfield_data",)
"""Model fields the warp backend cannot give per-world values (MuJoCo Warp shares them across worlds)."""


class BackendError(ValueError):
    """A backend cannot be made, or cannot do what was asked (a clear, one-line message)."""


class PhysicsBatch(Protocol):
    num_worlds: int

    def bind(self, name: str) -> np.ndarray: ...

    def expand(self, name: str) -> np.ndarray: ...

    def set_const(self, ids: np.ndarray) -> None: ...

    def reset_state(self, ids: np.ndarray, state: np.ndarray) -> None: ...

    def forward(self, ids: np.ndarray) -> None: ...

    def step(self, nstep: int) -> np.ndarray: ...

    def failures(self) -> np.ndarray: ...


class MujocoBatchPhysics:
    """N worlds of C MuJoCo in ``mujoco.batch.Batch`` on its thread pool (float64).

    What PhysicsBatch does not name is the Batch's own (``state``, ``get_model``, ``get_data``, ...): tests and the
    benchmark read C MuJoCo's state rows and per-world models through it."""

    def __getattr__(self, name: str):
        if name == "batch":  # not made yet
            raise AttributeError(name)
        return getattr(self.batch, name)

    def __init__(self, model: mujoco.MjModel, num_worlds: int, num_threads: int, arrays: str = "numpy") -> None:
        """arrays: 'numpy' (the Batch's own arrays) or 'torch' (CPU tensors over them, float64, no copies)."""
        self.num_worlds = int(num_worlds)
        self.arrays = "torch" if arrays == "torch" else "numpy"
        self.batch = mujoco.batch.Batch(model, num_worlds, nthread=num_threads)
        self._sensordata = self.batch.bind("sensordata")
        self._warnings_seen = np.array(self.batch.warning[:, :, 1])

    def _out(self, array: np.ndarray):
        if self.arrays == "numpy":
            return array
        with warnings.catch_warnings():
            # sensordata is bound read-only (MuJoCo writes it); the env only reads it, on either path.
            warnings.filterwarnings("ignore", message="The given NumPy array is not writable")
            return torch.from_numpy(array)

    @staticmethod
    def _ids(ids) -> np.ndarray:
        return ids.numpy() if isinstance(ids, torch.Tensor) else ids

    def bind(self, name: str) -> np.ndarray:
        return self._out(self.batch.bind(name))

    def expand(self, name: str) -> np.ndarray:
        return self._out(self.batch.expand(name))

    def set_const(self, ids: np.ndarray) -> None:
        self.batch.set_const(self._ids(ids))

    def reset_state(self, ids: np.ndarray, state: np.ndarray) -> None:
        self.batch.state[self._ids(ids)] = state

    def forward(self, ids: np.ndarray) -> None:
        ids = self._ids(ids)
        self.batch.forward(ids)
        # A warning raised while computing a fresh state is not a failure of the coming steps.
        self._warnings_seen[ids] = self.batch.warning[ids, :, 1]

    def step(self, nstep: int) -> np.ndarray:
        failed = np.zeros(self.num_worlds, dtype=bool)
        try:
            self.batch.step(nstep=nstep)
        except mujoco.batch.SimulationError as error:
            failed[np.asarray(error.ids)] = True
        return self._out(failed)

    def failures(self) -> np.ndarray:
        # MuJoCo resets a simulation that blows up and counts a warning; a non-finite state is caught too.
        warnings = self.batch.warning[:, :, 1]
        failed = np.any(warnings != self._warnings_seen, axis=1)
        self._warnings_seen = np.array(warnings)
        finite = np.isfinite(self.batch.state).all(axis=1) & np.isfinite(self._sensordata).all(axis=1)
        return self._out(failed | ~finite)


def _import_warp():
    try:
        import warp

        # Before MuJoCo Warp's import initializes warp: no banner, no line per compiled kernel module.
        warp.config.quiet = True
        if hasattr(warp, "LOG_WARNING"):
            warp.config.log_level = warp.LOG_WARNING
        import mujoco_warp
    except ImportError as error:
        raise BackendError(
            f"physics.backend 'warp' needs MuJoCo Warp ({error.name} is not installed): pip install mujoco-warp"
        ) from None
    return warp, mujoco_warp


class WarpPhysics:
    """N worlds of one MjModel in MuJoCo Warp on a warp device ('cpu', 'cuda', 'cuda:1', ...), float32."""

    def __init__(
        self,
        model: mujoco.MjModel,
        num_worlds: int,
        device: str = "cpu",
        contacts_per_world: int = 32,
        constraints_per_world: int = 192,
        host_mirrors: bool | None = None,
        arrays: str = "numpy",
    ) -> None:
        """host_mirrors: bound numpy arrays are host copies synchronized around each call (default: on a GPU only;
        True on the CPU runs the GPU's synchronization where tests can reach it). arrays: 'numpy', or 'torch' for
        tensors over the device arrays themselves (no mirrors, on a GPU too)."""
        wp, mjw = _import_warp()
        self._wp, self._mjw = wp, mjw
        wp.init()
        try:
            self.device = wp.get_device(device)
        except (RuntimeError, ValueError) as error:
            raise BackendError(f"physics.device {device!r} is not a warp device here ({error})") from None
        self.num_worlds = int(num_worlds)
        self.arrays = "torch" if arrays == "torch" else "numpy"
        if self.arrays == "torch":
            if host_mirrors:
                raise BackendError("host mirrors are numpy arrays; arrays 'torch' binds the device arrays themselves")
            host_mirrors = False
        self._mirrored = self.device.is_cuda if host_mirrors is None else bool(host_mirrors)
        self._overflow_view: torch.Tensor | None = None
        self._state_rows_view: torch.Tensor | None = None
        with wp.ScopedDevice(self.device):
            try:
                self.model = mjw.put_model(model)
            except NotImplementedError as error:
                raise BackendError(f"MuJoCo Warp cannot simulate this model: {error}") from None
            data = mujoco.MjData(model)
            self.data = mjw.put_data(
                model,
                data,
                nworld=self.num_worlds,
                nconmax=contacts_per_world,
                njmax=constraints_per_world,
            )
        self._state_size = mujoco.mj_stateSize(model, _INTEGRATION)
        self._state_rows = wp.zeros((self.num_worlds, self._state_size), dtype=float, device=self.device)
        self._host: dict[str, np.ndarray] = {}
        """Bound Data fields: views of the device arrays on the CPU, mirrors on a GPU."""
        self._model_host: dict[str, np.ndarray] = {}
        """Per-world model fields, the same way."""
        self._graphs: dict[int, object] = {}
        limits = mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS
        self._fatal_overflows = int(mjw.OverflowType.ALL & ~limits)
        # Kernels print the iteration limits as they hit them; C MuJoCo does not, and neither is a failure.
        self.model.opt.warn_overflow = int(self.model.opt.warn_overflow) & ~int(limits)
        self._torch_device = torch.device("cuda", self.device.ordinal) if self.device.is_cuda else torch.device("cpu")
        self._warp_stream = self._warp_stream_for_torch = None
        if self.arrays == "torch" and self.device.is_cuda:
            self._warp_stream = wp.Stream(self.device)
            self._warp_stream_for_torch = torch.cuda.ExternalStream(
                self._warp_stream.cuda_stream, device=self._torch_device
            )
        for name in ("qpos", "qvel", "sensordata"):  # failures() reads them
            self.bind(name)

    # Arrays between the env (numpy) and the device -----------------------------------------------

    def _view(self, array) -> np.ndarray:
        host = self._wp.to_torch(array) if self.arrays == "torch" else array.numpy()
        if host.ndim == 1:  # a per-world scalar field
            host = host.reshape(self.num_worlds)
        return host

    @contextlib.contextmanager
    def _launch_scope(self):
        """Warp's work of one call, on the device. With torch tensors bound on a GPU it runs on a stream of the
        backend's own (a CUDA graph cannot be captured on torch's legacy default stream), after the torch work
        queued on torch's current stream so far and before any queued there after it, so that the env's torch
        arithmetic and warp's kernels see each other's writes in order without the host waiting. No torch work
        belongs inside the scope: it would be queued on torch's stream, unordered with warp's."""
        with self._wp.ScopedDevice(self.device):
            if self._warp_stream is None:
                yield
                return
            torch_stream = torch.cuda.current_stream(self._torch_device)
            self._warp_stream_for_torch.wait_stream(torch_stream)
            with self._wp.ScopedStream(self._warp_stream):
                yield
            torch_stream.wait_stream(self._warp_stream_for_torch)

    def _mask(self, ids):
        """(N,) bool of the worlds ids, an array of the bound kind."""
        if self.arrays == "torch":
            mask = torch.zeros(self.num_worlds, dtype=torch.bool, device=self._torch_device)
        else:
            mask = np.zeros(self.num_worlds, dtype=bool)
        mask[ids] = True
        return mask

    def bind(self, name: str) -> np.ndarray:
        if name not in self._host:
            array = getattr(self.data, name, None)
            if array is None or not hasattr(array, "numpy"):
                raise BackendError(f"the warp backend has no Data field {name!r} to bind")
            host = self._view(array)
            # On the CPU device numpy() is a view of the device array; a mirror must be a copy of its own.
            self._host[name] = host.copy() if self._mirrored else host
        return self._host[name]

    def expand(self, name: str) -> np.ndarray:
        if name in self._model_host:
            return self._model_host[name]
        if name in WARP_UNSUPPORTED_FIELDS:
            raise BackendError(f"the warp backend cannot give {name!r} per-world values (MuJoCo Warp shares it)")
        shared = getattr(self.model, name, None)
        if shared is None or not hasattr(shared, "numpy"):
            raise BackendError(f"the warp backend has no model field {name!r} to expand")
        self._expand_field(name)
        if name in _SET_CONST_INPUTS:
            for derived in _SET_CONST_OUTPUTS:
                self._expand_field(derived)
        return self._model_host[name]

    def _expand_field(self, name: str) -> None:
        if name in self._model_host:
            return
        wp = self._wp
        shared = getattr(self.model, name)
        values = shared.numpy()
        if values.shape[0] != 1:
            raise BackendError(f"model field {name!r} is not batchable in MuJoCo Warp (shape {values.shape})")
        per_world = np.repeat(values, self.num_worlds, axis=0)
        array = wp.array(per_world, dtype=shared.dtype, device=self.device)
        setattr(self.model, name, array)
        # Graphs captured before hold the shared array's address.
        self._graphs.clear()
        self._model_host[name] = self._view(array) if not self._mirrored else per_world

    def _push(self) -> None:
        if not self._mirrored:
            return
        wp = self._wp
        for name, host in self._host.items():
            wp.copy(getattr(self.data, name), wp.array(host, dtype=getattr(self.data, name).dtype, device="cpu"))
        for name, host in self._model_host.items():
            wp.copy(getattr(self.model, name), wp.array(host, dtype=getattr(self.model, name).dtype, device="cpu"))

    def _pull(self) -> None:
        if not self._mirrored:
            return
        for name, host in self._host.items():
            host[...] = self._view(getattr(self.data, name))

    # The calls -------------------------------------------------------------------------------------

    def set_const(self, ids: np.ndarray) -> None:
        """MuJoCo Warp recomputes the constants of every world (those of worlds not in ids do not change)."""
        self._push()
        with self._launch_scope():
            self._mjw.set_const(self.model, self.data)
        self._pull()

    def reset_state(self, ids: np.ndarray, state: np.ndarray) -> None:
        wp = self._wp
        self._push()
        active = self._mask(ids)
        if self.arrays == "torch":
            # Torch's writes come before the launch scope, whose stream waits for them (inside it they would be
            # queued on torch's stream after that wait).
            if self._state_rows_view is None:
                self._state_rows_view = wp.to_torch(self._state_rows)
            self._state_rows_view[ids] = constant(state, self._state_rows_view)
            active = wp.from_torch(active)
        with self._launch_scope():
            if self.arrays == "numpy":
                rows = np.zeros((self.num_worlds, self._state_size))
                rows[ids] = state
                self._state_rows.assign(rows.astype(np.float32))
                active = wp.array(active, dtype=bool)
            self._mjw.set_state(self.model, self.data, self._state_rows, int(_INTEGRATION), active)
        self._pull()

    def forward(self, ids: np.ndarray) -> None:
        """MuJoCo Warp's forward runs every world: the other worlds' sensors are put back as they were, since
        theirs describe the state before their last physics step (as inside mj_step), not the state now."""
        sensordata = self.bind("sensordata")
        kept = ~self._mask(ids)
        # Whole copies and a select, not a gather by the mask (which would wait for the device).
        saved = sensordata.clone() if self.arrays == "torch" else sensordata.copy()
        self._push()
        with self._launch_scope():
            self._mjw.forward(self.model, self.data)
        self._pull()
        xp = torch if self.arrays == "torch" else np
        sensordata[...] = xp.where(kept[:, None], saved, sensordata)
        if self._mirrored:
            self._push()

    def _run_steps(self, nstep: int) -> None:
        for _ in range(nstep):
            self._mjw.step(self.model, self.data)

    def step(self, nstep: int) -> np.ndarray:
        wp = self._wp
        self._push()
        with self._launch_scope():
            self.data.overflow.zero_()
            if self.device.is_cuda:
                graph = self._graphs.get(nstep)
                if graph is None:
                    with wp.ScopedCapture() as capture:
                        self._run_steps(nstep)
                    graph = self._graphs[nstep] = capture.graph
                wp.capture_launch(graph)
            else:
                self._run_steps(nstep)
        self._pull()
        return self._overflowed()

    def _overflowed(self) -> np.ndarray:
        """(N,) worlds whose buffers overflowed in the last call (their physics dropped contacts or constraints),
        or whose accelerations went bad; a solver that stopped at its iteration limit is not a failure (C MuJoCo
        stops there silently too)."""
        if self.arrays == "torch":
            if self._overflow_view is None:  # a view of the device array, made once
                self._overflow_view = self._view(self.data.overflow).reshape(self.num_worlds)
            overflow = self._overflow_view
        else:
            overflow = self.data.overflow.numpy().reshape(self.num_worlds)
        return (overflow & self._fatal_overflows) != 0

    def failures(self) -> np.ndarray:
        qpos, qvel, sensordata = self._host["qpos"], self._host["qvel"], self._host["sensordata"]
        xp = torch if self.arrays == "torch" else np
        finite = xp.isfinite(qpos).all(axis=1) & xp.isfinite(qvel).all(axis=1) & xp.isfinite(sensordata).all(axis=1)
        return ~finite


def make_physics(
    backend: str,
    model: mujoco.MjModel,
    num_worlds: int,
    *,
    num_threads: int,
    device: str = "cpu",
    contacts_per_world: int = 32,
    constraints_per_world: int = 192,
    arrays: str = "numpy",
) -> PhysicsBatch:
    """The backend's N worlds of model: 'mujoco' (mujoco.batch, CPU threads) or 'warp' (MuJoCo Warp on device),
    binding arrays of the kind `arrays` says (resolved_arrays)."""
    arrays = resolved_arrays(arrays, device)
    if backend == "mujoco":
        if device != "cpu":
            raise BackendError(f"physics.backend 'mujoco' runs on the CPU; physics.device {device!r} needs 'warp'")
        return MujocoBatchPhysics(model, num_worlds, num_threads, arrays=arrays)
    if backend == "warp":
        return WarpPhysics(model, num_worlds, device, contacts_per_world, constraints_per_world, arrays=arrays)
    raise BackendError(f"physics.backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def resolved_arrays(arrays: str, device: str) -> str:
    """physics.arrays made definite: 'auto' is torch on a GPU device, numpy on the CPU."""
    if arrays not in ARRAY_LIBRARIES:
        raise BackendError(f"physics.arrays must be one of {', '.join(ARRAY_LIBRARIES)}, got {arrays!r}")
    if arrays == "auto":
        return "numpy" if device == "cpu" else "torch"
    return arrays
