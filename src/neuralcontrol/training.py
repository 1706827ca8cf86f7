"""One training loop for every section: optimiser, seed, loss history, best model, checkpoints.

``loss_fn(model, epoch)`` returns a scalar tensor to minimise. The loss recorded for an epoch is the
loss of the parameters *before* that epoch's step, so the best model is exactly the one that gave the
best recorded loss. It is kept as a deep copy (cloned tensors), never as a reference to the live
``state_dict()``: a reference would silently follow the live weights to the last epoch.
"""

from __future__ import annotations

import contextlib
import copy
import enum
import functools
import hashlib
import inspect
import math
import numbers
import os
import random
import sys
import types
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


#: Marks a file written by :func:`train`; a file without it is not resumed from. Format 2 records the run's
#: definition (``"run"``: the model, the seed and the loss), which resuming checks; format 1 did not.
CHECKPOINT_FORMAT = "neuralcontrol.train checkpoint 2"
_FORMAT_PREFIX = "neuralcontrol.train checkpoint"
_CHECKPOINT_KEYS = {"format", "settings", "run", "epoch", "model", "optimizer", "schedule", "history", "validation",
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
    found = state.get("format") if isinstance(state, dict) else None
    if isinstance(found, str) and found.startswith(_FORMAT_PREFIX) and found != CHECKPOINT_FORMAT:
        raise ValueError(f"checkpoint {str(path)!r} has the format {found!r}, this version of neuralcontrol reads "
                         f"{CHECKPOINT_FORMAT!r} (an older file does not record the run it belongs to, so resuming "
                         f"from it cannot be checked); train again with a new checkpoint file or delete this one")
    if not isinstance(state, dict) or found != CHECKPOINT_FORMAT or not _CHECKPOINT_KEYS <= set(state):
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


# What defines a run, written into its checkpoint and compared on resume. Every value is plain data (None, bool,
# int, float, str, lists, dicts), so the checkpoint still loads with weights_only=True; objects are described by
# their class and public attributes, tensors by shape, dtype and a sha256 of their bytes, never pickled.
_DESCRIBE_DEPTH = 6  # deeper objects are described by their class alone
_DESCRIBE_ITEMS = 64  # a longer list or dict is described by its length and a hash, to keep the checkpoint small
_HASHED_ITEMS = 100_000  # a longer one by its length alone: looking at every item would cost more than training


def _qualname(obj) -> str:
    return f"{getattr(obj, '__module__', None) or '?'}.{getattr(obj, '__qualname__', None) or type(obj).__qualname__}"


def _sha256(data: Optional[bytes]) -> Optional[str]:
    return None if data is None else hashlib.sha256(data).hexdigest()


def _tensor_bytes(tensor: torch.Tensor) -> Optional[bytes]:
    try:  # viewed as bytes, so every dtype (bfloat16 included) hashes; meta and sparse tensors have no plain bytes
        flat = tensor.detach().cpu().contiguous().reshape(-1)
        return flat.view(torch.uint8).numpy().tobytes() if flat.numel() else b""
    except (RuntimeError, TypeError):
        return None


def _describe(value, depth: int = 0, seen: frozenset = frozenset()):
    """``value`` as plain data: equal for two runs exactly when they are built alike."""
    try:
        return _describe_value(value, depth, seen)
    except Exception:  # an object that cannot be looked into is still named: describing must never stop training
        return {"class": _qualname(type(value))}


def _describe_value(value, depth: int, seen: frozenset):
    if value is None or type(value) in (bool, str):
        return value
    if isinstance(value, enum.Enum):
        return f"{_qualname(type(value))}.{value.name}"
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        value = float(value)
        return "nan" if math.isnan(value) else value  # nan != nan would refuse every resume
    if isinstance(value, str):
        return str(value)
    if isinstance(value, (torch.dtype, torch.device, numbers.Complex)):
        return str(value)
    if isinstance(value, nn.Parameter):  # trained: its values change, its shape and dtype do not
        return {"parameter": list(value.shape), "dtype": str(value.dtype)}
    if torch.is_tensor(value):
        return {"tensor": list(value.shape), "dtype": str(value.dtype), "sha256": _sha256(_tensor_bytes(value))}
    if isinstance(value, np.ndarray):
        data = None if value.dtype == object else np.ascontiguousarray(value).tobytes()
        return {"array": list(value.shape), "dtype": str(value.dtype), "sha256": _sha256(data)}
    if id(value) in seen:  # a cycle
        return {"class": _qualname(type(value))}
    inner = seen | {id(value)}
    if isinstance(value, (list, tuple, set, frozenset, dict)):
        # containers do not count towards the depth, so that describing a description gives it back unchanged
        if len(value) > _HASHED_ITEMS:
            return {"items": len(value), "sha256": None}
        if isinstance(value, dict):
            items = {str(k): _describe(v, depth, inner) for k, v in value.items()}
        else:
            items = [_describe(v, depth, inner) for v in value]
            if isinstance(value, (set, frozenset)):
                items.sort(key=repr)
        if len(items) > _DESCRIBE_ITEMS:
            return {"items": len(items), "sha256": _sha256(repr(items).encode())}
        return items
    if depth >= _DESCRIBE_DEPTH:
        return {"class": _qualname(type(value))}
    if isinstance(value, nn.Module):  # a module in the loss, e.g. an initial state trained alongside the model
        return _module_definition(value, depth + 1, inner)
    if isinstance(value, functools.partial):
        return {"partial": _describe(value.func, depth + 1, inner), "args": _describe(value.args, depth + 1, inner),
                "keywords": _describe(value.keywords, depth + 1, inner)}
    if isinstance(value, type):
        return {"class": _qualname(value)}
    if isinstance(value, types.MethodType):
        return {"function": _qualname(value), "of": _describe(value.__self__, depth + 1, inner)}
    if isinstance(value, types.FunctionType):
        # a closure is defined by the values it closes over (a cost's weights, its system), not by its name alone
        cells = {}
        for name, cell in zip(value.__code__.co_freevars, value.__closure__ or ()):
            try:
                cells[name] = _describe(cell.cell_contents, depth + 1, inner)
            except ValueError:  # a cell not yet filled
                cells[name] = None
        described = {"function": _qualname(value), "closure": cells,
                     "defaults": _describe(value.__defaults__, depth + 1, inner)}
        if hasattr(value, "run_definition"):
            described["run_definition"] = _describe(value.run_definition, depth + 1, inner)
        return described
    if callable(value) and not hasattr(value, "__dict__"):  # a builtin function or a C-level callable
        return {"function": _qualname(value)}
    if hasattr(value, "__dict__"):
        return {"class": _qualname(type(value)), "attributes": _attributes(value, depth + 1, inner)}
    text = repr(value)  # an object without attributes: its text, unless that is only its memory address
    return {"class": _qualname(type(value)), "repr": None if " at 0x" in text else text[:500]}


def _attributes(obj, depth: int, seen: frozenset) -> dict:
    # public attributes only: the constructor's options (NNC's time_offset and time_scale, its time_range); a
    # module's training flag is a mode, not part of what is trained
    return {name: _describe(v, depth, seen) for name, v in vars(obj).items()
            if not name.startswith("_") and name != "training"}


def _module_definition(module: nn.Module, depth: int = 0, seen: frozenset = frozenset()) -> dict:
    """A module's structure: every submodule's class and attributes, every parameter's and buffer's shape and
    dtype, and the values of the buffers that the library's own modules hold (NNC's ``state_scale``: an option of
    its constructor); torch's buffers (a batch norm's running statistics) change in training and are not hashed."""
    modules = {name or "(model)": {"class": _qualname(type(m)), "attributes": _attributes(m, depth + 1, seen)}
               for name, m in module.named_modules()}
    constant = {f"{prefix}.{name}" if prefix else name
                for prefix, m in module.named_modules() if type(m).__module__.startswith("neuralcontrol.")
                for name, _ in m.named_buffers(recurse=False)}
    tensors = {}
    for name, tensor in module.state_dict(keep_vars=True).items():
        entry = {"shape": list(tensor.shape), "dtype": str(tensor.dtype)}
        if name in constant:
            entry["sha256"] = _sha256(_tensor_bytes(tensor))
        tensors[name] = entry
    return {"class": _qualname(type(module)), "tensors": tensors, "modules": modules}


def _loss_definition(loss_fn) -> dict:
    """The loss by its qualified name and, for the library's losses (:func:`trajectory_loss`,
    :func:`solution_loss`), the ``run_definition`` they carry: system, cost, initial states, solver options. A
    function of one's own is named only: what it closes over may be state it keeps (a list of calls)."""
    named = loss_fn.func if isinstance(loss_fn, functools.partial) else loss_fn
    kind = named if isinstance(named, (types.FunctionType, types.MethodType, types.BuiltinFunctionType)) \
        else type(named)
    definition = {"function": _qualname(kind)}
    if isinstance(loss_fn, functools.partial):
        definition["partial"] = {"args": _describe(loss_fn.args), "keywords": _describe(loss_fn.keywords)}
    if hasattr(loss_fn, "run_definition"):
        definition["run_definition"] = _describe(loss_fn.run_definition)
    return definition


def _run_definition(model: nn.Module, seed: Optional[int], loss_fn) -> dict:
    return {"model": _module_definition(model), "seed": seed, "loss": _loss_definition(loss_fn)}


class _Absent:
    def __repr__(self) -> str:
        return "absent"


_ABSENT = _Absent()


def _field(path: str, key: str) -> str:
    # a parameter's or submodule's name in brackets (net.0.weight is one name), an attribute's after a dot
    if not key.isidentifier() or path.rsplit(".", 1)[-1] in ("tensors", "modules"):
        return f"{path}[{key!r}]"
    return f"{path}.{key}" if path else key


def _differences(saved, current, path: str) -> list[tuple[str, object, object]]:
    """``(field, checkpoint's value, this run's value)`` for every leaf that differs."""
    if isinstance(saved, dict) and isinstance(current, dict):
        found = []
        for key in [*saved, *(k for k in current if k not in saved)]:
            field_ = _field(path, key)
            if key not in saved or key not in current:
                found.append((field_, saved.get(key, _ABSENT), current.get(key, _ABSENT)))
            else:
                found += _differences(saved[key], current[key], field_)
        return found
    if isinstance(saved, list) and isinstance(current, list) and len(saved) == len(current) \
            and any(isinstance(v, (dict, list)) for v in saved):
        return [d for i, (a, b) in enumerate(zip(saved, current)) for d in _differences(a, b, f"{path}[{i}]")]
    return [] if saved == current and type(saved) is type(current) else [(path, saved, current)]


def _check_same_run(path: Path, saved: dict, current: dict) -> None:
    """Refuse to resume a run of another model, seed or loss: it would train on silently from another run's state
    (or stop in ``load_state_dict`` with torch's error). The first four differences are named, the model's first."""
    found = _differences(saved, current, "")
    if not found:
        return

    def text(value) -> str:
        value = repr(value)
        return value if len(value) <= 200 else value[:200] + "..."

    shown = "; ".join(f"{name} is {text(a)} in the checkpoint, {text(b)} in this run" for name, a, b in found[:4])
    more = f" (and {len(found) - 4} more differences)" if len(found) > 4 else ""
    raise ValueError(f"checkpoint {str(path)!r} was written by another run: {shown}{more}; resume with the same run "
                     f"(the same model, seed and loss) or use a new checkpoint file")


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

    A checkpoint holds the training state (weights, optimiser, schedule, history, best model, every generator's
    state) and what defines the run: the optimiser's settings, the seed, the model (every submodule's class and
    public attributes, activations and options such as an NNC's ``time_range`` included; every parameter's and
    buffer's name, shape and dtype; a hash of the library's own buffers, such as ``state_scale``) and the loss (its
    qualified name and, for :func:`trajectory_loss` and :func:`solution_loss`, their system, cost, initial states
    and solver options). Resuming compares all of it before any step and before loading the weights, and a
    difference raises ``ValueError`` naming the field, the checkpoint's value and this run's. Objects are
    described by their class and attributes and tensors by shape, dtype and a sha256 of their bytes, so the file
    loads with ``weights_only=True`` (:func:`load_checkpoint`). A loss function of one's own is recorded by name
    only; what it closes over is not compared.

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
            end; when the file exists the run resumes from it (weights, optimiser, history, RNG), after
            checking that it was written by the same run (see above).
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
    run_seed = seed  # before a builder's seeding clears it: the seed is part of what defines the run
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
    # only a checkpointed run is described; the check comes before any step and before load_state_dict, so
    # a model of another shape is named here rather than in torch's error
    run = _run_definition(model, run_seed, loss_fn) if path is not None else None
    if saved is not None:
        _check_same_run(path, saved["run"], run)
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
        torch.save({"format": CHECKPOINT_FORMAT, "settings": settings, "run": run, "epoch": epoch,
                    "model": model.state_dict(), "optimizer": opt.state_dict(),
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

    # what a checkpoint of train() records of this loss, as plain data, and checks on resume
    loss_fn.run_definition = {"loss": "neuralcontrol.trajectory_loss", "system": _describe(system),
                              "cost": _describe(cost), "x0": _describe(x0), "T": T, "maximize": bool(maximize)}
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

    # what a checkpoint of train() records of this loss and checks on resume; the solver's options with solve's
    # defaults filled in, so that naming a default or leaving it out is one run
    defaults = {name: p.default for name, p in inspect.signature(solve).parameters.items()
                if p.kind is inspect.Parameter.KEYWORD_ONLY}
    loss_fn.run_definition = {"loss": "neuralcontrol.solution_loss", "system": _describe(system),
                              "cost": _describe(cost), "x0": _describe(x0), "t": _describe(t),
                              "maximize": bool(maximize), "solver": _describe({**defaults, **solver})}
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
