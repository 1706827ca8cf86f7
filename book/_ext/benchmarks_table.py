"""Sphinx directive ``benchmarks``: the performance table, read from ``benchmarks/summary.json``.

``make bench`` runs the benchmarks and writes that file (:mod:`benchmarks.collect`); the build only reads it, so
the page shows the last measured run, with its date, core count and versions, and never re-measures.
"""

from __future__ import annotations

import json
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


def _seconds(s: float) -> str:
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns")):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s:.3g} s"


def _ratio(x: float) -> str:
    return f"{x:,.0f}×" if x >= 100 else f"{x:.3g}×"


def table_lines(summary: dict) -> list[str]:
    lines = [
        "| § | task | anchor | this library | anchor | anchor / ours | note |",
        "| --- | --- | --- | ---: | ---: | ---: | --- |",
    ]
    runs: dict[str, str] = {}
    for r in summary["rows"]:
        lines.append(f"| {r['section']} | {r['task']} | {r['anchor']} | {_seconds(r['ours_s'])} | "
                     f"{_seconds(r['anchor_s'])} | {_ratio(r['speedup'])} | {r['note']} |")
        load = " (machine loaded)" if r.get("load_warning") else ""
        runs.setdefault(r["section"], f"{r['date']}, {r['cores']} cores, {r['versions']}{load}")
    lines += ["", "Measured (one run per section, both sides in the same run, one thread each):", ""]
    lines += [f"- {section}: {run}" for section, run in runs.items()]
    lines += ["", f"Collected into `benchmarks/summary.json` {summary['collected']} on "
                  f"{summary['collected_on']['cores']} cores ({summary['collected_on']['cpu']})."]
    return lines


class BenchmarksDirective(SphinxDirective):
    has_content = False

    def run(self) -> list[nodes.Node]:
        path = Path(self.env.srcdir) / "benchmarks" / "summary.json"
        self.env.note_dependency(str(path))
        if not path.is_file():
            raise self.error(f"{path} is missing: run `make bench`")
        container = nodes.container(classes=["benchmarks"])
        self.state.nested_parse(StringList(table_lines(json.loads(path.read_text())), source=str(path)),
                                self.content_offset, container)
        return [container]


def setup(app):
    app.add_directive("benchmarks", BenchmarksDirective)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
