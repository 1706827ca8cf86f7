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
library code the study depends on (:func:`code_hash`, docstrings and comments left out), so that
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

__all__ = ["Study", "Reproduction", "RECORD_KEYS", "run_study", "load_records", "study_table", "code_hash", "stale_studies",
           "provenance", "DamagedRecords", "verify_studies", "verification_seeds",
           "records_origin"]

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

    Args:
        name: the file stem of its records (``results/studies/<name>.jsonl``).
        run: ``run(seed)`` trains with that seed, everything else fixed, and returns ``{value: number}``
            (numbers or lists of numbers), or an object whose ``values()`` method returns that (a section's
            experiment result). A module-level function, or its import path ``"package.module:function"``
            (imported when first used, so a registry can name experiments without importing them). Dask
            workers import it by name.
        seeds: how many seeds the study stores by default.
        depends: the package's modules the result depends on (``"training"``, ``"sections.mpc"``, a
            subpackage for all its files); their code, and that of ``run`` with the functions and constants it
            uses from its own module, is hashed into every record (:attr:`code_hash`).
        headline: the value that the book plots and counts.
        within: ``within(values) -> bool``: does this seed meet the paper's claim (its tolerance)?
        claim: the paper's claim in words, as the book's table states it.
        paper: the paper's value of ``headline``, where it gives one.
        check: the values a re-run must reproduce (the section's page for seed 0, :func:`verify_studies` for
            others), each with its reproduction tolerance (an object whose ``allows(stored, new)`` says whether
            ``new`` reproduces ``stored``, such as a :class:`Reproduction`).
        section: the notebook that shows the study.
        scorecard: the recorded results (``PAPER_VALUES`` keys) whose robustness the study measures.
        band: the paper's tolerance around ``paper`` as ``(low, high)``, for the plot.
        log: plot ``headline`` on a log scale.
    """

    name: str
    run: Callable[[int], object] | str
    seeds: int
    depends: tuple[str, ...]
    headline: str
    within: Callable[[Mapping[str, object]], bool]
    claim: str
    section: str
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
        """The hash of the code this study's records come from (:func:`code_hash`)."""
        return code_hash(self.depends, (self.function,))

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"name must be an identifier (it names the records' file), got {self.name!r}")
        check_positive_int(self.seeds, "seeds")
        if not callable(self.run) and not (isinstance(self.run, str) and self.run.count(":") == 1
                                           and all(self.run.partition(":")[::2])):
            raise ValueError(f"run must be a function or 'package.module:function', got {self.run!r}")
        for module in self.depends:
            if not _module_files(module):
                raise ValueError(f"depends: no module {module!r} in {PACKAGE}")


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


