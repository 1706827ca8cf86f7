"""The book's view of its seed studies (:mod:`.studies`): their stored records under ``results/studies/``, the
count of seeds within each paper claim, the plot each section shows, and the check that a section's own run is
seed 0 of its study. Reading only: the studies run with ``python -m neuralcontrol study NAME``."""

from __future__ import annotations

from typing import Mapping, Optional

from .style import plot_seed_values
from .results import project_root
from ..studies import load_records
from .studies import STUDIES

__all__ = ["FOLDER", "records", "within", "summary", "plot", "check_book_run"]

#: Where the book's study records are committed.
FOLDER = project_root() / "results" / "studies"


def records(name: str):
    """The stored records of the book's study ``name``, one row per seed (:func:`neuralcontrol.load_records`)."""
    if name not in STUDIES:
        raise ValueError(f"name must be one of {sorted(STUDIES)}, got {name!r}")
    return load_records(name, FOLDER)


def _flags(name: str, table) -> list[bool]:
    """Whether each stored seed (a row of ``table``) meets the study's claim."""
    return [bool(STUDIES[name].within(row)) for row in table.to_dict("records")]


def within(name: str) -> tuple[int, int]:
    """``(k, N)``: how many of the ``N`` stored seeds of ``name`` meet the paper's claim."""
    flags = _flags(name, records(name))
    return sum(flags), len(flags)


def summary(name: str) -> str:
    """``"k of N seeds meet the claim:"``, the claim, and the headline's median, smallest and largest value: the lines
    each section prints above its plot."""
    study, table = STUDIES[name], records(name)
    k, n = within(name)
    values = table[study.headline].dropna()
    missing = f"; {n - len(values)} seed(s) gave none" if len(values) < n else ""
    return (f"{k} of {n} seeds meet the claim:\n  {study.claim}\n{study.headline}: median {values.median():.4g} "
            f"(min {values.min():.4g}, max {values.max():.4g}){missing}")


def plot(name: str, book: Optional[float] = None, ax=None):
    """The distribution of ``name``'s headline value over its seeds, the book's run and the paper's value marked;
    seeds without the value (failed runs) are counted in the label."""
    study, table = STUDIES[name], records(name)
    flags = _flags(name, table)
    shown = table[study.headline].notna().to_numpy()  # a seed that gave no value (a failed run) is not a point
    flags = [flag for flag, keep in zip(flags, shown) if keep]
    label = f"{study.headline} ({shown.sum()} of {len(table)} seeds)"
    fig = plot_seed_values(table[study.headline][shown], flags, label=label, book=book,
                           paper=study.paper, band=study.band, log=study.log, ax=ax)
    (ax if ax is not None else fig.axes[0]).set_title(name.replace("_", " "))
    return fig


def check_book_run(name: str, run) -> str:
    """Check that the section's own run, seed 0 of the study, reproduces the stored record of seed 0: each value the
    study's ``check`` names within its reproduction tolerance. ``run``: the section's experiment result (with a
    ``values()`` method) or a mapping of values. Raises AssertionError where one does not reproduce."""
    study, table = STUDIES[name], records(name)
    values = run if isinstance(run, Mapping) else run.values()
    missing = [key for key in study.check if key not in values]
    if missing:
        raise ValueError(f"run: no value {missing} of study {name}'s check (it has {sorted(values)})")
    stored = table.loc[table["seed"] == 0]
    if stored.empty:
        raise AssertionError(f"study {name}: no stored record of seed 0 in {FOLDER}")
    stored = stored.iloc[0]
    for key in study.check:
        old, new = float(stored[key]), float(values[key])
        assert study.check[key].allows(old, new), (
            f"study {name}, seed 0: {key} = {new!r} does not reproduce the stored {old!r}")
    return f"this run is seed 0 of the study and matches its stored record in\n  {', '.join(study.check)}"
