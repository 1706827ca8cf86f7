"""Neural network controllers (NNCs) for discrete time, the paper's Fig. 1 (b) and (c).

Open loop: ``u_k = NNC(k)`` (``k`` mapped to [-1, 1] when ``time_range`` is given). Closed loop:
``u_k = NNC(x_k)``. Both are called as
``controller(k, x_k)`` by :func:`neuralcontrol.rollout`, so either kind drops into the same rollout.

An NNC computes in the dtype of its parameters (float32 unless built with ``dtype=`` or converted with
``.double()``) and refuses a floating-point input of another dtype rather than mix precisions.
"""

from __future__ import annotations

from typing import Callable, Optional, Sequence

import torch
from torch import nn

from .._checks import check_bounds, check_hidden_sizes, check_positive_int

__all__ = ["NNC", "mlp"]

_CONVERSIONS = {torch.float64: ".double()", torch.float32: ".float()", torch.float16: ".half()",
                torch.bfloat16: ".bfloat16()"}


def check_dtype(dtype, name: str = "dtype") -> Optional[torch.dtype]:
    """``None`` or a floating-point torch dtype (``torch.float64``), else ``ValueError``."""
    if dtype is not None and not (isinstance(dtype, torch.dtype) and dtype.is_floating_point):
        raise ValueError(f"{name} must be a floating-point torch dtype such as torch.float64, or None, got {dtype!r}")
    return dtype


def check_input_dtype(value, dtype: torch.dtype, name: str, owner: str, built: str = "") -> None:
    """Refuse a floating-point tensor ``value`` whose dtype is not the controller's ``dtype``: torch would fail
    deep inside the network (a float64 state in a float32 layer) or compute silently in the wider dtype.
    ``built``: what takes ``dtype=`` (the controller itself by default)."""
    if torch.is_tensor(value) and value.dtype != dtype and value.is_floating_point():
        convert = _CONVERSIONS.get(value.dtype, f".to({value.dtype})")
        raise ValueError(f"{name} is {value.dtype} but the {owner}'s parameters are {dtype}: build "
                         f"{built or 'the ' + owner} with dtype={value.dtype} or convert the {owner} with {convert}, "
                         f"or give {name} as {dtype}")


def mlp(
    n_inputs: int,
    n_outputs: int,
    hidden: Sequence[int],
    activation: Callable[[], nn.Module] = nn.ReLU,
    output_bias: bool = True,
) -> nn.Sequential:
    """``Linear -> activation`` for each hidden size, then a final ``Linear`` to ``n_outputs``."""
    n_inputs = check_positive_int(n_inputs, "n_inputs")
    n_outputs = check_positive_int(n_outputs, "n_outputs")
    sizes = (n_inputs,) + check_hidden_sizes(hidden)
    layers: list[nn.Module] = []
    for width_in, width_out in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(width_in, width_out), activation()]
    layers.append(nn.Linear(sizes[-1], n_outputs, bias=output_bias))
    return nn.Sequential(*layers)


