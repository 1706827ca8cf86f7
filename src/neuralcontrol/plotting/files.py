"""``save_figure``: citable figure files at stable paths, the same bytes for the same figure."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import matplotlib.pyplot as plt

__all__ = ["save_figure"]

_LABEL = re.compile(r"^[a-z0-9][a-z0-9-]*$")


FIGURES_ENV = "NEURALCONTROL_FIGURES"  # set by ``python -m neuralcontrol reproduce`` to redirect the figures


def _axes_text(fig: plt.Figure) -> list[dict]:
    """The text of each visible axes of ``fig``, in the figure's order: ``{"title", "xlabel", "ylabel"}``, the
    title being the centre title or, where that is empty, the left one (then the right one). A colorbar is an axes
    too: its entry carries its label and ``"colorbar": True``. An axes turned off with no title (a panel that only
    holds a legend) has no entry."""
    entries = []
    for ax in fig.axes:
        title = ax.get_title("center") or ax.get_title("left") or ax.get_title("right")
        if not ax.get_visible() or (not ax.axison and not title):
            continue
        entry = {"title": title, "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel()}
        if hasattr(ax, "_colorbar"):  # matplotlib marks a colorbar's axes so
            entry["colorbar"] = True
        entries.append(entry)
    return entries


def save_figure(fig: plt.Figure, label: str, directory: str | os.PathLike | None = None) -> dict[str, Path]:
    """Write ``<directory>/<label>.png`` and ``.pdf``; ``label`` is the figure's stable name.

    ``directory`` defaults to ``$NEURALCONTROL_FIGURES`` if set, else ``figures`` (a notebook runs in ``book/``,
    so its figures land in ``book/figures/``, where the book's build finds them).

    The label is the one used as the figure's ``{numref}`` target, so it must be lowercase letters,
    digits and hyphens (e.g. ``fig-beverton-holt``). The PNG carries a text chunk ``Axes``, for readers and tools
    that cannot see the picture: a JSON list with one ``{"title", "xlabel", "ylabel"}`` per visible axes in the
    figure's order (the centre title, else the left one; a colorbar's entry has its label and ``"colorbar": true``;
    a panel turned off with no title, one that only holds a legend, has none). Neither file carries a date or the
    software's version, so saving the same figure twice gives the same bytes.
    """
    if not isinstance(label, str) or not _LABEL.match(label):
        raise ValueError(f"label must be lowercase letters, digits and hyphens, got {label!r}")
    directory = Path(directory if directory is not None else os.environ.get(FIGURES_ENV, "figures"))
    directory.mkdir(parents=True, exist_ok=True)
    paths = {"png": directory / f"{label}.png", "pdf": directory / f"{label}.pdf"}
    # ASCII JSON (non-ASCII text escaped): Pillow then writes a plain tEXt chunk, which every PNG reader shows
    axes = json.dumps(_axes_text(fig), ensure_ascii=True)
    fig.savefig(paths["png"], metadata={"Software": None, "Axes": axes})
    fig.savefig(paths["pdf"], metadata={"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None})
    return paths
