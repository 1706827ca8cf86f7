"""The book's view of its seed studies (:mod:`.studies`): their stored records under ``results/studies/``, the
count of seeds within each paper claim, the plot each section shows, and the check that a section's own run is
seed 0 of its study. Reading only: the studies run with ``python -m neuralcontrol study NAME``."""

from __future__ import annotations

import math
import re
from typing import Iterable, Mapping, Optional

import matplotlib.pyplot as plt

from .style import plot_seed_values
from .results import project_root
from ..studies import load_records
from .studies import J4_BOUND, STUDIES

__all__ = ["FOLDER", "TITLES", "QUANTITIES", "CLAIM_LIMITS", "quantity", "records", "within", "summary", "plot",
           "overview", "check_book_run"]

#: Where the book's study records are committed.
FOLDER = project_root() / "results" / "studies"

#: Each study's plot title: the paper's section it follows, by name and number.
TITLES = {
    "beverton_holt": "Beverton–Holt harvest (§2.1)",
    "single_sourcing": "single sourcing (§2.3.1)",
    "dual_sourcing": "dual sourcing (§2.3.2)",
    "predator_prey": "predator–prey ABM (§2.2)",
    "block_move": "block move (§3.1)",
    "microbiome": "microbiome (§3.2)",
    "kuramoto": "Kuramoto (§3.3)",
    "mpc": "MPC comparison (§4)",
    "conformal": "conformal prediction (§5)",
}

#: Each study's headline value in words: its plot's y-axis label (broken where a panel of the overview is narrow).
QUANTITIES = {
    "beverton_holt": "relative gap of $J_1$\nto the optimum",
    "single_sourcing": "exact cost per period",
    "dual_sourcing": "exact cost per period",
    "predator_prey": "predators on unseen instances\n/ free predators",
    "block_move": "largest $J_4$ over depths\nof 8 layers or more",
    "microbiome": "lowest training loss $J_6$",
    "kuramoto": "NODEC's control energy\n/ AGM's",
    "mpc": "NODEC's cost $J_{10}$",
    "conformal": "coverage of the\n90 % intervals",
}


def quantity(name: str) -> str:
    """Study ``name``'s headline value in words as plain text, for a table or a printed line (``$J_{10}$`` as J10,
    on one line)."""
    if name not in QUANTITIES:
        raise ValueError(f"name must be one of {sorted(QUANTITIES)}, got {name!r}")
    return re.sub(r"\$([A-Za-z])_\{?(\w+)\}?\$", r"\1\2", QUANTITIES[name]).replace("\n", " ").replace("  ", " ")


#: The claim's threshold on the headline value and its legend entry, for each study without a paper band whose
#: claim is one threshold on that value (the ``within`` of its study in ``neuralcontrol.book.studies.STUDIES``).
CLAIM_LIMITS = {
    "beverton_holt": (0.01, "claim: within 1 %"),
    "block_move": (J4_BOUND, "claim: below $10^{-7}$ (the paper's bound)"),
}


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
    return (f"{k} of {n} seeds meet the claim:\n  {study.claim}\n{quantity(name)}: median {values.median():.4g} "
            f"(min {values.min():.4g}, max {values.max():.4g}){missing}")


def plot(name: str, book: Optional[float] = None, ax=None):
    """The distribution of ``name``'s headline value over its seeds under the title of its section, the book's run,
    the paper's value and the claim's threshold (``CLAIM_LIMITS``) marked; the legend, beside the axes, counts
    the seeds within the claim, outside it and those that gave no value (failed runs, not drawn)."""
    return _draw(name, book=book, ax=ax)


def _draw(name: str, *, book: Optional[float] = None, ax=None, shared: bool = False):
    """:func:`plot`; ``shared``: for a figure with one legend for all panels (no legend and no counts here, the
    threshold's entry named alike in every panel)."""
    study, table = STUDIES[name], records(name)
    flags = _flags(name, table)
    shown = table[study.headline].notna().to_numpy()  # a seed that gave no value (a failed run) is not a point
    flags = [flag for flag, keep in zip(flags, shown) if keep]
    limit, limit_label = CLAIM_LIMITS.get(name, (None, ""))
    paper = None if limit is not None and study.paper == limit else study.paper  # the claim's line is the paper's
    fig = plot_seed_values(table[study.headline][shown], flags, label=QUANTITIES[name], book=book, paper=paper,
                           band=study.band, limit=limit, limit_label="claim's threshold" if shared else limit_label,
                           log=study.log, missing=int((~shown).sum()), counts=not shared, legend=not shared, ax=ax)
    (ax if ax is not None else fig.axes[0]).set_title(TITLES[name])
    return fig


def overview(names: Optional[Iterable[str]] = None, *, columns: int = 3) -> plt.Figure:
    """The seed values of every study (or of ``names``, in their order) in one figure of the book's width, 8 in:
    ``columns`` panels to a row, each under its section's title with its counts of seeds under it, and one legend
    for all panels below them. Shown 790 px wide, as on the book's page, its 10-pt text is about 13.7 CSS px."""
    names = list(STUDIES) if names is None else list(names)
    unknown = [name for name in names if name not in STUDIES]
    if unknown or not names:
        raise ValueError(f"names must be some of {sorted(STUDIES)}, got {names!r}")
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(8.0, 2.9 * rows + 0.5), layout="constrained", squeeze=False)
    entries = {}
    for name, ax in zip(names, axes.ravel()):
        _draw(name, ax=ax, shared=True)
        k, n = within(name)
        missing = int(records(name)[STUDIES[name].headline].isna().sum())
        ax.set_xlabel(f"{k} of {n} within the claim" + (f"\n{missing} gave no value" if missing else ""))
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    order = ["seed within the claim", "seed outside the claim", "paper's value", "paper's tolerance"]
    labels = sorted(entries, key=lambda label: order.index(label) if label in order else len(order))
    fig.legend([entries[label] for label in labels], labels, loc="outside lower center", ncol=3)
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
