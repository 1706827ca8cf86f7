"""Several NNCs of one architecture evaluated as one batched network, for seed studies.

Training eight seeds of a small network one after the other spends its time in per-operation overhead,
not in arithmetic. :class:`NNCEnsemble` stacks the members' weights, ``(E, out, in)`` per layer, and
evaluates every member with one batched matrix product per layer. Trained on the sum of the members'
losses, each member follows the path it would follow alone: the gradient of the sum with respect to a
member's weights is that member's gradient, and Adam, RMSprop and SGD update every weight from its own
gradient. Only the rounding of the batched products may differ from the single ones.
"""

from __future__ import annotations

import copy
from typing import Sequence

import torch
from torch import nn

from .nnc import NNC, check_input_dtype

__all__ = ["NNCEnsemble"]


class NNCEnsemble(nn.Module):
    """``E`` open-loop or closed-loop NNCs of one architecture, e.g. each built after its own seed.

    ``ensemble(k, x)`` returns ``(E, batch, m)``: member ``e``'s control for ``x[e]`` (closed loop, ``x`` of
    shape ``(E, batch, n)``) or for step ``k`` (open loop). ``schedule(T)`` is ``(T, E, m)``, so a rollout
    from ``E`` copies of the initial state runs every member at once. :meth:`member` gives one member back
    as a plain :class:`NNC`.

    The members must share one dtype, the ensemble's; a floating-point ``x`` or ``k`` of another dtype raises
    ``ValueError``, as for an NNC.
    """

    def __init__(self, members: Sequence[NNC]):
        super().__init__()
        members = list(members)
        if not members or not all(isinstance(m, NNC) for m in members):
            raise ValueError("members must be a non-empty sequence of NNCs")
        shapes = [[tuple(p.shape) for p in m.parameters()] for m in members]
        if any(s != shapes[0] for s in shapes) or any(m.closed_loop != members[0].closed_loop for m in members):
            raise ValueError("members must share one architecture (layer sizes and open or closed loop)")
        dtypes = sorted({str(p.dtype) for m in members for p in m.parameters()})
        if len(dtypes) > 1:  # stacking them would promote some layers and not others
            raise ValueError(f"members must share one dtype, got {', '.join(dtypes)}: convert them alike (.double())")
        first = members[0]
        self.template = copy.deepcopy(first)  # the architecture: activations, output map, input scaling
        self.layers = [i for i, layer in enumerate(first.net) if isinstance(layer, nn.Linear)]
        self.weights = nn.ParameterList(
            [nn.Parameter(torch.stack([m.net[i].weight.detach() for m in members]).clone()) for i in self.layers])
        self.biases = nn.ParameterList(
            [nn.Parameter(torch.stack([m.net[i].bias.detach() for m in members]).clone())
             if first.net[i].bias is not None else None for i in self.layers])
        for p in self.template.parameters():
            p.requires_grad_(False)

    @property
    def size(self) -> int:
        return self.weights[0].shape[0]

    def _net(self, h: torch.Tensor) -> torch.Tensor:
        """``h`` ``(E, batch, in)`` through every member's layers at once."""
        linear = 0
        for i, layer in enumerate(self.template.net):
            if isinstance(layer, nn.Linear):
                weight, bias = self.weights[linear], self.biases[linear]
                h = torch.bmm(h, weight.transpose(1, 2)) if bias is None else \
                    torch.baddbmm(bias[:, None, :], h, weight.transpose(1, 2))
                linear += 1
            else:
                h = layer(h)
        return self.template.output(h)

    def forward(self, k, x: torch.Tensor | None = None) -> torch.Tensor:
        t = self.template
        param = self.weights[0]
        check_input_dtype(x, param.dtype, "x", "NNCEnsemble", "its members")
        if t.closed_loop:
            if x is None or x.dim() != 3 or x.shape[0] != self.size or x.shape[2] != t.n_states:
                raise ValueError(f"x must have shape ({self.size}, batch, {t.n_states}) for a closed-loop ensemble")
            return self._net(x / t.state_scale)
        check_input_dtype(k, param.dtype, "k", "NNCEnsemble", "its members")
        k = torch.as_tensor(k, dtype=param.dtype, device=param.device).reshape(1, -1, 1)
        u = self._net(((k - t.time_offset) / t.time_scale).expand(self.size, -1, 1))
        batch = 1 if x is None else x.shape[-2]
        return u.expand(self.size, batch, t.n_controls) if u.shape[1] == 1 else u

    def schedule(self, T: int) -> torch.Tensor:
        """Open loop only: every member's ``u_0, ..., u_{T-1}`` as ``(T, E, m)``."""
        if self.template.closed_loop:
            raise ValueError("schedule: a closed-loop ensemble has no state-free schedule")
        return self.forward(torch.arange(T)).transpose(0, 1)

    def member(self, e: int) -> NNC:
        """Member ``e`` as a plain NNC with the ensemble's current weights."""
        if not 0 <= e < self.size:
            raise ValueError(f"e must lie in [0, {self.size}), got {e!r}")
        model = copy.deepcopy(self.template)
        with torch.no_grad():
            for n, i in enumerate(self.layers):
                model.net[i].weight.copy_(self.weights[n][e])
                if self.biases[n] is not None:
                    model.net[i].bias.copy_(self.biases[n][e])
        for p in model.parameters():
            p.requires_grad_(True)
        return model
