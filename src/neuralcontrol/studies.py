"""Seed studies: one trained result, many independent seeds, on a Dask cluster.

A :class:`Study` names a pure function ``run(seed) -> {value name: number}``: everything but the seed is held
fixed, so the function of (study, seed) is the whole task, and a task whose worker was lost is simply run again.
:func:`run_study` sends the seeds not yet stored to a ``dask.distributed`` cluster (by default a
``LocalCluster`` with one single-threaded worker per core, started here; or any scheduler's address, so the same
call runs on many machines) and appends each seed's :data:`record <RECORD_KEYS>` to ``<folder>/<study>.jsonl``
the moment it arrives: one JSON object per line, which ``pandas.read_json(path, lines=True)`` reads. A rerun skips
the stored seeds (resume). A line that does not parse, lacks a field, repeats a seed or holds a non-finite value
is reported by :func:`load_records` with its line number, never averaged; :func:`run_study` moves such lines to
``<study>.rejected.jsonl`` and runs their seeds again.

Each record carries its provenance: the commit, package versions, CPU model, device, wall time, and a hash of the
library code the study depends on (:func:`~neuralcontrol.studies.code_hash`, docstrings and comments left out), so that
:func:`stale_studies` can flag records older than the code they came from.
"""

from __future__ import annotations

import ast
import contextlib
import fcntl
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Mapping, Optional

import numpy as np
import pandas as pd

from ._checks import check_positive_int

__all__ = ["Study", "Reproduction", "RECORD_KEYS", "LIBRARY", "run_study", "load_records", "load_failures",
           "study_table", "code_hash", "user_modules", "stale_studies", "provenance", "DamagedRecords", "FailedSeeds",
           "UnverifiableInput", "verify_studies", "verification_seeds", "records_origin"]

PACKAGE = Path(__file__).resolve().parent
#: The fields of every record and their types (``values``: value name -> a finite float or a list of them).
RECORD_KEYS = {"study": str, "seed": int, "values": dict, "wall_s": float, "code_hash": str, "commit": str,
               "versions": dict, "cpu": str, "device": str, "finished": str}


@dataclass(frozen=True)
class Reproduction:
    """How far re-executing a notebook on another machine may move a recorded value: the *reproduction
    tolerance*, separate from the paper tolerance (how far the value may sit from the paper's).

    A value ``new`` reproduces the committed ``old`` when ``|new - old| <= max(abs, rel * |old|)``. Another
    CPU (AVX-512, AVX2 or generic kernels, another BLAS path, another thread count) changes floating-point
    rounding; exact and closed-form answers then move in their last digits, trained results along their
    whole training path. ``compared=False`` is for wall times, which measure the machine.
    """

    rel: float = 0.0
    abs: float = 0.0
    reason: str = ""
    compared: bool = True

    def __post_init__(self):
        for name in ("rel", "abs"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not self.reason:
            raise ValueError("reason must say why the tolerance is what it is")

    def allows(self, old: float, new: float) -> bool:
        """Whether ``new`` reproduces ``old`` (always, when the value is not compared)."""
        if not self.compared:
            return True
        if not (math.isfinite(old) and math.isfinite(new)):
            return old == new or (math.isnan(old) and math.isnan(new))
        return abs(new - old) <= max(self.abs, self.rel * abs(old))

    def describe(self) -> str:
        """``"exact"``, ``"rel 1e-06"``, ``"abs 0.001"``, ``"rel 1e-06 or abs 2e-06"`` or ``"not compared"``."""
        if not self.compared:
            return "not compared"
        if not self.rel and not self.abs:
            return "exact"
        parts = [f"rel {self.rel:.0e}"] if self.rel else []
        return " or ".join(parts + ([f"abs {self.abs:g}"] if self.abs else []))


#: Float64 arithmetic whose result changes across CPUs by rounding alone.
@dataclass(frozen=True)
class Study:
    """One trained result studied over seeds.

    A reader's own study needs only ``name``, ``run`` and ``seeds``; the other fields describe the book's
    studies on its pages.

    Args:
        name: the file stem of its records (``<folder>/<name>.jsonl``).
        run: ``run(seed)`` trains with that seed, everything else fixed, and returns ``{value: number}``
            (numbers or lists of numbers), or an object whose ``values()`` method returns that (a section's
            experiment result). A module-level function, or its import path ``"package.module:function"``
            (imported when first used, so a registry can name experiments without importing them). Dask
            workers import it by name (:func:`run_study` sends the module to a cluster's workers that lack it).
        seeds: how many seeds the study stores by default.
        depends: the library's modules the result depends on (``"training"``, ``"book.sections.mpc"``, a
            subpackage for all its files); ``None`` (the default): all of :data:`~neuralcontrol.studies.LIBRARY`. Their code, and what
            ``run`` reaches outside the library (:func:`~neuralcontrol.studies.code_hash`), is hashed into every record.
        headline: the value that :func:`study_table` summarises (the book plots and counts it).
        within: ``within(values) -> bool``: does this seed meet the claim (the paper's, with its tolerance)?
        claim: the claim in words, as the book's table states it.
        section: the book's notebook that shows the study.
        paper: the paper's value of ``headline``, where it gives one.
        check: the values a re-run must reproduce (the section's page for seed 0, :func:`verify_studies` for
            others), each with its reproduction tolerance (an object whose ``allows(stored, new)`` says whether
            ``new`` reproduces ``stored``, such as a :class:`Reproduction`).
        scorecard: the recorded results (``PAPER_VALUES`` keys) whose robustness the study measures.
        band: the paper's tolerance around ``paper`` as ``(low, high)``, for the plot.
        log: plot ``headline`` on a log scale.
    """

    name: str
    run: Callable[[int], object] | str
    seeds: int
    depends: Optional[tuple[str, ...]] = None
    headline: Optional[str] = None
    within: Optional[Callable[[Mapping[str, object]], bool]] = None
    claim: str = ""
    section: str = ""
    paper: Optional[float] = None
    check: Mapping[str, object] = field(default_factory=dict)
    scorecard: tuple[str, ...] = ()
    band: Optional[tuple[float, float]] = None
    log: bool = False

    @property
    def function(self) -> Callable[[int], object]:
        """``run`` itself, imported when it was given as ``"package.module:function"``."""
        if callable(self.run):
            return self.run
        import importlib

        module, _, attribute = self.run.partition(":")
        try:
            return getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"study {self.name!r}: run {self.run!r} cannot be imported ({error})") from None

    def values(self, seed: int) -> dict:
        """Run seed ``seed`` and return its values as the record stores them (plain floats or lists of them)."""
        result = self.function(seed)
        if not isinstance(result, Mapping):
            if not callable(getattr(result, "values", None)):
                raise ValueError(f"study {self.name!r}: run returned a {type(result).__name__}, neither a mapping "
                                 f"of values nor an object with a values() method")
            result = result.values()
        return _clean(result)

    @property
    def code_hash(self) -> str:
        """The hash of the code this study's records come from (:func:`~neuralcontrol.studies.code_hash`)."""
        return code_hash(LIBRARY if self.depends is None else self.depends, (self.function,))

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"name must be an identifier (it names the records' file), got {self.name!r}")
        check_positive_int(self.seeds, "seeds")
        if not callable(self.run) and not (isinstance(self.run, str) and self.run.count(":") == 1
                                           and all(self.run.partition(":")[::2])):
            raise ValueError(f"run must be a function or 'package.module:function', got {self.run!r}")
        if self.depends is not None and (isinstance(self.depends, str) or not isinstance(self.depends, tuple)):
            raise ValueError(f"depends must be a tuple of module names or None, got {self.depends!r}")
        for module in self.depends or ():
            if not _module_files(module):
                raise ValueError(f"depends: no module {module!r} in {PACKAGE}")
        if self.headline is not None and not isinstance(self.headline, str):
            raise ValueError(f"headline must be a value's name or None, got {self.headline!r}")
        if self.within is not None and not callable(self.within):
            raise ValueError(f"within must be a function of a seed's values or None, got {self.within!r}")