def _code_only(source: str) -> str:
    """The module's syntax tree without docstrings: what the code does, not how it is commented."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def _function_closure(function: Callable) -> dict[str, str]:
    """The code of ``function`` and of what it uses from its own module: the functions it calls there (their
    code, recursively, lambdas and nested functions included) and the constants it reads (their repr)."""
    import inspect
    import textwrap

    module = sys.modules[function.__module__]
    found, stack = {}, [function]
    while stack:
        f = stack.pop()
        key = f"{f.__module__}.{f.__qualname__}"
        if key in found:
            continue
        found[key] = _code_only(textwrap.dedent(inspect.getsource(f)))
        codes, names = [f.__code__], set()
        while codes:
            code = codes.pop()
            names.update(code.co_names)
            codes.extend(c for c in code.co_consts if inspect.iscode(c))
        for name in sorted(names):
            value = module.__dict__.get(name)
            if inspect.isfunction(value) and value.__module__ == module.__name__:
                stack.append(getattr(value, "__wrapped__", value))
            elif hasattr(value, "cache_info") and hasattr(value, "__wrapped__"):  # an lru_cache'd helper
                stack.append(value.__wrapped__)
            elif isinstance(value, (int, float, str, tuple, frozenset)) or (
                    hasattr(value, "__dataclass_fields__") and not isinstance(value, type)):
                found[f"{module.__name__}.{name}"] = repr(value)
    return found


def code_hash(depends: tuple[str, ...], functions: tuple[Callable, ...] = ()) -> str:
    """A hash of the code of the modules ``depends`` and of ``functions`` with what they use from their own module
    (docstrings and comments left out), 16 hex digits."""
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


def provenance() -> dict:
    """Where and with what a record is computed: commit, package versions, CPU model, device."""
    import torch

    from . import __version__

    versions = {"python": platform.python_version(), "neuralcontrol": __version__, "torch": torch.__version__,
                "numpy": np.__version__}
    for name in ("scipy", "torchdiffeq", "dask", "distributed"):
        try:
            versions[name] = __import__(name).__version__
        except ImportError:
            pass
    return {"commit": _commit(), "versions": versions, "cpu": cpu_model(), "device": "cpu"}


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
    """Run one seed of ``study`` on one thread and return its record: the task each Dask worker runs."""
    import torch

    torch.set_num_threads(1)
    start = time.perf_counter()
    values = study.values(seed)
    wall = time.perf_counter() - start
    bad = [key for key, value in values.items() if not _finite(value)]
    if bad:
        raise ValueError(f"study {study.name!r}, seed {seed}: non-finite values {bad}")
    return {"study": study.name, "seed": int(seed), "values": values, "wall_s": round(wall, 3),
            "code_hash": study.code_hash, **provenance(),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds")}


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


# --- running ----------------------------------------------------------------------------------------------------

def run_study(study: Study, folder: str | os.PathLike, *, seeds: Optional[int] = None,
              scheduler: Optional[str] = None, workers: Optional[int] = None, progress: bool = True,
              client=None) -> pd.DataFrame:
    """Compute the missing seeds ``0 .. seeds-1`` of ``study`` on Dask and append their records; return all.

    Args:
        study: what to run.
        folder: where ``<study>.jsonl`` lives (created when missing).
        seeds: how many seeds the study should have (default ``study.seeds``).
        scheduler: a ``dask.distributed`` scheduler's address (``tcp://host:8786``); default: a
            ``LocalCluster`` started here with ``workers`` single-threaded worker processes.
        workers: local worker processes (default: one per core); only without ``scheduler``.
        progress: a tqdm bar over the completed seeds.
        client: an existing ``distributed.Client`` to use instead (e.g. on a dask-jobqueue cluster).
    """
    if not isinstance(study, Study):
        raise ValueError(f"study must be a Study, got {type(study).__name__}")
    seeds = study.seeds if seeds is None else check_positive_int(seeds, "seeds")
    if workers is not None:
        workers = check_positive_int(workers, "workers")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be an address such as 'tcp://host:8786', got {scheduler!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{study.name}.jsonl"
    with _locked(folder, study):
        stored = {r["seed"] for r in _set_aside(path, study.name)}
        todo = [seed for seed in range(seeds) if seed not in stored]
        if progress:
            print(f"study {study.name}: {len(stored)} seed(s) stored, {len(todo)} to run", file=sys.stderr)
        if todo:
            _run_on_dask(study, todo, path, scheduler=scheduler, workers=workers, progress=progress, client=client)
    return load_records(study.name, folder)


def _run_on_dask(study: Study, todo: list[int], path: Path, *, scheduler, workers, progress, client) -> None:
    _compute([(study, seed) for seed in todo], lambda record: _append(path, record), scheduler=scheduler,
             workers=workers, progress=progress, client=client, description=f"study {study.name}")


def _compute(tasks: list[tuple[Study, int]], on_record: Callable[[dict], None], *, scheduler, workers, progress,
             client, description: str) -> None:
    """Compute the record of every ``(study, seed)`` of ``tasks`` on Dask, handing each to ``on_record`` as it
    arrives (in the order they finish)."""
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
            client = Client(scheduler)
        own.insert(0, client)
    try:
        # pure=False: each submission its own task; key names the seed, so a retried task is the same task
        # priority: the cluster starts the tasks in the order given (the longest first, where the caller sorted)
        futures = [client.submit(compute_record, study, seed, key=f"{study.name}-seed-{seed}", pure=False,
                                 priority=len(tasks) - i) for i, (study, seed) in enumerate(tasks)]
        bar = tqdm(total=len(futures), desc=description, unit="seed", disable=not progress)
        try:
            for future in as_completed(futures):
                on_record(future.result())
                bar.update()
                future.release()
        finally:
            bar.close()
    finally:
        for thing in own:
            thing.close()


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
                   workers: Optional[int] = None, progress: bool = True, client=None) -> pd.DataFrame:
    """Check stored records against the current code without rerunning whole studies.

    For each study whose records came from other code than the current (or every study, with ``force``), re-run
    ``k`` of its stored seeds (:func:`neuralcontrol.studies.verification_seeds`: spread over them, never only seed 0), all studies'
    seeds on one Dask cluster. When every re-run reproduces its stored values (those ``Study.check`` names within
    their reproduction tolerances, the others exactly where the CPU model is the record's), the records are re-stamped with the current code hash and a ``verified`` entry
    (commit, code hash, seeds re-run, largest relative change, CPU, date); the values and the provenance of the
    run that computed them stay as they are. Otherwise the records are stale: with ``rerun`` the old file is
    kept as ``<study>.superseded.jsonl`` and the study is run afresh (its re-run seeds are kept), without it they
    are left as they are. Returns one row per study: outcome, seeds re-run, largest change, seconds of the re-runs.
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
                 description=f"verifying {len(plan)} studies")
    for name, (study, stored, chosen) in plan.items():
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
                run_study(study, folder, scheduler=scheduler, workers=workers, progress=progress, client=client)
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
    """One row per study: N, median and spread of its headline value, k of N within the paper's claim, whether
    its records are stale, which code computed or last verified them (``records``), and the summed wall time of
    its seeds (``seed s``)."""
    rows = {}
    for name, study in studies.items():
        records = load_records(name, folder)
        if records.empty:
            rows[name] = {"result": study.headline, "N": 0, "records": "none stored"}
            continue
        values = records[study.headline].astype(float)
        flags = [bool(study.within(row)) for row in records.to_dict("records")]
        rows[name] = {"result": study.headline, "N": len(records), "median": values.median(),
                      "min": values.min(), "max": values.max(), "within": sum(flags),
                      "claim": study.claim, "stale": set(records["code_hash"]) != {study.code_hash},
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
