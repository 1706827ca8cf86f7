"""Sphinx directive ``scorecard`` (for MyST pages): the reproduction table, built from ``results/*.json``.

Every notebook records its results with :class:`neuralcontrol.Results`; this directive reads those files at build
time (through :func:`neuralcontrol.results.scorecard_table`), so the scorecard can never disagree with the
notebooks. A malformed record or a status that does not follow from its numbers fails the build.

Each row links to the notebook cell that recorded it: when a notebook page is read, the code cell whose source
contains ``record("<key>"`` gets the label :func:`neuralcontrol.results.result_anchor` of that key. A row whose cell
cannot be found is then a broken reference, which CI's nitpicky build turns into an error.
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

from neuralcontrol.results import load_results, result_anchor, scorecard_table

RECORD_CALL = re.compile(r"""\.record\(\s*["']([^"']+)["']""")


class ScorecardDirective(SphinxDirective):
    has_content = False

    def run(self) -> list[nodes.Node]:
        directory = Path(self.env.srcdir) / "results"  # srcdir is the repository root
        for path in directory.glob("*.json"):
            self.env.note_dependency(str(path))
        lines, _ = scorecard_table(load_results(directory))
        container = nodes.container(classes=["scorecard"])
        self.state.nested_parse(StringList(lines, source="scorecard"), self.content_offset, container)
        return [container]


def _label_recording_cells(app, doctree) -> None:
    """Give each notebook cell that records a result the label of that result."""
    docname = app.env.docname
    std = app.env.get_domain("std")
    title = next(iter(doctree.findall(nodes.title)), None)
    title = title.astext() if title is not None else docname
    for cell in doctree.findall(nodes.container):
        if "cell" not in cell.get("classes", []):
            continue
        source = "\n".join(block.astext() for block in cell.findall(nodes.literal_block))
        for key in RECORD_CALL.findall(source):
            label = result_anchor(key)
            if label not in cell["ids"]:
                cell["ids"].append(label)
            std.anonlabels[label] = (docname, label)
            std.labels[label] = (docname, label, f"{title}: {key}")


def setup(app):
    app.add_directive("scorecard", ScorecardDirective)
    app.connect("doctree-read", _label_recording_cells)
    return {"version": "0.2", "parallel_read_safe": True, "parallel_write_safe": True}