class DamagedRecords(ValueError):
    """A records file with lines that are not complete, well-formed records; ``lines`` holds their numbers."""

    def __init__(self, path: Path, problems: list[tuple[int, str]]):
        self.path, self.lines = path, [number for number, _ in problems]
        detail = "; ".join(f"line {number}: {why}" for number, why in problems[:5])
        super().__init__(f"{path}: {len(problems)} damaged record(s) ({detail}); rerun the study, which sets "
                         f"them aside and runs their seeds again")


# --- provenance -------------------------------------------------------------------------------------------------

def _module_files(module: str) -> list[Path]:
    path = PACKAGE.joinpath(*module.split("."))
    if path.is_dir():
        return sorted(path.rglob("*.py"))
    return [path.with_suffix(".py")] if path.with_suffix(".py").is_file() else []


#: The library's modules without the book layer, what a study of a reader's own depends on (``depends=None``).
#: The engine, the book and the figures compute no value of a study, and the package's top only re-exports.
LIBRARY = tuple(sorted(p.stem for p in PACKAGE.iterdir() if p.stem not in ("book", "plotting", "studies", "__init__",
                                                                           "__main__")
                       and (p.suffix == ".py" or (p / "__init__.py").is_file())))


def _code_only(source: str) -> str:
    """The module's syntax tree without docstrings: what the code does, not how it is commented."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def _installed_paths() -> tuple[Path, ...]:
    """Where the standard library and installed packages live: code there is named by its version, not hashed."""
    import site
    import sysconfig

    paths = {sysconfig.get_paths()[key] for key in ("stdlib", "platstdlib", "purelib", "platlib")}
    paths.update(getattr(site, "getsitepackages", lambda: [])())
    paths.add(site.getusersitepackages())
    return tuple(Path(p).resolve() for p in paths if p)


class UnverifiableInput(ValueError):
    """A run reaches an object whose state :func:`~neuralcontrol.studies.code_hash` cannot see, so its records could not be told apart
    from those of another state."""


class _Reach:
    """What a run function reaches, as text to hash: the code of the functions and classes (their methods
    included) of its own module and of the user's modules it uses, whole user modules it imports, and the value
    of every object they read (numbers, strings, containers, arrays and tensors by their bytes, dataclasses and
    instances of the user's classes by their fields). The library (:data:`PACKAGE`), the standard library and
    installed packages are not followed: ``depends`` and the records' versions name them. An object of another
    kind whose state cannot be seen raises :class:`~neuralcontrol.studies.UnverifiableInput`."""

    def __init__(self, function: Callable):
        self.own = function.__module__
        self.found: dict[str, str] = {}
        self.seen: set[int] = set()
        self.installed = _installed_paths()
        self.modules: set[str] = set()  # the user modules reached, other than __main__

    def followed(self, module_name: Optional[str]) -> bool:
        if module_name is None:
            return False
        if module_name == self.own:
            return True
        module = sys.modules.get(module_name)
        file = getattr(module, "__file__", None)
        if not file:
            return False
        path = Path(file).resolve()
        return not (path.is_relative_to(PACKAGE) or any(path.is_relative_to(p) for p in self.installed))

    def source(self, obj) -> str:
        import inspect
        import linecache
        import textwrap

        try:
            linecache.checkcache(inspect.getsourcefile(obj))  # a file edited since it was read: its new text
            return _code_only(textwrap.dedent(inspect.getsource(obj)))
        except (OSError, TypeError, SyntaxError):  # defined where no source is kept (a REPL): its byte code
            code = getattr(obj, "__code__", None)
            return repr((code.co_code, code.co_consts, code.co_names)) if code is not None else ""

    def function(self, f: Callable) -> None:
        import inspect

        f = inspect.unwrap(f)
        if id(f) in self.seen or not self.followed(f.__module__):
            return
        if f.__code__.co_filename.startswith("<") and f.__module__ != "__main__":
            return  # generated from its class's source (a dataclass's __init__), which is hashed
        self.seen.add(id(f))
        key = f"{f.__module__}.{f.__qualname__}"
        self.found[key] = self.source(f)
        if f.__module__ != "__main__":
            self.modules.add(f.__module__)
        codes, names = [f.__code__], set()
        while codes:
            code = codes.pop()
            names.update(code.co_names)
            codes.extend(c for c in code.co_consts if inspect.iscode(c))
        for name in sorted(names):
            if name in f.__globals__:
                self.reach(f"{f.__module__}.{name}", f.__globals__[name])
        for name, cell in zip(f.__code__.co_freevars, f.__closure__ or ()):
            with contextlib.suppress(ValueError):  # an empty cell
                self.reach(f"{key}.<closure {name}>", cell.cell_contents)
        if f.__defaults__:
            self.reach(f"{key}.<defaults>", f.__defaults__)
        if f.__kwdefaults__:
            self.reach(f"{key}.<kwdefaults>", f.__kwdefaults__)

    def cls(self, c: type) -> None:
        if id(c) in self.seen or not self.followed(c.__module__):
            return
        self.seen.add(id(c))
        if c.__module__ != "__main__":
            self.modules.add(c.__module__)
        key = f"{c.__module__}.{c.__qualname__}"
        self.found[key] = self.source(c)
        for name, value in sorted(vars(c).items()):
            if name.startswith("__") and name.endswith("__") and name not in ("__init__", "__call__",
                                                                                "__post_init__"):
                continue
            for part in (value.fget, value.fset, value.fdel) if isinstance(value, property) else (value,):
                if part is not None:
                    self.reach(f"{key}.{name}", getattr(part, "__func__", part))
        for base in c.__mro__[1:]:
            self.cls(base)

    def module(self, m) -> None:
        if id(m) in self.seen or not self.followed(m.__name__):
            return
        self.seen.add(id(m))
        if m.__name__ != "__main__":
            self.modules.add(m.__name__)
        with contextlib.suppress(OSError, TypeError):
            self.found[f"module {m.__name__}"] = _code_only(Path(m.__file__).read_text())
        for name, value in sorted(vars(m).items()):
            if not name.startswith("__"):
                self.reach(f"{m.__name__}.{name}", value)

    def reach(self, key: str, value) -> None:
        """Follow ``value``'s code, or record its state under ``key``."""
        import functools
        import inspect
        import types

        if isinstance(value, types.ModuleType):
            self.module(value)
        elif isinstance(value, type):
            self.cls(value)
        elif inspect.isfunction(value) or (hasattr(value, "__wrapped__") and callable(value)
                                           and not isinstance(value, functools.partial)):
            if inspect.isfunction(inspect.unwrap(value)):
                self.function(value)
        elif isinstance(value, types.MethodType):
            self.reach(key, value.__func__)
            self.reach(f"{key}.__self__", value.__self__)
        elif isinstance(value, (types.BuiltinFunctionType, types.BuiltinMethodType)):
            return  # code of the interpreter or an installed package
        else:
            text = self.state(key, value)
            if text is not None:
                self.found[key] = text

    def state(self, key: str, value, depth: int = 0) -> Optional[str]:
        """A text that changes with ``value``'s state, or None for code the library does not follow."""
        import dataclasses
        import enum
        import functools
        import inspect
        import types

        import torch

        if depth > 20:
            raise UnverifiableInput(f"the run reaches {key}, nested more than 20 levels deep")
        kind = type(value)
        if value is None or isinstance(value, (bool, int, float, complex, str, bytes, enum.Enum)):
            return repr(value)
        if isinstance(value, (types.ModuleType, type)) or inspect.isfunction(value) \
                or isinstance(value, (types.BuiltinFunctionType, types.MethodType)):
            self.reach(key, value)
            return f"<{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', getattr(value, '__name__', ''))}>"
        if isinstance(value, functools.partial):
            self.reach(f"{key}.func", value.func)
            return f"partial({self.state(key, value.args, depth + 1)}, {self.state(key, value.keywords, depth + 1)})"
        if isinstance(value, np.ndarray) or isinstance(value, np.generic):
            array = np.asarray(value)
            if array.dtype == object:
                return f"object array {array.shape} " + self.state(key, array.ravel().tolist(), depth + 1)
            return f"array {array.dtype.str} {array.shape} {hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()}"
        if isinstance(value, torch.Tensor):
            data = value.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes()
            return f"tensor {value.dtype} {tuple(value.shape)} {hashlib.sha256(data).hexdigest()}"
        if isinstance(value, (torch.dtype, torch.device, np.dtype, Path)):
            return repr(value)
        if isinstance(value, (list, tuple)):
            return f"{kind.__name__}[" + ", ".join(self.state(f"{key}[{i}]", v, depth + 1) or "-"
                                                  for i, v in enumerate(value)) + "]"
        if isinstance(value, (set, frozenset)):
            return f"{kind.__name__}{{" + ", ".join(sorted(self.state(key, v, depth + 1) or "-" for v in value)) + "}"
        if isinstance(value, Mapping):
            items = sorted((self.state(key, k, depth + 1) or "-", self.state(f"{key}[{k!r}]", v, depth + 1) or "-")
                           for k, v in value.items())
            return f"{kind.__name__}{{" + ", ".join(f"{k}: {v}" for k, v in items) + "}"
        if kind.__module__.split(".")[0] == "pandas":
            return f"pandas {kind.__name__} {pd.util.hash_pandas_object(value, index=True).sum()} {list(getattr(value, 'columns', []))}"
        if isinstance(value, torch.nn.Module):
            self.cls(kind)
            return f"{kind.__qualname__} {value!r} " + self.state(key, dict(value.state_dict()), depth + 1)
        if dataclasses.is_dataclass(value):
            self.cls(kind)
            fields = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
            return f"{kind.__module__}.{kind.__qualname__}" + self.state(key, fields, depth + 1)
        fields = _fields(value)
        if fields is not None:  # an instance with visible state: its class (where followed) and its fields
            self.cls(kind)
            return f"{kind.__module__}.{kind.__qualname__}" + self.state(key, fields, depth + 1)
        text = repr(value)
        if " at 0x" not in text:  # a repr that shows no memory address shows the state, as re.compile(...)
            return f"{kind.__qualname__} {text}"
        raise UnverifiableInput(
            f"the run reaches {key} = {text[:80]} (a {kind.__module__}.{kind.__qualname__}), whose state the code "
            f"hash cannot see; make it plain data, an array or a dataclass, or create it inside the run function")


def _fields(value) -> Optional[dict]:
    """An object's attributes (``__dict__`` and ``__slots__``), or None where it keeps them out of sight."""
    fields = dict(vars(value)) if hasattr(value, "__dict__") else None
    slots = [name for klass in type(value).__mro__ for name in getattr(klass, "__slots__", ())]
    if slots:
        fields = fields or {}
        fields.update({name: getattr(value, name) for name in slots if hasattr(value, name)})
    return fields


def _function_closure(function: Callable) -> dict[str, str]:
    """What ``function`` reaches outside the library, as text (see :class:`_Reach`)."""
    reach = _Reach(function)
    reach.function(function)
    return reach.found


def user_modules(function: Callable) -> list[str]:
    """The user's modules ``function`` reaches (its own included, ``__main__`` not): what a cluster's workers must
    be able to import to run it."""
    reach = _Reach(function)
    reach.function(function)
    return sorted(reach.modules)

def code_hash(depends: tuple[str, ...], functions: tuple[Callable, ...] = ()) -> str:
    """A hash of the code of the library's modules ``depends`` and of what ``functions`` reach outside the
    library, 16 hex digits: the code of the functions and classes of their own module and of the user's modules
    they use, and the state of every constant they read (arrays and tensors by their bytes). Docstrings and
    comments are left out. An object whose state cannot be seen raises :class:`~neuralcontrol.studies.UnverifiableInput`."""
    digest = hashlib.sha256()
    for module in sorted(set(depends)):
        for path in _module_files(module):
            digest.update(str(path.relative_to(PACKAGE)).encode())
            digest.update(_code_only(path.read_text()).encode())
    for function in functions:
        for key, code in sorted(_function_closure(function).items()):
            digest.update(key.encode())
            digest.update(code.encode())
    return digest.hexdigest()[:16]


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; elsewhere what :mod:`platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PACKAGE, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", str(PACKAGE)], cwd=PACKAGE,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if head.returncode:
        return "unknown"
    return head.stdout.strip() + ("+modified" if dirty.stdout.strip() else "")


def provenance(device: str = "cpu") -> dict:
    """Where and with what a record is computed: commit, package versions, CPU model, ``device``."""
    import torch

    from . import __version__

    versions = {"python": platform.python_version(), "neuralcontrol": __version__, "torch": torch.__version__,
                "numpy": np.__version__}
    for name in ("scipy", "torchdiffeq", "dask", "distributed"):
        try:
            versions[name] = __import__(name).__version__
        except ImportError:
            pass
    return {"commit": _commit(), "versions": versions, "cpu": cpu_model(), "device": device}


@contextlib.contextmanager
def _watched_devices(used: list[str]):
    """Append to ``used`` the accelerators that the block allocated memory on (``"cuda:0 (NVIDIA H100 ...)"``);
    nothing when it ran on the CPU alone."""
    import torch

    cuda = list(range(torch.cuda.device_count())) if torch.cuda.is_available() else []
    for index in cuda:
        torch.cuda.reset_peak_memory_stats(index)
    mps = getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available()
    yield
    used.extend(f"cuda:{i} ({torch.cuda.get_device_name(i)})" for i in cuda if torch.cuda.max_memory_allocated(i))
    if mps and torch.mps.driver_allocated_memory():
        used.append("mps")


# --- the task ---------------------------------------------------------------------------------------------------

def _finite(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return math.isfinite(value)
    if isinstance(value, list):
        return bool(value) and all(_finite(v) for v in value)
    return False


def _clean(values: Mapping[str, object]) -> dict:
    out = {}
    for key, value in values.items():
        if isinstance(value, (np.ndarray, list, tuple)):
            value = [float(v) for v in np.asarray(value, dtype=float).ravel()]
        else:
            value = float(value)  # numpy scalars, 0-d tensors and flags become plain floats
        out[str(key)] = value
    return out


def compute_record(study: Study, seed: int) -> dict:
    """Run one seed of ``study`` on one thread and return its record, the task each Dask worker runs: its values,
    or where the run raised, a failure record (``failed``: the exception's type, message and traceback)."""
    import torch

    torch.set_num_threads(1)
    start, used = time.perf_counter(), []
    try:
        with _watched_devices(used):
            values = study.values(seed)
        bad = [key for key, value in values.items() if not _finite(value)]
        if bad:
            raise ValueError(f"study {study.name!r}, seed {seed}: non-finite values {bad}")
    except Exception as error:  # one seed's failure is recorded; the others carry on
        return _failure(study, seed, error, time.perf_counter() - start)
    return {"study": study.name, "seed": int(seed), "values": values,
            "wall_s": round(time.perf_counter() - start, 3), "code_hash": study.code_hash,
            **provenance(" + ".join(used) or "cpu"),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def _failure(study: Study, seed: int, error: BaseException, wall: float) -> dict:
    import traceback

    trace = "".join(traceback.format_exception(error))
    return {"study": study.name, "seed": int(seed), "wall_s": round(wall, 3), "code_hash": study.code_hash,
            "failed": {"error": type(error).__name__, "message": str(error)[:2000], "traceback": trace[-8000:]},
            **provenance(), "finished": datetime.now(timezone.utc).isoformat(timespec="seconds")}


# --- the records ------------------------------------------------------------------------------------------------

def _problem(record, study: str) -> Optional[str]:
    if not isinstance(record, dict):
        return "not a JSON object"
    missing = [key for key in RECORD_KEYS if key not in record]
    if missing:
        return f"missing {missing}"
    for key, kind in RECORD_KEYS.items():
        value = record[key]
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float else isinstance(value, kind)
        if not ok or (kind is int and isinstance(value, bool)):
            return f"{key} is not a {kind.__name__}"
    if record["study"] != study:
        return f"belongs to study {record['study']!r}"
    if record["seed"] < 0:
        return "negative seed"
    if not record["values"]:
        return "no values"
    bad = [key for key, value in record["values"].items() if not _finite(value)]
    if bad:
        return f"values {bad} are not finite numbers"
    return None


def _scan(path: Path, study: str) -> tuple[list[dict], list[tuple[int, str, str]]]:
    """The good records of ``path`` and its damaged lines (number, reason, text)."""
    good, damaged, seen = [], [], {}
    if not path.exists():
        return good, damaged
    text = path.read_text()
    lines = text.split("\n")
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        if number == len(lines):  # the last line lacks its newline: an interrupted write
            damaged.append((number, "incomplete line (no newline at the end)", line))
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            damaged.append((number, f"not JSON ({error.msg})", line))
            continue
        why = _problem(record, study)
        if why is None and record["seed"] in seen:
            why = f"seed {record['seed']} already on line {seen[record['seed']]}"
        if why is not None:
            damaged.append((number, why, line))
            continue
        seen[record["seed"]] = number
        good.append(record)
    return good, damaged


def load_records(study: str, folder: str | os.PathLike) -> pd.DataFrame:
    """The stored records of ``study`` in ``folder``: one row per seed (sorted), ``values`` spread into columns.

    Raises:
        DamagedRecords: a line is not a complete, well-formed record, or repeats a seed.
    """
    path = Path(folder) / f"{study}.jsonl"
    good, damaged = _scan(path, study)
    if damaged:
        raise DamagedRecords(path, [(n, why) for n, why, _ in damaged])
    if not good:
        return pd.DataFrame(columns=["seed", "wall_s", "code_hash", "commit"])
    rows = [{"seed": r["seed"], **r["values"], "wall_s": r["wall_s"], "code_hash": r["code_hash"],
             "commit": r["commit"], "cpu": r["cpu"], "device": r["device"],
             "verified": _verified_commit(r)} for r in good]
    return pd.DataFrame(rows).sort_values("seed").reset_index(drop=True)


def _verified_commit(record: dict) -> str:
    """The commit whose code last verified ``record`` (:func:`verify_studies`), or ``""``."""
    verified = record.get("verified")
    return str(verified.get("commit", "")) if isinstance(verified, dict) else ""


def _set_aside(path: Path, study: str) -> list[dict]:
    """Move the damaged lines of ``path`` to ``<study>.rejected.jsonl``; return the good records."""
    good, damaged = _scan(path, study)
    if damaged:
        rejected = path.with_name(f"{study}.rejected.jsonl")
        with open(rejected, "a") as out:
            for number, why, line in damaged:
                out.write(json.dumps({"line": number, "reason": why, "text": line}) + "\n")
        _write_all(path, good)
        print(f"{path}: set {len(damaged)} damaged line(s) aside in {rejected.name} "
              f"({damaged[0][1]}, ...); their seeds run again", file=sys.stderr)
    return good


def _write_all(path: Path, records: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
    os.replace(tmp, path)


def _append(path: Path, record: dict) -> None:
    with open(path, "a") as out:  # one line, flushed and synced: an interruption loses at most this line
        out.write(json.dumps(record, sort_keys=True) + "\n")
        out.flush()
        os.fsync(out.fileno())


class FailedSeeds(RuntimeError):
    """Seeds of a study whose run raised. The other seeds' records are stored; ``failures`` maps each failed seed
    to its exception in words, and ``path`` holds their failure records (with the tracebacks)."""

    def __init__(self, study: str, failures: Mapping[int, str], path: Path):
        self.study, self.failures, self.path = study, dict(sorted(failures.items())), path
        detail = "; ".join(f"seed {seed}: {why}" for seed, why in list(self.failures.items())[:5])
        super().__init__(f"study {study!r}: {len(self.failures)} seed(s) failed ({detail}); their tracebacks are in "
                         f"{path}, the other seeds are stored. Fix the cause and run the failed seeds again with "
                         f"retry_failed=True (python -m neuralcontrol study ... --retry-failed)")


def load_failures(study: str, folder: str | os.PathLike) -> dict[int, dict]:
    """The failure records of ``study`` (``compute_record``), by seed (the latest of each); lines that do not
    parse are left out (they only explain a failure, they hold no result)."""
    path = Path(folder) / f"{study}.failed.jsonl"
    failures = {}
    for line in path.read_text().splitlines() if path.exists() else []:
        with contextlib.suppress(json.JSONDecodeError, TypeError, KeyError):
            record = json.loads(line)
            failures[int(record["seed"])] = record
    return failures


def _in_words(failure: dict) -> str:
    return f"{failure['failed']['error']}: {failure['failed']['message']}"


# --- running ----------------------------------------------------------------------------------------------------

def run_study(study: Study, folder: str | os.PathLike, *, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None, progress: bool = True,
              client=None, retry_failed: bool = False, connect_timeout: float = 30.0) -> pd.DataFrame:
    """Compute the missing seeds ``0 .. seeds-1`` of ``study`` on Dask and append their records; return all.

    Resuming never mixes code: when seeds are to run and stored records come from other code than the current
    (their :func:`~neuralcontrol.studies.code_hash`), it refuses (check them with :func:`verify_studies`, or start a new folder). A seed
    whose run raises is recorded in ``<study>.failed.jsonl`` while the other seeds carry on; at the end
    :class:`~neuralcontrol.studies.FailedSeeds` reports every failed seed, and later runs skip them unless ``retry_failed``.

    Args:
        study: what to run.
        folder: where ``<study>.jsonl`` lives (created when missing).
        seeds: how many seeds the study should have (default ``study.seeds``).
        scheduler: a ``dask.distributed`` scheduler's address (``tcp://host:8786``); default: a
            ``LocalCluster`` started here with ``workers`` single-threaded worker processes. The user's modules
            the study reaches are sent to a cluster whose scheduler or workers cannot import them; neuralcontrol
            itself must be installed there, at this version.
        workers: local worker processes (default: one per core); only without ``scheduler``.
        progress: a tqdm bar over the completed seeds.
        client: an existing ``distributed.Client`` to use instead (e.g. on a dask-jobqueue cluster).
        retry_failed: run the seeds that failed before again.
        connect_timeout: seconds to wait for ``scheduler`` to answer.

    Raises:
        FailedSeeds: after all other seeds are stored, when seeds failed (in this run or, unless
            ``retry_failed``, before).
    """
    if not isinstance(study, Study):
        raise ValueError(f"study must be a Study, got {type(study).__name__}")
    seeds = study.seeds if seeds is None else check_positive_int(seeds, "seeds")
    if workers is not None:
        workers = check_positive_int(workers, "workers")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be an address such as 'tcp://host:8786', got {scheduler!r}")
    if not (isinstance(connect_timeout, (int, float)) and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise ValueError(f"connect_timeout must be a number of seconds > 0, got {connect_timeout!r}")
    current = study.code_hash  # before any work: an input the hash cannot see is refused here
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path, failed_path = folder / f"{study.name}.jsonl", folder / f"{study.name}.failed.jsonl"
    with _locked(folder, study):
        good = _set_aside(path, study.name)
        stored = {r["seed"] for r in good}
        failed = {s: r for s, r in load_failures(study.name, folder).items() if s < seeds and s not in stored}
        todo = [seed for seed in range(seeds) if seed not in stored and (retry_failed or seed not in failed)]
        old = sorted({r["code_hash"] for r in good if r["code_hash"] != current})
        if todo and old:
            raise ValueError(
                f"study {study.name!r}: {sum(r['code_hash'] != current for r in good)} of {len(good)} stored records in "
                f"{path} come from other code (code hash {', '.join(old)}) than the current ({current}); the new "
                f"seeds would be mixed with them. Check them against the current code with verify_studies "
                f"(python -m neuralcontrol verify), or move {path.name} aside to start afresh")
        if progress:
            skipped = f", {len(failed)} failed before (retry_failed runs them)" if failed and not retry_failed else ""
            print(f"study {study.name}: {len(stored)} seed(s) stored, {len(todo)} to run{skipped}", file=sys.stderr)
        new_failures = {}

        def on_record(record: dict) -> None:
            if "failed" in record:
                new_failures[record["seed"]] = record
                _append(failed_path, record)
            else:
                _append(path, record)

        if todo:
            _compute([(study, seed) for seed in todo], on_record, scheduler=scheduler, workers=workers,
                     progress=progress, client=client, description=f"study {study.name}",
                     connect_timeout=connect_timeout)
        recovered = {seed for seed in todo if seed in failed and seed not in new_failures}
        if recovered:  # a failed seed that now ran: its failure records go
            kept = [r for s, r in load_failures(study.name, folder).items() if s not in recovered]
            _write_all(failed_path, kept)
    remaining = {**{s: r for s, r in failed.items() if s not in recovered}, **new_failures}
    if remaining:
        raise FailedSeeds(study.name, {seed: _in_words(r) for seed, r in remaining.items()}, failed_path)
    return load_records(study.name, folder)


def _compute(tasks: list[tuple[Study, int]], on_record: Callable[[dict], None], *, scheduler, workers, progress,
             client, description: str, connect_timeout: float = 30.0) -> None:
    """Compute the record of every ``(study, seed)`` of ``tasks`` on Dask, handing each to ``on_record`` as it
    arrives (in the order they finish): a failure record where the run raised or the task was lost."""
    from distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    own = []
    if client is None:
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, dashboard_address=":0")  # any free port: clusters side by side
            own.append(cluster)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=connect_timeout)
            except (OSError, TimeoutError) as error:
                raise ConnectionError(
                    f"no Dask scheduler answered at {scheduler} within {connect_timeout:g} s "
                    f"({type(error).__name__}); start one there (dask scheduler, then dask worker {scheduler}) "
                    f"or check the address") from None
        own.insert(0, client)
    try:
        if scheduler is not None or not own:  # a cluster started elsewhere: it may lack the study's code
            _ship_modules(client, {study.name: study for study, _ in tasks}.values())
        # pure=False: each submission its own task; key names the seed, so a retried task is the same task
        # priority: the cluster starts the tasks in the order given (the longest first, where the caller sorted)
        futures = {client.submit(compute_record, study, seed, key=f"{study.name}-seed-{seed}", pure=False,
                                 priority=len(tasks) - i): (study, seed) for i, (study, seed) in enumerate(tasks)}
        bar = tqdm(total=len(futures), desc=description, unit="seed", disable=not progress)
        try:
            for future in as_completed(list(futures)):
                try:
                    record = future.result()
                except Exception as error:  # the task itself was lost (it killed its workers, say)
                    record = _failure(*futures[future], error, 0.0)
                on_record(record)
                bar.update()
                future.release()
        finally:
            bar.close()
    finally:
        for thing in own:
            thing.close()


def _ship_modules(client, studies) -> None:
    """Make the studies' code importable where ``client``'s cluster runs it: check that its scheduler and workers
    import neuralcontrol at this version, and send them each of the user's modules the studies reach that they
    cannot import (:meth:`distributed.Client.upload_file`, which also reaches workers that join later)."""
    import tempfile
    import zipfile

    from . import __version__

    names = sorted({"neuralcontrol", *(m for study in studies for m in user_modules(study.function)
                                       if m.split(".")[0] != "neuralcontrol")})

    def importable(names):  # runs on the cluster; defined here, so it travels by value
        import importlib
        import sys

        missing = {}
        for name in names:
            try:
                importlib.import_module(name)
            except Exception as error:
                missing[name] = f"{type(error).__name__}: {error}"
        return missing, getattr(sys.modules.get("neuralcontrol"), "__version__", None)

    def where_missing() -> dict[str, tuple[dict, Optional[str]]]:
        workers = client.run(importable, names, on_error="return")  # a worker lost meanwhile is no answer
        return {"scheduler": client.run_on_scheduler(importable, names),
                **{f"worker {address}": result for address, result in workers.items()
                   if not isinstance(result, BaseException)}}

    found = where_missing()
    for where, (missing, version) in found.items():
        if "neuralcontrol" in missing:
            raise ValueError(f"the cluster's {where} cannot import neuralcontrol ({missing['neuralcontrol']}): "
                             f"install neuralcontrol {__version__} in the environment it runs in")
        if version != __version__:
            raise ValueError(f"the cluster's {where} has neuralcontrol {version}, this machine {__version__}: "
                             f"install the same version there")
    ship = sorted({name.split(".")[0] for missing, _ in found.values() for name in missing})
    with tempfile.TemporaryDirectory() as tmp:
        for top in ship:
            module = sys.modules[top]
            file = Path(module.__file__)
            if file.name == "__init__.py":  # a package: sent as a zip of its folder
                archive = Path(tmp) / f"{top}.zip"
                with zipfile.ZipFile(archive, "w") as out:
                    for source in sorted(file.parent.rglob("*.py")):
                        out.write(source, source.relative_to(file.parent.parent))
                client.upload_file(str(archive))
            else:
                client.upload_file(str(file))
    if ship:
        still = {where: missing for where, (missing, _) in where_missing().items() if missing}
        if still:
            where, missing = next(iter(still.items()))
            raise ValueError(f"the cluster's {where} cannot import {', '.join(missing)} even after they were sent "
                             f"({next(iter(missing.values()))}): install what they import there, or put the study's "
                             f"code in a package installed on the cluster")


# --- verifying stored records against the current code ----------------------------------------------------------

def verification_seeds(seeds: list[int], k: int) -> list[int]:
    """``k`` of the stored ``seeds`` spread evenly over them, seed 0 left out while there are others (the book's own
    runs already check seed 0): for seeds 0..9 and ``k = 2``, seeds 3 and 7."""
    k = check_positive_int(k, "k")
    seeds = sorted(set(int(s) for s in seeds))
    if not seeds:
        raise ValueError("seeds: no stored seeds to verify")
    pool = [s for s in seeds if s != 0] or seeds
    if k >= len(pool):
        return pool
    n = len(seeds)
    picked = []
    for i in range(1, k + 1):
        target = i * n / (k + 1)
        best = min((s for s in pool if s not in picked), key=lambda s: (abs(s - target), s))
        picked.append(best)
    return sorted(picked)


def _largest_change(study: Study, old: Mapping[str, object], new: Mapping[str, object],
                    same_cpu: bool) -> tuple[bool, float, str]:
    """Whether the re-run ``new`` reproduces the stored values ``old``: the same value names, each value the study's
    ``check`` names within its reproduction tolerance, and, when the re-run ran on the CPU model of the stored one,
    every other value exactly (on another CPU they may move: best epochs, learning rates found by bisection); and
    the largest relative change of the values compared, with the one that moved most."""
    if set(old) != set(new):
        return False, math.inf, f"values {sorted(set(old) ^ set(new))} in only one of the two runs"
    largest, what = 0.0, ""
    for key in sorted(old):
        if key not in study.check and not same_cpu:
            continue
        tolerance = study.check.get(key)
        a, b = np.asarray(old[key], dtype=float), np.asarray(new[key], dtype=float)
        if a.shape != b.shape:
            return False, math.inf, f"{key}: stored {old[key]!r}, re-run {new[key]!r}"
        pairs = zip(a.ravel().tolist(), b.ravel().tolist())
        if not all(tolerance.allows(x, y) if tolerance is not None else x == y for x, y in pairs):
            return False, math.inf, f"{key}: stored {old[key]!r}, re-run {new[key]!r}"
        change = float(np.max(np.abs(b - a) / np.maximum(np.abs(a), 1e-300))) if a.size else 0.0
        if change >= largest:
            largest, what = change, key
    return True, largest, what


def verify_studies(studies: Mapping[str, Study] | list[Study], folder: str | os.PathLike, *, k: int = 2,
                   force: bool = False, rerun: bool = True, scheduler: Optional[str] = None,
                   workers: Optional[int] = None, progress: bool = True, client=None,
                   connect_timeout: float = 30.0) -> pd.DataFrame:
    """Check stored records against the current code without rerunning whole studies.

    For each study whose records came from other code than the current (or every study, with ``force``), re-run
    ``k`` of its stored seeds (:func:`neuralcontrol.studies.verification_seeds`: spread over them, never only seed 0), all studies'
    seeds on one Dask cluster. When every re-run reproduces its stored values (those ``Study.check`` names within
    their reproduction tolerances, the others exactly where the CPU model is the record's), the records are re-stamped with the current code hash and a ``verified`` entry
    (commit, code hash, seeds re-run, largest relative change, CPU, date); the values and the provenance of the
    run that computed them stay as they are. Otherwise the records are stale: with ``rerun`` the old file is
    kept as ``<study>.superseded.jsonl`` and the study is run afresh (its re-run seeds are kept), without it they
    are left as they are. A study whose re-run raises is reported as failed and left as it is. Returns one row
    per study: outcome, seeds re-run, largest change, seconds of the re-runs.
    """
    studies = list(studies.values()) if isinstance(studies, Mapping) else list(studies)
    for study in studies:
        if not isinstance(study, Study):
            raise ValueError(f"studies must be Study objects, got {type(study).__name__}")
    k = check_positive_int(k, "k")
    folder = Path(folder)
    plan, rows = {}, {}
    for study in studies:
        good, damaged = _scan(folder / f"{study.name}.jsonl", study.name)
        if damaged:
            raise DamagedRecords(folder / f"{study.name}.jsonl", [(n, why) for n, why, _ in damaged])
        if not good:
            rows[study.name] = {"outcome": "no records", "seeds re-run": "", "largest change": math.nan,
                                "seconds": 0.0, "code_hash": study.code_hash}
            continue
        if not force and {r["code_hash"] for r in good} == {study.code_hash}:
            rows[study.name] = {"outcome": "current", "seeds re-run": "", "largest change": math.nan,
                                "seconds": 0.0, "code_hash": study.code_hash}
            continue
        plan[study.name] = (study, {r["seed"]: r for r in good},
                            verification_seeds([r["seed"] for r in good], k))
    tasks = sorted(((study, seed) for study, stored, chosen in plan.values() for seed in chosen),
                   key=lambda task: -plan[task[0].name][1][task[1]]["wall_s"])  # longest first
    fresh: dict[str, dict[int, dict]] = {name: {} for name in plan}
    if tasks:
        _compute(tasks, lambda record: fresh[record["study"]].__setitem__(record["seed"], record),
                 scheduler=scheduler, workers=workers, progress=progress, client=client,
                 description=f"verifying {len(plan)} studies", connect_timeout=connect_timeout)
    for name, (study, stored, chosen) in plan.items():
        failed = {seed: fresh[name][seed] for seed in chosen if "failed" in fresh[name][seed]}
        if failed:  # the current code does not run: neither re-stamped nor rerun
            seed, record = next(iter(failed.items()))
            rows[name] = {"outcome": f"failed (seed {seed}: {_in_words(record)})",
                          "seeds re-run": " ".join(map(str, chosen)), "largest change": math.nan,
                          "seconds": sum(r["wall_s"] for r in fresh[name].values()), "code_hash": study.code_hash}
            continue
        results = [_largest_change(study, stored[seed]["values"], fresh[name][seed]["values"],
                                   same_cpu=stored[seed]["cpu"] == fresh[name][seed]["cpu"]) for seed in chosen]
        ok = all(r[0] for r in results)
        largest = max(r[1] for r in results)
        seconds = sum(fresh[name][seed]["wall_s"] for seed in chosen)
        row = {"seeds re-run": " ".join(map(str, chosen)), "largest change": largest, "seconds": seconds,
               "code_hash": study.code_hash}
        path = folder / f"{name}.jsonl"
        if ok:
            stamp = {"commit": fresh[name][chosen[0]]["commit"], "code_hash": study.code_hash, "seeds": chosen,
                     "largest_change": largest, "cpu": fresh[name][chosen[0]]["cpu"],
                     "finished": datetime.now(timezone.utc).isoformat(timespec="seconds")}
            records = [dict(r, code_hash=study.code_hash, verified=stamp) for _, r in sorted(stored.items())]
            with _locked(folder, study):
                _write_all(path, records)
            rows[name] = {"outcome": "verified", **row}
        else:
            why = next(r[2] for r in results if not r[0])
            rows[name] = {"outcome": f"stale ({why})" + ("; rerun" if rerun else ""), **row}
            if rerun:
                os.replace(path, path.with_name(f"{name}.superseded.jsonl"))
                with _locked(folder, study):
                    for seed in chosen:
                        _append(path, fresh[name][seed])
                run_study(study, folder, scheduler=scheduler, workers=workers, progress=progress, client=client,
                          connect_timeout=connect_timeout)
    return pd.DataFrame.from_dict(rows, orient="index")


@contextlib.contextmanager
def _locked(folder: Path, study: Study):
    with open(folder / f".{study.name}.lock", "w") as lock:
        try:  # two runs writing one file would store a seed twice
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"another run of study {study.name!r} is writing {folder / (study.name + '.jsonl')}; "
                             f"wait for it") from None
        yield


# --- reading the studies ----------------------------------------------------------------------------------------

def study_table(studies: Mapping[str, Study], folder: str | os.PathLike) -> pd.DataFrame:
    """One row per study: N, median and spread of its headline value, k of N within the claim (where the study
    names them), whether its records are stale, which code computed or last verified them (``records``), and the
    summed wall time of its seeds (``seed s``)."""
    rows = {}
    for name, study in studies.items():
        records = load_records(name, folder)
        if records.empty:
            rows[name] = {"result": study.headline, "N": 0, "records": "none stored"}
            continue
        row = {"result": study.headline, "N": len(records)}
        if study.headline is not None:
            values = records[study.headline].astype(float)
            row.update(median=values.median(), min=values.min(), max=values.max())
        if study.within is not None:
            row.update(within=sum(bool(study.within(r)) for r in records.to_dict("records")), claim=study.claim)
        rows[name] = {**row, "stale": set(records["code_hash"]) != {study.code_hash},
                      "records": records_origin(study, folder), "seed s": records["wall_s"].sum()}
    return pd.DataFrame.from_dict(rows, orient="index")


def records_origin(study: Study, folder: str | os.PathLike) -> str:
    """Which code the stored records of ``study`` come from, in words: ``"computed at <commit>"``, ``"verified at
    <commit> (seeds 3, 7 re-run; largest change 2e-12)"`` or how many are older than the current code."""
    good, _ = _scan(Path(folder) / f"{study.name}.jsonl", study.name)
    if not good:
        return "none stored"
    old = sum(r["code_hash"] != study.code_hash for r in good)
    if old:
        return f"{old} of {len(good)} from older code than the current"
    computed = "computed at " + ", ".join(sorted({_short(r["commit"]) for r in good}))
    stamps = [r.get("verified") for r in good]
    if all(isinstance(s, dict) for s in stamps) and len({json.dumps(s, sort_keys=True) for s in stamps}) == 1:
        s = stamps[0]
        seeds = ", ".join(map(str, s.get("seeds", [])))
        return (f"{computed}; verified at {_short(s.get('commit', ''))} (seeds {seeds} re-run, largest change "
                f"{s.get('largest_change', float('nan')):.1g})")
    return computed


def _short(commit: str) -> str:
    return commit[:7] + ("+modified" if commit.endswith("+modified") else "") if commit != "unknown" else commit


def stale_studies(studies: Mapping[str, Study], folder: str | os.PathLike) -> dict[str, str]:
    """Studies whose stored records were computed from other code than the current one: name -> why."""
    stale = {}
    for name, study in studies.items():
        records = load_records(name, folder)
        current = study.code_hash
        if records.empty:
            stale[name] = "no records"
        elif set(records["code_hash"]) != {current}:
            old = int((records["code_hash"] != current).sum())
            stale[name] = f"{old} of {len(records)} records come from other code than the current ({current})"
    return stale
