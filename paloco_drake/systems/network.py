"""Policy networks as LeafSystems: a feed-forward network on the concatenation of named input ports.

The network is evaluated as plain matrices (numpy, float32, the weights' precision): for the
small batch-one MLPs of the policies this avoids torch's per-call overhead, and it gives the
torch module's numbers to float32 round-off (tests/test_drake_controller.py). A torch module
can be run instead (``TorchNetwork``), e.g. for an architecture that is not a plain MLP.

Threads: a batch-one matrix-vector product gains nothing from BLAS threads, and on a busy machine loses
badly to them (0.33 ms against 0.53 ms for PA-LOCO's three networks, measured with another job running; a
composed script with the default threads measured 4.5 ms a call under load). So every network call here
(``MatrixMlp``, ``TorchNetwork``, ``TorchPolicy``) runs inside ``inference_threads``: one BLAS thread and one
torch thread for the call, the process's own settings restored after it (a few microseconds, threadpoolctl's
controllers found once). No caller has to set anything, and nothing outside the call is changed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

NetworkFunction = Callable[[np.ndarray], np.ndarray]
"""Maps one input vector (the concatenated input ports) to one output vector."""


class InferenceThreads:
    """A context manager: one BLAS thread (and with torch=True one torch intra-op thread) inside, the process's
    settings restored on leaving. Re-entrant; the BLAS libraries are found (threadpoolctl) at the first use."""

    def __init__(self, torch_threads: bool = False):
        self._torch_threads = torch_threads
        self._blas_libraries: list | None = None
        self._saved: list[tuple[object, int]] = []
        self._saved_torch: int | None = None
        self._depth = 0

    def __enter__(self) -> InferenceThreads:
        self._depth += 1
        if self._depth > 1:
            return self
        if self._blas_libraries is None:
            from threadpoolctl import ThreadpoolController

            self._blas_libraries = list(ThreadpoolController().select(user_api="blas").lib_controllers)
        self._saved = []
        for library in self._blas_libraries:
            threads = library.get_num_threads()
            if threads != 1:
                library.set_num_threads(1)
                self._saved.append((library, threads))
        if self._torch_threads:
            threads = torch.get_num_threads()
            self._saved_torch = threads if threads != 1 else None
            if threads != 1:
                torch.set_num_threads(1)
        return self

    def __exit__(self, *exception) -> None:
        self._depth -= 1
        if self._depth > 0:
            return
        for library, threads in self._saved:
            library.set_num_threads(threads)
        self._saved = []
        if self._saved_torch is not None:
            torch.set_num_threads(self._saved_torch)
            self._saved_torch = None


inference_threads = InferenceThreads()
"""One BLAS thread for a numpy network call (MatrixMlp)."""
torch_inference_threads = InferenceThreads(torch_threads=True)
"""One BLAS and one torch thread for a torch module's call (TorchNetwork, TorchPolicy)."""


def limit_blas_threads() -> bool:
    """Limits this whole process's BLAS to one thread. Not needed by the library (its network calls limit their
    own threads, ``inference_threads``); kept for scripts written before that. False if threadpoolctl is absent."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return False
    threadpool_limits(1, user_api="blas")
    return True


def _elu_in_place(y: np.ndarray, scratch: np.ndarray) -> None:
    """y <- ELU(y) = max(y, exp(min(y, 0)) - 1) (alpha 1); `scratch`, of y's shape and dtype, is overwritten.

    exp - 1 rather than expm1: numpy's float32 exp is vectorized and about 3x faster than its expm1 here, and
    the difference, below 1e-7 in absolute terms, stays far inside the float32 agreement with torch.
    """
    negative_part = np.minimum(y, 0.0, out=scratch)
    np.exp(negative_part, out=negative_part)
    negative_part -= 1.0
    np.maximum(y, negative_part, out=y)


def _relu_in_place(y: np.ndarray, scratch: np.ndarray) -> None:
    np.maximum(y, 0.0, out=y)


def _tanh_in_place(y: np.ndarray, scratch: np.ndarray) -> None:
    np.tanh(y, out=y)


_NUMPY_ACTIVATIONS: dict[type[torch.nn.Module], Callable[[np.ndarray, np.ndarray], None]] = {
    torch.nn.ELU: _elu_in_place,
    torch.nn.ReLU: _relu_in_place,
    torch.nn.Tanh: _tanh_in_place,
}
"""In-place numpy versions of the activation layers MatrixMlp runs: activation(y, scratch), where scratch is a
buffer of y's shape that an activation may overwrite (so that none allocates at each call)."""


