"""One code path over numpy arrays and torch tensors (the array API standard, through ``array_api_compat``).

The observation, privileged and action functions, and the training env's arithmetic above its simulator, are
written once against the namespace ``namespace(...)`` returns: numpy itself for numpy arrays, lists and scalars
(the CPU path, as fast as plain numpy code), ``array_api_compat.torch`` when an input is a torch tensor (the
MuJoCo Warp path, whose arrays stay on the simulator's device). Results keep the inputs' device; float inputs keep
their precision (float32 on the GPU, float64 on the CPU path), and constants are made in it (``constant``).
"""

from __future__ import annotations

import weakref
from types import ModuleType
from typing import Any

import numpy as np
from array_api_compat import array_namespace, device, is_torch_array

__all__ = [
    "TorchRandom",
    "as_float",
    "constant",
    "copy",
    "device",
    "flatnonzero",
    "host_array",
    "is_torch_array",
    "namespace",
]


def namespace(*arrays: Any) -> ModuleType:
    """The array namespace of the inputs: torch's (array_api_compat) if any is a torch tensor, else numpy."""
    for array in arrays:
        if is_torch_array(array):
            return array_namespace(array)
    return np


def as_float(array: Any, xp: ModuleType, like: Any = None) -> Any:
    """array as a float array of xp: numpy float64 (lists and scalars too) on the numpy path; on the torch path
    the dtype of `like` (a float tensor) or of the array itself if it is a float tensor, else float32."""
    if xp is np:
        return np.asarray(array, dtype=float)
    reference = like if like is not None else array
    dtype = reference.dtype if is_torch_array(reference) and xp.isdtype(reference.dtype, "real floating") else None
    if dtype is None:
        dtype = xp.float32
    target_device = device(like) if is_torch_array(like) else (device(array) if is_torch_array(array) else None)
    return xp.asarray(array, dtype=dtype, device=target_device)


_CONSTANTS: dict[tuple[int, Any, Any], Any] = {}


def constant(values: np.ndarray, like: Any) -> Any:
    """values (a numpy constant, never written to: e.g. a module's) as an array of like's namespace, float dtype
    and device; on the torch path copied once per (constant, dtype, device), so that a step loop copies no constant
    to the device. The copy is dropped with its constant, so that a temporary (copied at every call) leaves nothing
    behind."""
    if not is_torch_array(like):
        return values
    key = (id(values), like.dtype, like.device)
    converted = _CONSTANTS.get(key)
    if converted is None:
        values_array = np.asarray(values)
        if values_array.dtype.kind in "biu":  # masks and indices keep their kind
            converted = namespace(like).asarray(values_array, device=like.device)
        else:
            converted = as_float(values_array, namespace(like), like)
        _CONSTANTS[key] = converted
        # An id is reused only after its array is gone, and then its entry is gone first.
        weakref.finalize(values, _CONSTANTS.pop, key, None)
    return converted


def copy(array: Any) -> Any:
    """A copy of array, of its kind and on its device."""
    return array.clone() if is_torch_array(array) else np.array(array)


def flatnonzero(mask: Any) -> Any:
    """Indices (int64) where a 1-d mask is true, of its kind (on a GPU this waits for the mask)."""
    if is_torch_array(mask):
        return namespace(mask).nonzero(mask)[0]
    return np.flatnonzero(mask)


def host_array(array: Any) -> np.ndarray:
    """array as a numpy array on the host (a copy from a device; numpy arrays as they are)."""
    return array.detach().cpu().numpy() if is_torch_array(array) else np.asarray(array)


def to_float32_tensor(array: Any):
    """array as a float32 torch tensor on its device (a numpy array becomes a CPU tensor)."""
    import torch

    if is_torch_array(array):
        return array.to(torch.float32)
    return torch.from_numpy(np.asarray(array, dtype=np.float32))


class TorchRandom:
    """The subset of numpy's Generator that the training env draws with, drawing torch tensors on a device.

    ``uniform``, ``random`` and ``integers`` take numpy's arguments (scalar bounds, ``size``) and return tensors on
    `device`, of `dtype` for floats (int64 for integers). By default the draws come from a torch Generator on the
    device (nothing crosses to the host); with `host` (a numpy Generator) they are numpy's draws copied to the
    device, the very numbers the numpy path would draw from the same generator (for parity tests).
    """

    def __init__(self, seed, device, dtype=None, host: np.random.Generator | None = None):
        import torch

        self._torch = torch
        self.device = torch.device(device)
        self.dtype = torch.float32 if dtype is None else dtype
        self.host = host
        self.generator = torch.Generator(device=self.device)
        self.seed(seed)

    def seed(self, seed) -> None:
        """Restarts the stream from seed (an int, or a tuple of ints as numpy's SeedSequence takes)."""
        entropy = np.random.SeedSequence(seed).generate_state(2, dtype=np.uint64)
        self.generator.manual_seed(int(entropy[0] >> np.uint64(1)))
        if self.host is not None:
            self.host.bit_generator.state = np.random.default_rng(seed).bit_generator.state

    def state(self) -> dict:
        """The stream's state (what a checkpoint keeps)."""
        state = {"generator": self.generator.get_state()}
        if self.host is not None:
            state["host"] = self.host.bit_generator.state
        return state

    def set_state(self, state: dict) -> None:
        self.generator.set_state(state["generator"])
        if self.host is not None and "host" in state:
            self.host.bit_generator.state = state["host"]

    @staticmethod
    def _shape(size) -> tuple[int, ...]:
        if size is None:
            return ()
        return (int(size),) if np.ndim(size) == 0 else tuple(int(n) for n in size)

    def _from_host(self, values, dtype):
        return self._torch.as_tensor(np.asarray(values), dtype=dtype, device=self.device)

    def random(self, size=None, dtype=None):
        """Uniform in [0, 1); dtype np.float32 (numpy's float32 draw) gives float32, else the stream's dtype."""
        single = dtype is np.float32 or dtype == self._torch.float32
        tensor_dtype = self._torch.float32 if single else self.dtype
        if self.host is not None:
            return self._from_host(self.host.random(size, dtype=np.float32 if single else np.float64), tensor_dtype)
        return self._torch.rand(self._shape(size), generator=self.generator, device=self.device, dtype=tensor_dtype)

    def uniform(self, low=0.0, high=1.0, size=None):
        """Uniform in [low, high)."""
        if self.host is not None:
            return self._from_host(self.host.uniform(low, high, size), self.dtype)
        unit = self._torch.rand(self._shape(size), generator=self.generator, device=self.device, dtype=self.dtype)
        return low + (high - low) * unit

    def integers(self, low, high=None, size=None):
        """Integers in [low, high) (in [0, low) without high), int64."""
        if high is None:
            low, high = 0, low
        if self.host is not None:
            return self._from_host(self.host.integers(low, high, size), self._torch.int64)
        return self._torch.randint(int(low), int(high), self._shape(size), generator=self.generator, device=self.device)
