"""The notebook gate: how pytest (nbval) executes the book's notebooks and what it compares.

Two kinds of comparison, so that the gate passes on any CPU and still fails when a result changes:

- nbval runs with ``--nbval-lax``: it compares the printed text of the cells tagged ``nbval-check-output``
  only. Those print what is identical on every machine: exact answers, data, and numbers rounded far
  above any rounding difference.
- Every notebook saves its results through :class:`neuralcontrol.Results`; here they go to
  ``_build/gate/results/`` and are compared on saving with the committed ``results/`` under each value's
  reproduction tolerance (``neuralcontrol.book.results.Reproduction``). A value outside it fails the saving
  cell, with the committed and the new value in the message; ``_build/gate/results/reproduction/`` keeps
  a report per notebook.

``pytest --reproduction=strict`` (``make test-strict``) is the recording machine's mode: every output of
every cell compared as text (nbval without ``--nbval-lax``) and every recorded value bit for bit.

Torch gets one thread per kernel unless ``OMP_NUM_THREADS`` says otherwise (two notebooks run at once on
two cores); the notebooks run longest first (``book/execution_times.json``), so that two workers finish
together.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GATE = ROOT / "_build" / "gate"
TIMES = Path(__file__).resolve().parent / "execution_times.json"


def pytest_addoption(parser):
    parser.addoption("--reproduction", choices=("tolerant", "strict"), default="tolerant",
                     help="tolerant (default): checked cells as text, recorded values within their reproduction "
                          "tolerance; strict: every output as text and every recorded value bit for bit")


def pytest_configure(config):
    strict = config.getoption("reproduction") == "strict"
    # lax: compare the checked cells only; strict: every cell's output, as recorded
    config.option.nbval_lax = not strict
    # The kernels nbval starts inherit this environment.
    os.environ["NEURALCONTROL_RESULTS"] = str(GATE / "results")
    os.environ["NEURALCONTROL_COMPARE"] = str(ROOT / "results")
    os.environ["NEURALCONTROL_STRICT"] = "1" if strict else "0"
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def expected_seconds() -> dict[str, float]:
    """The last recorded execution time of each notebook (``tools/run_notebooks.py`` writes the file)."""
    if not TIMES.is_file():
        return {}
    return {name: float(seconds) for name, seconds in json.loads(TIMES.read_text())["seconds"].items()}


def pytest_collection_modifyitems(session, config, items):
    # Longest first: the notebooks by their recorded time, then everything else in collection order. The
    # sort is stable, so the cells of a notebook keep their order.
    seconds = expected_seconds()

    def rank(item):
        path = Path(item.path)
        if path.suffix == ".ipynb":
            return (0, -seconds.get(path.stem, 0.0))
        return (1, 0.0)

    items.sort(key=rank)
