"""Neural ODE controllers (NODECs) for continuous time, the paper's Fig. 7 (b) and (c).

A NODEC is an :class:`~neuralcontrol.NNC` evaluated at a real time ``t`` (open loop, ``u(t; w)``) or
at the state ``x(t)`` (closed loop, ``u(x(t); w)``), called as ``controller(t, x)`` by
:func:`neuralcontrol.solve`. What is specific to the paper's continuous-time experiments is the
initialisation, which its block-move sweep fixes: every weight and bias a constant, or Kaiming
uniform weights with constant biases.
"""

from __future__ import annotations

import math
from typing import Optional

import torch
from torch import nn

from .nnc import NNC, check_dtype

__all__ = ["NODEC"]

INITS = ("default", "constant", "kaiming")


class NODEC(NNC):
    """An NNC in continuous time with the paper's initialisations.

    It takes the arguments of :class:`~neuralcontrol.NNC` (except ``bias_init``) and two more.

    Args:
        init: ``"default"`` (PyTorch's), ``"constant"`` (every weight and bias ``init_value``; the
            paper's layer sweep uses 1e-2) or ``"kaiming"`` (Kaiming-uniform weights, biases
            ``init_value``; the paper's ``J5`` runs).
        init_value: the constant of ``"constant"`` and the biases of ``"kaiming"``.
        dtype: as for an NNC: the network is initialised as without it and then converted, so
            ``NODEC(..., dtype=torch.float64)`` has exactly the weights of ``NODEC(...).double()``
            (a constant ``init_value`` is its float32 rounding in either).

    Called with a time ``t`` or a state ``x`` of another floating-point dtype than its parameters, a NODEC
    raises ``ValueError``, as an NNC does.
    """

    _time_name = "t"

    def __init__(self, n_controls: int = 1, *, init: str = "default", init_value: float = 1e-2,
                 dtype: Optional[torch.dtype] = None, **kwargs):
        if "bias_init" in kwargs:
            raise ValueError("bias_init: use init and init_value for a NODEC")
        if init not in INITS:
            raise ValueError(f"init must be one of {INITS}, got {init!r}")
        init_value = float(init_value)
        if not math.isfinite(init_value):
            raise ValueError(f"init_value must be finite, got {init_value!r}")
        dtype = check_dtype(dtype)
        super().__init__(n_controls, **kwargs)
        self.init = init
        for layer in self.net:
            if not isinstance(layer, nn.Linear):
                continue
            if init == "constant":
                nn.init.constant_(layer.weight, init_value)
            elif init == "kaiming":
                nn.init.kaiming_uniform_(layer.weight)
            if init != "default" and layer.bias is not None:
                nn.init.constant_(layer.bias, init_value)
        if dtype is not None:  # after this initialisation, not before: .double() converts what it drew
            self.to(dtype)
