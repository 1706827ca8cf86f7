"""Citable figures: each result figure is served as ``figures/<label>.pdf`` and ``.png`` with a download link.

A notebook saves every figure with :func:`neuralcontrol.save_figure` under ``book/figures/`` (git-ignored: it
is regenerated whenever the notebook runs), using the figure's label as its file name. This extension

- adds a "Download: PDF · PNG" line under every figure whose label starts with ``fig-``, and
- copies those files to ``figures/`` at the top of the built site, so each figure has a stable address.

A labelled figure without its files is a warning (an error in CI's ``-W`` build): its notebook has not run.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)
FORMATS = ("pdf", "png")


def _figures_dir(app) -> Path:
    return Path(app.srcdir) / "book" / "figures"


def _labels(node: nodes.figure) -> list[str]:
    return [name for name in node.get("names", []) if name.startswith("fig-")]


def _add_links(app, doctree, docname) -> None:
    if app.builder.format != "html":
        return
    up = "../" * docname.count("/")
    for figure in list(doctree.findall(nodes.figure)):
        for label in _labels(figure):
            missing = [f for f in FORMATS if not (_figures_dir(app) / f"{label}.{f}").is_file()]
            if missing:
                logger.warning(f"figure {label!r} has no book/figures/{label}.{{{','.join(missing)}}}: "
                               "run its notebook", location=figure)
                continue
            links = " · ".join(f'<a class="reference download" href="{up}figures/{label}.{f}" '
                               f'download>{f.upper()}</a>' for f in FORMATS)
            html = f'<p class="figure-download">Download <code>{label}</code>: {links}</p>'
            figure.parent.insert(figure.parent.index(figure) + 1, nodes.raw("", html, format="html"))


def _copy(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    labels = [label for label in app.env.domaindata["std"]["labels"] if label.startswith("fig-")]
    target = Path(app.outdir) / "figures"
    target.mkdir(exist_ok=True)
    for label in labels:
        for f in FORMATS:
            source = _figures_dir(app) / f"{label}.{f}"
            if source.is_file():
                shutil.copyfile(source, target / source.name)


def setup(app):
    app.connect("doctree-resolved", _add_links)
    app.connect("build-finished", _copy)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