class MatrixMlp:
    """y = W_n act(... act(W_1 x + b_1) ...) + b_n in numpy, from a torch Sequential of Linear and activation layers.

    Each Linear layer writes into its own preallocated float32 buffer and activations work in place: for these
    batch-one networks numpy's per-call cost, not arithmetic, is most of the time beyond the first layer.
    """

    def __init__(self, sequential: torch.nn.Sequential):
        self.layers: list[tuple[np.ndarray, np.ndarray, list[Callable[[np.ndarray, np.ndarray], None]]]] = []
        """(W, b, activations applied after it), one entry per Linear layer."""
        for module in sequential:
            if isinstance(module, torch.nn.Linear):
                weight = module.weight.detach().cpu().numpy().astype(np.float32)
                bias = module.bias.detach().cpu().numpy().astype(np.float32)
                # W (out x in) row-major: W @ x is BLAS's fastest matrix-vector product for one input.
                self.layers.append((np.ascontiguousarray(weight), bias, []))
            elif (
                type(module) in _NUMPY_ACTIVATIONS
                and (not isinstance(module, torch.nn.ELU) or module.alpha == 1.0)
                and self.layers
            ):
                self.layers[-1][2].append(_NUMPY_ACTIVATIONS[type(module)])
            else:
                raise TypeError(
                    f"MatrixMlp runs Linear layers, each followed by ELU / ReLU / Tanh or not, not {module!r}"
                )
        if not self.layers:
            raise TypeError("MatrixMlp needs at least one Linear layer")
        self._buffers = [np.empty(weight.shape[0], dtype=np.float32) for weight, _, _ in self.layers]
        self._scratch = [np.empty_like(buffer) for buffer in self._buffers]
        self.input_size = self.layers[0][0].shape[1]
        self.output_size = self.layers[-1][0].shape[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        with inference_threads:
            return self.evaluate(x)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """The network's output under whatever thread settings are in force (__call__ sets one BLAS thread)."""
        y = np.asarray(x, dtype=np.float32)
        for (weight, bias, activations), buffer, scratch in zip(self.layers, self._buffers, self._scratch):
            y = np.matmul(weight, y, out=buffer)
            y += bias
            for activation in activations:
                activation(y, scratch)
        # A new float64 array: the buffers are reused by the next call.
        return y.astype(np.float64)


class TorchNetwork:
    """A torch module as a NetworkFunction (batch of one, float32)."""

    def __init__(self, module: torch.nn.Module, input_size: int, output_size: int):
        self.module = module.eval()
        self.input_size, self.output_size = int(input_size), int(output_size)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        with torch_inference_threads, torch.inference_mode():
            y = self.module(torch.as_tensor(np.asarray(x), dtype=torch.float32)[None])
        return y.reshape(-1).double().numpy()


class NetworkSystem(LeafSystem):
    """output = network(concatenation of the input ports, in the order given); no state, direct feedthrough.

    A sampled controller holds the result downstream (ActionMixer's discrete state), so the network
    is evaluated when that hold's periodic event reads it, not at every plant step.

    .. pydrake_system::
        name: NetworkSystem
        input_ports:
        - (one per entry of input_sizes)
        output_ports:
        - (output_name)
    """

    def __init__(self, network: NetworkFunction, input_sizes: Sequence[tuple[str, int]], output_name: str):
        super().__init__()
        self._network = network
        total = sum(size for _, size in input_sizes)
        if getattr(network, "input_size", total) != total:
            raise ValueError(f"the network takes {network.input_size} inputs, the ports give {total}")
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in input_sizes}
        self._ports = tuple(self._inputs.values())
        self._output_size = int(network.output_size)
        self._output = self.DeclareVectorOutputPort(output_name, self._output_size, self._calc_output)
        self._raise_on_non_finite = True

    def input_port(self, name: str) -> InputPort:
        return self._inputs[name]

    def output_port(self) -> OutputPort:
        return self._output

    def evaluate(self, context: Context) -> np.ndarray:
        return self._output.Eval(context)

    def pass_non_finite_outputs(self) -> None:
        """From now on an output with a NaN or an infinity goes out as NaN in every entry instead of raising (a
        misshapen one still raises). Call it before a Context is made.

        The default raises, so that an evaluation stops with an error. A controller on a robot must not stop so:
        the deploy Diagram calls this on its networks, and its safety supervisor damps the robot on a non-finite
        q* (paloco_drake.deploy.safety). NaN rather than the value itself: an action clip would turn an infinity
        into a number, while a NaN stays NaN through the clip and through every network downstream.
        """
        self._raise_on_non_finite = False

    def _calc_output(self, context: Context, output: BasicVector) -> None:
        x = np.concatenate([port.Eval(context) for port in self._ports])
        y = self._network(x)
        # A finite sum means every entry is finite (a NaN or an infinity carries into the sum); only a non-finite
        # sum, which an overflow of finite entries can also give, needs the entrywise test.
        finite = bool(np.isfinite(y.sum())) or bool(np.isfinite(y).all())
        if y.shape != (self._output_size,) or (self._raise_on_non_finite and not finite):
            raise RuntimeError(
                f"{self.get_name() or type(self).__name__} at t = {context.get_time():.3f} s returned a non-finite "
                f"or misshapen output {y!r}"
            )
        output.SetFromVector(y if finite else np.full(self._output_size, np.nan))
