"""One training loop for every section: optimiser, seed, loss history, best model, checkpoints.

``loss_fn(model, epoch)`` returns a scalar tensor to minimise. The loss recorded for an epoch is the
loss of the parameters *before* that epoch's step, so the best model is exactly the one that gave the
best recorded loss. It is kept as a deep copy (cloned tensors), never as a reference to the live
``state_dict()``: a reference would silently follow the live weights to the last epoch.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
import random
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator, Optional

import numpy as np
import torch
from torch import nn
from tqdm import tqdm  # the plain bar: tqdm.auto warns on stderr in notebooks without ipywidgets

from ._checks import check_device, check_nonnegative_int, check_positive, check_positive_int, check_state
from .controllers.ensemble import NNCEnsemble
from .controllers.nnc import NNC
from .costs import FiniteHorizonCost
from .dynamics.base import DiscreteTimeSystem, rollout
from .dynamics.continuous import ControlledVectorField, Solution, solve

__all__ = ["TrainResult", "train", "train_members", "trajectory_loss", "solution_loss", "cosine_schedule",
           "late_gain", "seed_everything", "default_device", "load_checkpoint", "smallest_lr", "flushed_subnormals"]

OPTIMIZERS = {"adam": torch.optim.Adam, "rmsprop": torch.optim.RMSprop, "sgd": torch.optim.SGD}


def default_device() -> torch.device:
    """CUDA when a GPU is there, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def seed_everything(seed: int) -> None:
    """Seed Python's, NumPy's and torch's generators (CPU and every GPU)."""
    seed = check_nonnegative_int(seed, "seed")
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


@contextlib.contextmanager
def flushed_subnormals() -> Iterator[None]:
    """Flush subnormal floats to zero (x86 FTZ/DAZ) inside the block, then restore the mode.

    CPUs take a slow path for every subnormal operand, and saturating activations make them: the backward of
    CELU, ELU or a sigmoid multiplies by ``exp(z)``, subnormal in float32 for ``-104 < z < -87``, which a deep
    closed-loop network over a long horizon reaches (the dual-sourcing NNC over 1000 periods), and the matrix
    products that take those values then run many times slower. Flushing changes only values below ``1.2e-38``
    (float32). It is a per-thread mode; where the CPU cannot flush, the block runs unchanged.
    """
    already = sys.float_info.min * 0.5 == 0.0  # Python's floats run under the same mode: is it on already?
    if not already:
        torch.set_flush_denormal(True)
    try:
        yield
    finally:
        if not already:
            torch.set_flush_denormal(False)


def _rng_state() -> dict:
    # plain data only (tuples, ints, tensors), so that a checkpoint loads with weights_only=True
    kind, keys, pos, has_gauss, gauss = np.random.get_state()
    state = {"python": random.getstate(), "torch": torch.get_rng_state(),
             "numpy": (kind, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss))}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def _set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    kind, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


#: Marks a file written by :func:`train`; a file without it is not resumed from.
CHECKPOINT_FORMAT = "neuralcontrol.train checkpoint 1"
_CHECKPOINT_KEYS = {"format", "settings", "epoch", "model", "optimizer", "schedule", "history", "validation",
                    "best_loss", "best_epoch", "best_model", "rng"}


