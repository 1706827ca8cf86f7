"""Argument checks shared by the library: each raises ``ValueError`` naming the argument.

They run before any work is done, so a bad call fails at once with a message a reader can act on.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Sequence

import torch

__all__ = [
    "check_positive_int",
    "check_nonnegative_int",
    "check_positive",
    "check_nonnegative",
    "check_bounds",
    "check_finite",
    "check_state",
    "check_device",
]


def check_positive_int(value, name: str) -> int:
    """Return ``value`` as an int, or raise if it is not an integer > 0 (``T``, epochs, sizes)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value <= 0:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_nonnegative_int(value, name: str) -> int:
    """Return ``value`` as an int, or raise if it is not an integer >= 0 (lead times)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def _check_real(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def check_positive(value, name: str) -> float:
    """Return ``value`` as a float, or raise if it is not finite and > 0."""
    value = _check_real(value, name)
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def check_nonnegative(value, name: str) -> float:
    """Return ``value`` as a float, or raise if it is not finite and >= 0."""
    value = _check_real(value, name)
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return value


def check_bounds(lower, upper, name: str = "bounds") -> tuple[float, float]:
    """Return ``(lower, upper)`` as floats, or raise if either is NaN or ``lower > upper``."""
    for value, which in ((lower, "lower"), (upper, "upper")):
        if isinstance(value, bool) or not isinstance(value, Real) or math.isnan(value):
            raise ValueError(f"{name}: {which} bound must be a real number, got {value!r}")
    if lower > upper:
        raise ValueError(f"{name}: lower bound {lower!r} is greater than upper bound {upper!r}")
    return float(lower), float(upper)


def check_finite(tensor: torch.Tensor, name: str) -> torch.Tensor:
    """Raise if ``tensor`` holds a NaN or an infinity."""
    if not torch.is_tensor(tensor):
        raise ValueError(f"{name} must be a torch.Tensor, got {type(tensor).__name__}")
    if not torch.isfinite(tensor).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return tensor


def check_state(x: torch.Tensor, n: int, name: str = "x0") -> torch.Tensor:
    """Check a batch of states: a finite real floating-point tensor of shape ``(batch, n)``."""
    if not torch.is_tensor(x):
        raise ValueError(f"{name} must be a torch.Tensor of shape (batch, {n}), got {type(x).__name__}")
    if not x.dtype.is_floating_point:
        raise ValueError(f"{name} must be a real floating-point tensor, got dtype {x.dtype}")
    if x.dim() != 2 or x.shape[1] != n:
        raise ValueError(f"{name} must have shape (batch, {n}), got {tuple(x.shape)}")
    return check_finite(x, name)


def check_hidden_sizes(hidden: Sequence[int], name: str = "hidden") -> tuple[int, ...]:
    """Return hidden layer sizes as a tuple of positive ints (an empty tuple is allowed)."""
    try:
        sizes = tuple(hidden)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of positive integers, got {hidden!r}") from None
    for i, size in enumerate(sizes):
        check_positive_int(size, f"{name}[{i}]")
    return tuple(int(s) for s in sizes)


def check_device(device, name: str = "device"):
    """Return ``device`` as a ``torch.device`` (``None`` stays ``None``), or raise when torch does not know
    it or this machine does not have it (``"gpu"``, ``"cuda:7"`` on a one-GPU machine, CUDA without a GPU)."""
    if device is None:
        return None
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"{name} must be a torch device such as 'cpu', 'cuda' or 'cuda:0', got {device!r}") from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"{name}={device!r}: this machine has no CUDA GPU that torch can use; use 'cpu'")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(f"{name}={device!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    elif dev.type == "mps" and not torch.backends.mps.is_available():
        raise ValueError(f"{name}={device!r}: MPS is not available on this machine; use 'cpu'")
    return dev