class NNC(nn.Module):
    """An MLP controller ``u_k(.; w)`` with an optional output map for bounded or integer controls.

    Args:
        n_controls: ``m``, the size of ``u_k``.
        n_states: ``n``; required in closed loop, where it is the network's input size.
        closed_loop: ``False`` for ``u_k(w)`` (input: the step ``k``), ``True`` for ``u_k(x_k; w)``.
        hidden: hidden layer sizes, e.g. ``(4,) * 5`` for the paper's Beverton–Holt NNC.
        activation: a zero-argument factory of the hidden activation, e.g. ``nn.ReLU``.
        output: a module applied to the last layer's output: ``SigmoidBound(0, 1)``,
            ``ClampBound(...)``, ``FloorPositivePart()``; ``None`` for an unbounded control.
        time_range: open loop only; ``(k_first, k_last)`` is mapped linearly onto [-1, 1] before the
            network sees it (``(0, T - 1)`` for a horizon ``T``); ``None`` feeds ``k`` as it is.
        output_bias: whether the last linear layer has a bias.
        bias_init: a constant for every hidden layer's initial bias (``None``: PyTorch's default).
            A small positive value keeps narrow ReLU layers from starting dead.
        state_scale: closed loop only; the network sees ``x / state_scale`` (a number, or one per
            state component), which keeps inputs of order one.
        dtype: the floating-point dtype of the parameters and buffers, e.g. ``torch.float64``; ``None`` keeps
            torch's default (float32). The network is initialised as without it and then converted, so
            ``NNC(..., dtype=torch.float64)`` has exactly the weights of ``NNC(...).double()`` from the same seed.

    Called with a floating-point ``x`` (or, open loop, a floating-point tensor of times ``k``) of another dtype
    than its parameters, an NNC raises ``ValueError``: build it with ``dtype=`` or convert it (``.double()``).
    """

    _time_name = "k"  # what the first argument is called in messages: a step here, a time for a NODEC

    def __init__(
        self,
        n_controls: int = 1,
        *,
        n_states: Optional[int] = None,
        closed_loop: bool = False,
        hidden: Sequence[int] = (4, 4, 4, 4, 4),
        activation: Callable[[], nn.Module] = nn.ReLU,
        output: Optional[nn.Module] = None,
        time_range: Optional[tuple[float, float]] = None,
        output_bias: bool = True,
        bias_init: Optional[float] = None,
        state_scale: float | Sequence[float] = 1.0,
        dtype: Optional[torch.dtype] = None,
    ):
        super().__init__()
        dtype = check_dtype(dtype)
        self.n_controls = check_positive_int(n_controls, "n_controls")
        self.closed_loop = bool(closed_loop)
        if self.closed_loop:
            if n_states is None:
                raise ValueError("n_states is required for a closed-loop NNC (it is the input size)")
            self.n_states = check_positive_int(n_states, "n_states")
            n_inputs = self.n_states
        else:
            self.n_states = None if n_states is None else check_positive_int(n_states, "n_states")
            n_inputs = 1
        if time_range is None:
            self.time_offset, self.time_scale = 0.0, 1.0
        else:
            first, last = check_bounds(*time_range, "time_range")
            if first == last:
                raise ValueError(f"time_range must span more than one step, got {time_range!r}")
            self.time_offset, self.time_scale = (first + last) / 2, (last - first) / 2
        scale = torch.as_tensor(state_scale, dtype=torch.float32).reshape(-1)
        if scale.numel() not in (1, n_inputs) or not torch.all(torch.isfinite(scale) & (scale > 0)):
            raise ValueError(f"state_scale must be positive, one value or one per state, got {state_scale!r}")
        self.register_buffer("state_scale", scale)
        self.net = mlp(n_inputs, self.n_controls, hidden, activation, output_bias)
        # the input layer, whose weight gives the dtype at every call, kept unregistered (it is net's already):
        # indexing the Sequential at every call would cost more than the dtype check itself
        object.__setattr__(self, "_input_layer", self.net[0])
        if bias_init is not None:
            bias_init = float(bias_init)
            for layer in list(self.net)[:-1]:
                if isinstance(layer, nn.Linear):
                    nn.init.constant_(layer.bias, bias_init)
        self.output = output if output is not None else nn.Identity()
        if dtype is not None:  # after the initialisation, so the weights are exactly those of .to(dtype)
            self.to(dtype)

    def forward(self, k: int | torch.Tensor, x: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Control for step ``k`` and states ``x`` of shape ``(batch, n)``; returns ``(batch, m)``."""
        if self.closed_loop:
            if x is None or not torch.is_tensor(x) or x.dim() != 2 or x.shape[1] != self.n_states:
                shape = None if x is None else tuple(getattr(x, "shape", ()))
                raise ValueError(f"x must have shape (batch, {self.n_states}) for a closed-loop NNC, got {shape}")
            check_input_dtype(x, self._input_layer.weight.dtype, "x", type(self).__name__)
            return self.output(self.net(x / self.state_scale))
        # open loop, x only gives the batch; a state of another dtype would still meet a control of this one
        check_input_dtype(x, self._input_layer.weight.dtype, "x", type(self).__name__)
        batch = 1 if x is None else x.shape[0]
        u = self._open_loop(k)
        return u.expand(batch, self.n_controls) if u.shape[0] == 1 else u

    def _open_loop(self, k) -> torch.Tensor:
        """``u`` at the steps or times ``k`` (a number or a 1-D tensor), ``(len(k), m)``."""
        # A solver calls this at every evaluation of a NODEC's vector field, where a few small torch calls are
        # the whole cost: the input layer gives the dtype, and the identity time map is skipped.
        weight = self._input_layer.weight
        check_input_dtype(k, weight.dtype, self._time_name, type(self).__name__)
        k = torch.as_tensor(k, dtype=weight.dtype, device=weight.device).reshape(-1, 1)
        if self.time_offset != 0.0 or self.time_scale != 1.0:
            k = (k - self.time_offset) / self.time_scale
        return self.output(self.net(k))

    def trajectory(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The control along a whole solution in one evaluation: times ``t`` ``(T,)`` and states ``x``
        ``(T, batch, n)`` give ``(T, batch, m)``, what calling the NNC at each time would give."""
        T, batch = x.shape[0], x.shape[1]
        if self.closed_loop:
            return self.forward(t, x.reshape(T * batch, -1)).reshape(T, batch, self.n_controls)
        check_input_dtype(x, self._input_layer.weight.dtype, "x", type(self).__name__)
        return self._open_loop(t)[:, None, :].expand(T, batch, self.n_controls)

    def schedule(self, T: int) -> torch.Tensor:
        """Open loop only: the whole control sequence ``u_0, ..., u_{T-1}`` as ``(T, m)``."""
        if self.closed_loop:
            raise ValueError("schedule: a closed-loop NNC has no state-free schedule")
        T = check_positive_int(T, "T")
        return self.forward(torch.arange(T))
