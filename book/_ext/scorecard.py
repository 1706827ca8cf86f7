"""Sphinx directive ``scorecard`` (for MyST pages): the reproduction table, built from ``results/*.json``.

Every notebook records its results with :class:`neuralcontrol.Results`; this directive reads those files at build
time (through :func:`scorecard_table`), so the scorecard can never disagree with the
notebooks. A malformed record or a status that does not follow from its numbers fails the build.

Each row links to the notebook cell that recorded it: when a notebook page is read, the code cell whose source
contains ``record("<key>"`` gets the label :func:`result_anchor` of that key. A row whose cell
cannot be found is then a broken reference, which CI's nitpicky build turns into an error.
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

from neuralcontrol.book.results import PAPER_VALUES, STATUSES, load_results, validate_record

RECORD_CALL = re.compile(r"""\.record\(\s*["']([^"']+)["']""")


def result_anchor(key: str) -> str:
    """The label of the notebook cell that records ``key`` (e.g. ``result-mpc-j10-nodec``); the book's scorecard
    extension puts it on that cell, so each scorecard row links to the computation."""
    return "result-" + "".join(c if c.isalnum() else "-" for c in key.lower())


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.6g}"


def _cell(text) -> str:
    return str(text).replace("|", "\\|")  # a bare | would end the Markdown table cell


def value_link(record: dict) -> str:
    """This book's value as a reference to the notebook cell that computed it."""
    return f"{{ref}}`{_fmt(record['value'])} <{result_anchor(record['key'])}>`"


def paper_order(record: dict) -> tuple:
    """Sort key: the paper's section of the record (``§2.3.1`` before ``§3.1``), then its place in its notebook."""
    section = record["where"].split(",")[0].split()[0].lstrip("§")
    return tuple(int(part) if part.isdigit() else 0 for part in section.split("."))


def is_timing(record: dict) -> bool:
    """A wall time: the registry compares it with nothing (a time on another machine is no reproduction claim)."""
    ref = PAPER_VALUES.get(record["key"])
    return ref is not None and ref.reproduction is not None and not ref.reproduction.compared


def robustness() -> dict[str, str]:
    """Result key -> ``"k of N"``: of the stored seeds of the study that covers the result, how many meet the
    paper's claim (``neuralcontrol.book.views``); results without a study are not in it."""
    from neuralcontrol.book.studies import STUDIES
    from neuralcontrol.book.views import within

    out = {}
    for name, study in STUDIES.items():
        k, n = within(name)
        if n:
            for key in study.scorecard:
                out[key] = f"{{ref}}`{k} of {n} <study-{name.replace('_', '-')}>`"
    return out


def scorecard_table(records: list[dict], seeds: dict[str, str] | None = None) -> tuple[list[str], dict[str, int]]:
    """The scorecard as MyST Markdown lines and the counts of its statuses.

    A count line, then one row per result in the paper's order: the quantity, where the paper reports it, the
    paper's value, this book's (a link to the notebook cell that computed it), the tolerance, the status and, from
    ``seeds`` (key -> text, see :func:`robustness`), how many seeds of its study meet the paper's claim; the
    reason of a tolerance and of a difference are numbered notes below the table, so rows stay one or two lines
    tall. Wall times follow in a table of their own and are not counted: a time measures the machine. Raises
    ``ValueError`` for a malformed record or an unknown status.
    """
    for r in records:
        validate_record(r)
    ordered = sorted(records, key=paper_order)  # stable: within a section, the notebook's own order
    results, timings = [r for r in ordered if not is_timing(r)], [r for r in ordered if is_timing(r)]
    counts = {status: 0 for status in STATUSES}
    rows, notes = [], []

    def note(text: str) -> str:
        notes.append(text)
        return f"[{len(notes)}]"

    for r in results:
        counts[r["status"]] += 1
        status = r["status"]
        tolerance = _fmt(r["tolerance"])
        if r.get("tolerance_reason"):
            tolerance += " " + note(f"{r['quantity']}, tolerance: {r['tolerance_reason']}")
        if status == "differs":
            ref = PAPER_VALUES.get(r["key"])
            why = (ref.why_differs if ref is not None else "") or r.get("note", "")
            if why:
                status += " " + note(f"{r['quantity']}, why it differs: {why}")
        robust = (seeds or {}).get(r["key"], "—")
        rows.append(f"| {_cell(r['quantity'])} | {_cell(r['where'])} | {_fmt(r['paper'])} | {value_link(r)} | "
                    f"{_cell(tolerance)} | {_cell(status)} | {robust} |")
    with_paper = counts["reproduced"] + counts["differs"]
    lines = [
        f"**{counts['reproduced']} of {with_paper} reproduced.** Of the {with_paper} numbers the paper reports that this "
        f"book recomputes, {counts['reproduced']} are reproduced within their tolerance and {counts['differs']} differ; "
        f"{counts['no paper value']} further results have no paper value to compare with. Wall times are listed "
        "apart and not counted. *Seeds*: of the independent training runs of the result's seed study, how many meet "
        "the paper's claim (a dash: not a trained result).",
        "",
        "| quantity | in the paper | paper | this book | tolerance | status | seeds |",
        "| --- | --- | ---: | ---: | --- | --- | --- |",
        *rows,
        "",
        *[f"{i}. {_cell(text)}" for i, text in enumerate(notes, 1)],
    ]
    if timings:
        lines += ["", "**Wall times**, the paper's machine against this build's (not a reproduction claim):", "",
                  "| quantity | in the paper | paper (s) | this build (s) |", "| --- | --- | ---: | ---: |",
                  *[f"| {_cell(r['quantity'])} | {_cell(r['where'])} | {_fmt(r['paper'])} | {value_link(r)} |"
                    for r in timings]]
    return lines, counts


class ScorecardDirective(SphinxDirective):
    has_content = False

    def run(self) -> list[nodes.Node]:
        directory = Path(self.env.srcdir) / "results"  # srcdir is the repository root
        for path in [*directory.glob("*.json"), *directory.glob("studies/*.jsonl")]:
            self.env.note_dependency(str(path))
        lines, _ = scorecard_table(load_results(directory), robustness())
        container = nodes.container(classes=["scorecard"])
        self.state.nested_parse(StringList(lines, source="scorecard"), self.content_offset, container)
        return [container]


def _label_recording_cells(app, doctree) -> None:
    """Give each notebook cell that records a result the label of that result. The cell's code is read from the
    notebook itself: a recording cell whose input the page hides (``remove-input``) shows only its output."""
    import json
    from pathlib import Path

    docname = app.env.docname
    std = app.env.get_domain("std")
    title = next(iter(doctree.findall(nodes.title)), None)
    title = title.astext() if title is not None else docname
    path = Path(app.env.doc2path(docname))
    cells = json.loads(path.read_text())["cells"] if path.suffix == ".ipynb" else None
    for cell in doctree.findall(nodes.container):
        if "cell" not in cell.get("classes", []):
            continue
        if cells is not None and isinstance(cell.get("cell_index"), int):
            source = "".join(cells[cell["cell_index"]]["source"])
        else:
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