def load_checkpoint(path: str | os.PathLike, map_location=None) -> dict:
    """A checkpoint written by :func:`train`, loaded with ``weights_only=True`` (a file from elsewhere cannot
    run code). A damaged or foreign file raises ``ValueError`` naming it."""
    path = Path(path)
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as error:  # torch raises UnpicklingError, RuntimeError, EOFError, OSError ... by cause
        raise ValueError(f"checkpoint {str(path)!r} is not a neuralcontrol checkpoint "
                         f"(it does not load as weights: {type(error).__name__}: {str(error)[:200]})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT or not _CHECKPOINT_KEYS <= set(state):
        raise ValueError(f"checkpoint {str(path)!r} is not a neuralcontrol checkpoint (it lacks the fields "
                         f"neuralcontrol.train writes); delete it or pass another path")
    return state


def _check_writable(path: Path) -> None:
    """Fail before training, naming the path, when the checkpoint could not be saved."""
    if path.is_dir():
        raise ValueError(f"checkpoint {str(path)!r} is a directory; give a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"checkpoint {str(path)!r} cannot be written: {str(parent)!r} is not a writable directory")


def _clone_state(model: nn.Module) -> dict:
    return {name: tensor.detach().clone() for name, tensor in model.state_dict().items()}


@dataclass
class TrainResult:
    """What :func:`neuralcontrol.train` returns.

    ``model`` is the live model after the last step; ``best_model`` a separate copy holding the
    parameters with the lowest recorded loss ``best_loss`` (reached at ``best_epoch``), or, when
    training was validated, the lowest validation score (then ``best_loss`` is that score and
    ``validation`` lists every ``(epoch, score)``).
    """

    model: nn.Module
    best_model: nn.Module
    best_loss: float
    best_epoch: int
    history: list[float] = field(default_factory=list)
    resumed_from: Optional[int] = None
    validation: list[tuple[int, float]] = field(default_factory=list)


def train(
    model: nn.Module | Callable[[], nn.Module],
    loss_fn: Callable[[nn.Module, int], torch.Tensor],
    *,
    epochs: int,
    lr: float,
    optimizer: str = "adam",
    optimizer_kwargs: Optional[dict] = None,
    parameters: Optional[Iterable] = None,
    seed: Optional[int] = 0,
    device: Optional[torch.device | str] = None,
    checkpoint: Optional[str | os.PathLike] = None,
    checkpoint_every: int = 100,
    progress: bool = True,
    description: str = "training",
    lr_lambda: Optional[Callable[[int], float]] = None,
    validate: Optional[Callable[[nn.Module], float]] = None,
    validate_every: int = 25,
    stop: Optional[Callable[[nn.Module, int, float], bool]] = None,
) -> TrainResult:
    """Minimise ``loss_fn(model, epoch)`` for ``epochs`` epochs with Adam, RMSprop or SGD.

    One seed reproduces the run when ``model`` is a function that builds the controller
    (``train(lambda: NNC(...), loss_fn, seed=0, ...)``): the generators are seeded first, then the
    model is built, then trained, so its initialisation is part of the seeded run. A model passed
    already built keeps the initialisation it has; the seed then governs the training's random draws only.

    Args:
        model: the controller, or a function of no arguments that builds it (moved to ``device`` when
            one is given).
        loss_fn: returns a scalar tensor; called once per epoch.
        epochs: total number of epochs (a resumed run continues up to this number).
        lr: learning rate (for every parameter group without its own ``lr``).
        optimizer: ``"adam"``, ``"rmsprop"`` or ``"sgd"``.
        optimizer_kwargs: extra keyword arguments for the optimiser.
        parameters: parameters or parameter groups to optimise; default ``model.parameters()``.
        seed: seeds all generators before a fresh run (before ``model`` is built, when it is a
            function); ``None`` leaves them as they are.
        device: where to train; default: leave the model where it is.
        checkpoint: a file to save to every ``checkpoint_every`` epochs, on interruption and at the
            end; when the file exists the run resumes from it (weights, optimiser, history, RNG).
        progress: show a tqdm progress bar.
        lr_lambda: multiplies every group's learning rate by ``lr_lambda(epoch)`` (a
            ``LambdaLR`` schedule, saved in the checkpoint); ``None`` keeps it constant.
        validate: scores the current parameters (lower is better), e.g. an exact or a large-sample
            cost; called before the step of every ``validate_every``-th epoch and after the last
            one, and the best model is then the best-validated one rather than the lowest
            (noisy) training loss.
        stop: ``stop(model, epoch, loss)`` is asked after each epoch's loss is recorded and before its
            step; ``True`` ends training there, without that step (e.g. once a target is reached, so
            the last recorded loss belongs to the returned model).
    """
    epochs = check_positive_int(epochs, "epochs")
    lr = check_positive(lr, "lr")
    checkpoint_every = check_positive_int(checkpoint_every, "checkpoint_every")
    validate_every = check_positive_int(validate_every, "validate_every")
    device = check_device(device)
    if optimizer.lower() not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {sorted(OPTIMIZERS)}, got {optimizer!r}")
    path = Path(checkpoint) if checkpoint is not None else None
    if path is not None:
        _check_writable(path)
    resuming = path is not None and path.exists()
    saved = load_checkpoint(path, map_location="cpu") if resuming else None
    settings = {"optimizer": optimizer.lower(), "lr": lr, "optimizer_kwargs": dict(optimizer_kwargs or {}),
                "lr_lambda": lr_lambda is not None, "validate": validate is not None}
    if saved is not None:
        for name, value in settings.items():
            if saved["settings"].get(name) != value:
                raise ValueError(f"checkpoint {str(path)!r} was written with {name}={saved['settings'].get(name)!r}, "
                                 f"this run has {name}={value!r}; resume with the same setting or use a new checkpoint")
    if seed is not None:
        seed = check_nonnegative_int(seed, "seed")
    if not isinstance(model, nn.Module):
        if not callable(model):
            raise ValueError(f"model must be an nn.Module or a function that builds one, got {type(model).__name__}")
        if seed is not None and not resuming:
            seed_everything(seed)
            seed = None  # seeded once, before building: the initialisation is part of the run
        built = model()
        if not isinstance(built, nn.Module):
            raise ValueError(f"model() must return an nn.Module, got {type(built).__name__}")
        model = built
    if device is not None:
        model.to(device)
    params = list(model.parameters()) if parameters is None else list(parameters)
    # foreach: one multi-tensor update instead of a loop over the parameters; for the book's small networks
    # the loop's per-tensor overhead was half of an epoch on the CPU (the update itself is the same)
    opt = OPTIMIZERS[optimizer.lower()](params, lr=lr, **{"foreach": True, **(optimizer_kwargs or {})})
    schedule = torch.optim.lr_scheduler.LambdaLR(opt, lr_lambda) if lr_lambda is not None else None

    history: list[float] = []
    validation: list[tuple[int, float]] = []
    best_loss, best_epoch, best_state = math.inf, -1, _clone_state(model)
    start, resumed_from = 0, None
    if resuming:
        state = saved
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        if schedule is not None:
            schedule.load_state_dict(state["schedule"])
        history, best_loss, best_epoch = state["history"], state["best_loss"], state["best_epoch"]
        validation = state.get("validation", [])
        best_state = state["best_model"]
        start = resumed_from = state["epoch"]
        _set_rng_state(state["rng"])
    elif seed is not None:
        seed_everything(seed)

    def save(epoch: int) -> None:
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        torch.save({"format": CHECKPOINT_FORMAT, "settings": settings, "epoch": epoch, "model": model.state_dict(), "optimizer": opt.state_dict(),
                    "schedule": None if schedule is None else schedule.state_dict(),
                    "history": history, "validation": validation,
                    "best_loss": best_loss, "best_epoch": best_epoch,
                    "best_model": best_state, "rng": _rng_state()}, tmp)
        os.replace(tmp, path)  # atomic: an interrupted save never leaves a half-written checkpoint

    def _validated(epoch: int, best_loss: float, best_epoch: int, best_state: dict):
        model.eval()
        with torch.no_grad():
            score = float(validate(model))
        model.train()
        validation.append((epoch, score))
        if score < best_loss:
            return score, epoch, _clone_state(model)
        return best_loss, best_epoch, best_state

    bar = tqdm(range(start, epochs), desc=description, disable=not progress, initial=start, total=epochs)
    completed, stopped = start, False
    try:
        for epoch in bar:
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model, epoch)
            if not torch.is_tensor(loss) or loss.numel() != 1:
                raise ValueError("loss_fn must return a scalar tensor")
            value = float(loss.detach())
            if not math.isfinite(value):
                raise FloatingPointError(f"loss is {value} at epoch {epoch}; lower lr or check the model")
            history.append(value)
            if validate is None and value < best_loss:
                best_loss, best_epoch, best_state = value, epoch, _clone_state(model)
            elif validate is not None and epoch % validate_every == 0:
                best_loss, best_epoch, best_state = _validated(epoch, best_loss, best_epoch, best_state)
            if stop is not None and stop(model, epoch, value):
                completed = epoch + 1
                stopped = True
                break
            loss.backward()
            opt.step()
            if schedule is not None:
                schedule.step()
            if progress:
                bar.set_postfix(loss=f"{value:.4g}", best=f"{best_loss:.4g}", refresh=False)
            completed = epoch + 1
            if completed % checkpoint_every == 0:
                save(completed)
    except KeyboardInterrupt:
        del history[completed:]  # the interrupted epoch is repeated on resume
        save(completed)
        raise
    finally:
        bar.close()
    if validate is not None and not stopped and (not validation or validation[-1][0] != epochs):
        best_loss, best_epoch, best_state = _validated(epochs, best_loss, best_epoch, best_state)
    save(completed)

    best_model = copy.deepcopy(model)
    best_model.load_state_dict(best_state)
    return TrainResult(model=model, best_model=best_model, best_loss=best_loss, best_epoch=best_epoch,
                       history=history, resumed_from=resumed_from, validation=validation)


def train_members(build: Callable[[], NNC], seeds: Iterable[int], loss_fn: Callable[[NNCEnsemble, int], torch.Tensor],
                  *, epochs: int, lr: float, optimizer: str = "adam", description: str = "members") -> list[float]:
    """The best loss of one NNC per seed, every member trained at once as an :class:`~neuralcontrol.NNCEnsemble`
    (each built by ``build()`` right after :func:`seed_everything` with its seed). ``loss_fn(ensemble, epoch)``
    returns one loss per member; their sum is minimised, so each member takes the steps it would take alone (up to
    the rounding of batched products). Each member's loss is recorded before the step, as :func:`train` records."""
    members = []
    for seed in seeds:
        seed_everything(seed)
        members.append(build())
    if not members:
        raise ValueError("seeds must name at least one seed")
    losses = []

    def summed(model: NNCEnsemble, epoch: int) -> torch.Tensor:
        per_member = loss_fn(model, epoch)
        if per_member.shape != (len(members),):
            raise ValueError(f"loss_fn must return one loss per member, shape ({len(members)},), "
                             f"got {tuple(per_member.shape)}")
        losses.append(per_member.detach())
        return per_member.sum()

    train(NNCEnsemble(members), summed, epochs=epochs, lr=lr, optimizer=optimizer, seed=None, progress=False,
          description=description)
    return torch.stack(losses).min(0).values.tolist()


def trajectory_loss(
    system: DiscreteTimeSystem,
    cost: FiniteHorizonCost,
    x0: torch.Tensor,
    T: int,
    *,
    maximize: bool = False,
) -> Callable[[nn.Module, int], torch.Tensor]:
    """A ``loss_fn`` for :func:`train`: the batch mean of ``cost`` (or of ``-cost`` when it is a
    benefit to ``maximize``) along the rollout from ``x0`` under the controller being trained.

    An open-loop :class:`NNC` is evaluated once on all ``k`` and the schedule fed to the rollout.
    """
    T = check_positive_int(T, "T")
    x0 = check_state(x0, system.n_states, "x0")
    sign = -1.0 if maximize else 1.0

    def loss_fn(model: nn.Module, epoch: int) -> torch.Tensor:
        if isinstance(model, NNC) and not model.closed_loop:
            x, u = rollout(system, x0, T, u=model.schedule(T)[:, None, :])
        else:
            x, u = rollout(system, x0, T, controller=model)
        return sign * cost(x, u).mean()

    return loss_fn


def solution_loss(
    system: ControlledVectorField,
    cost: Callable[[Solution], torch.Tensor],
    x0: torch.Tensor,
    t: torch.Tensor,
    *,
    maximize: bool = False,
    **solver,
) -> Callable[[nn.Module, int], torch.Tensor]:
    """The continuous-time :func:`trajectory_loss`: a ``loss_fn`` for :func:`train` that solves the closed loop
    of ``system`` under the controller being trained from ``x0`` on the grid ``t`` (:func:`neuralcontrol.solve`,
    with the keyword arguments ``solver``: ``method``, ``rtol``, ``atol``, ``options``, ``adjoint``) and returns
    the batch mean of ``cost(solution)`` (a :class:`neuralcontrol.ContinuousCost` or any function of the solution
    giving one value per trajectory), or of ``-cost`` when it is a benefit to ``maximize``."""
    if not callable(cost):
        raise ValueError(f"cost must be a function of the solution, got {type(cost).__name__}")
    x0 = check_state(x0, system.n_states, "x0")
    sign = -1.0 if maximize else 1.0

    def loss_fn(model: nn.Module, epoch: int) -> torch.Tensor:
        return sign * cost(solve(system, model, x0, t, **solver)).mean()

    return loss_fn


def cosine_schedule(epochs: int, floor: float = 0.0) -> Callable[[int], float]:
    """An ``lr_lambda`` for :func:`train`: the learning rate's factor falls along half a cosine from 1 at epoch 0
    to ``floor`` at ``epochs``, ``floor + (1 - floor) / 2 * (1 + cos(pi * epoch / epochs))`` (PyTorch's
    ``CosineAnnealingLR`` with ``eta_min = floor * lr``, in closed form)."""
    epochs = check_positive_int(epochs, "epochs")
    if not (isinstance(floor, (int, float)) and not isinstance(floor, bool) and 0.0 <= floor <= 1.0):
        raise ValueError(f"floor must be a number in [0, 1], got {floor!r}")
    return lambda epoch: floor + (1 - floor) / 2 * (1 + math.cos(math.pi * epoch / epochs))


def late_gain(history: Iterable[float]) -> float:
    """How much the best loss of a training ``history`` still fell in its second half, relative to it: a loss
    that has flattened gives about 0, one still falling gives its last half's share of the progress."""
    h = np.asarray(list(history), dtype=float)
    if h.ndim != 1 or len(h) < 2:
        raise ValueError(f"history must hold at least two losses, got {h.shape}")
    best = h.min()
    return float((h[: len(h) // 2].min() - best) / abs(best)) if best else 0.0


def smallest_lr(reaches: Callable[[float], bool], start: float, *, rel_tol: float = 1e-2,
                max_doublings: int = 40) -> float:
    """The smallest learning rate with ``reaches(lr)`` true (``reaches`` monotone in ``lr``), to a relative
    ``rel_tol``: doubling from ``start`` (which must not reach) to a bracket, then bisection in log space.
    Doubling keeps every trial near the answer, where the solves are cheap (a far too large rate makes
    the controlled system stiff)."""
    start = check_positive(start, "start")
    rel_tol = check_positive(rel_tol, "rel_tol")
    max_doublings = check_positive_int(max_doublings, "max_doublings")
    if reaches(start):
        raise ValueError(f"start = {start} already reaches the target; start lower")
    low = start
    for _ in range(max_doublings):
        high = 2 * low
        if reaches(high):
            break
        low = high
    else:
        raise ValueError(f"no learning rate up to {high} reaches the target")
    while high / low > 1 + rel_tol:
        mid = math.sqrt(low * high)
        low, high = (low, mid) if reaches(mid) else (mid, high)
    return high
