"""Policy networks as LeafSystems: a feed-forward network on the concatenation of named input ports.

The network is evaluated as plain matrices (numpy, float32, the weights' precision): for the
small batch-one MLPs of the policies this avoids torch's per-call overhead, and it gives the
torch module's numbers to float32 round-off (tests/test_drake_controller.py). A torch module
can be run instead (``TorchNetwork``), e.g. for an architecture that is not a plain MLP.

Threads: a batch-one matrix-vector product gains nothing from BLAS threads, and on a busy machine loses
badly to them (0.33 ms against 0.53 ms for PA-LOCO's three networks, measured with another job running).
The entry points (simulate, evaluate, bench) call ``limit_blas_threads()``; a script may do the same.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

NetworkFunction = Callable[[np.ndarray], np.ndarray]


def limit_blas_threads() -> bool:
    """Limits this process's BLAS to one thread (with threadpoolctl, installed with scikit-learn); False if absent."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return False
    threadpool_limits(1, user_api="blas")
    return True


"""Maps one input vector (the concatenated input ports) to one output vector."""


def _elu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0)))


_NUMPY_ACTIVATIONS: dict[type[torch.nn.Module], Callable[[np.ndarray], np.ndarray]] = {
    torch.nn.ELU: _elu,
    torch.nn.ReLU: lambda x: np.maximum(x, 0.0),
    torch.nn.Tanh: np.tanh,
}


class MatrixMlp:
    """y = W_n act(... act(W_1 x + b_1) ...) + b_n in numpy, from a torch Sequential of Linear and activation layers."""

    def __init__(self, sequential: torch.nn.Sequential):
        self.layers: list[tuple[np.ndarray, np.ndarray] | Callable[[np.ndarray], np.ndarray]] = []
        for module in sequential:
            if isinstance(module, torch.nn.Linear):
                weight = module.weight.detach().cpu().numpy().astype(np.float32)
                bias = module.bias.detach().cpu().numpy().astype(np.float32)
                # W (out x in) row-major: W @ x is BLAS's fastest matrix-vector product for one input.
                self.layers.append((np.ascontiguousarray(weight), bias))
            elif type(module) in _NUMPY_ACTIVATIONS and (not isinstance(module, torch.nn.ELU) or module.alpha == 1.0):
                self.layers.append(_NUMPY_ACTIVATIONS[type(module)])
            else:
                raise TypeError(f"MatrixMlp runs Linear layers and ELU / ReLU / Tanh only, not {module!r}")
        linear = [layer for layer in self.layers if isinstance(layer, tuple)]
        if not linear:
            raise TypeError("MatrixMlp needs at least one Linear layer")
        self.input_size = linear[0][0].shape[1]
        self.output_size = linear[-1][0].shape[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y = np.asarray(x, dtype=np.float32)
        for layer in self.layers:
            y = layer[0] @ y + layer[1] if isinstance(layer, tuple) else layer(y)
        return y.astype(np.float64)


class TorchNetwork:
    """A torch module as a NetworkFunction (batch of one, float32)."""

    def __init__(self, module: torch.nn.Module, input_size: int, output_size: int):
        self.module = module.eval()
        self.input_size, self.output_size = int(input_size), int(output_size)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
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
        self._output_size = int(network.output_size)
        self._output = self.DeclareVectorOutputPort(output_name, self._output_size, self._calc_output)

    def input_port(self, name: str) -> InputPort:
        return self._inputs[name]

    def output_port(self) -> OutputPort:
        return self._output

    def evaluate(self, context: Context) -> np.ndarray:
        return self._output.Eval(context)

    def _calc_output(self, context: Context, output: BasicVector) -> None:
        x = np.concatenate([port.Eval(context) for port in self._inputs.values()])
        y = self._network(x)
        if y.shape != (self._output_size,) or not np.all(np.isfinite(y)):
            raise RuntimeError(
                f"{self.get_name() or type(self).__name__} at t = {context.get_time():.3f} s returned a non-finite "
                f"or misshapen output {y!r}"
            )
        output.SetFromVector(y)
