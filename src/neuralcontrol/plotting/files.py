"""``save_figure``: citable figure files at stable paths, the same bytes for the same figure."""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib.pyplot as plt

__all__ = ["save_figure"]

_LABEL = re.compile(r"^[a-z0-9][a-z0-9-]*$")


FIGURES_ENV = "NEURALCONTROL_FIGURES"  # set by ``python -m neuralcontrol reproduce`` to redirect the figures


def save_figure(fig: plt.Figure, label: str, directory: str | os.PathLike | None = None) -> dict[str, Path]:
    """Write ``<directory>/<label>.png`` and ``.pdf``; ``label`` is the figure's stable name.

    ``directory`` defaults to ``$NEURALCONTROL_FIGURES`` if set, else ``figures`` (a notebook runs in ``book/``,
    so its figures land in ``book/figures/``, where the book's build finds them).

    The label is the one used as the figure's ``{numref}`` target, so it must be lowercase letters,
    digits and hyphens (e.g. ``fig-beverton-holt``). The PDF carries no creation date, so saving the
    same figure twice gives the same bytes.
    """
    if not isinstance(label, str) or not _LABEL.match(label):
        raise ValueError(f"label must be lowercase letters, digits and hyphens, got {label!r}")
    directory = Path(directory if directory is not None else os.environ.get(FIGURES_ENV, "figures"))
    directory.mkdir(parents=True, exist_ok=True)
    paths = {"png": directory / f"{label}.png", "pdf": directory / f"{label}.pdf"}
    fig.savefig(paths["png"], metadata={"Software": None})
    fig.savefig(paths["pdf"], metadata={"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None})
    return paths
