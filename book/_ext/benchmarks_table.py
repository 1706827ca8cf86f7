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
    if s >= 1000:  # 16,864 s, not 1.69e+04 s
        return f"{s:,.0f} s"
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns")):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s:.3g} s"


def _ratio(x: float) -> str:
    return f"{x:,.0f}×" if x >= 100 else f"{x:.3g}×"


def _time(s) -> str:
    return "—" if s is None else _seconds(s)


def _times(x) -> str:
    return "—" if x is None else _ratio(x)


def _goal(row: dict) -> str:
    if row.get("goal") is None:
        return ""
    return f"the book's target {row['goal']}: {'met' if row['met'] else '**not reached**'}"


def _note(row: dict) -> str:
    return "; ".join(filter(None, [_goal(row), row["note"]]))


def table_lines(summary: dict) -> list[str]:
    """Two tables: the rows against a tool a section names (with the plain solution where there is one for the
    same work), then the rows against a plain numpy/scipy solution alone; then the runs and the profiles."""
    tools = [r for r in summary["rows"] if r["anchor_s"] is not None]
    plain = [r for r in summary["rows"] if r["anchor_s"] is None]
    lines = [
        "| § | task | anchor | anchor | plain | ours | anchor / ours | goal; note |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in tools:
        extra = "" if r.get("plain_speedup") is None else f"plain / ours {_ratio(r['plain_speedup'])}"
        lines.append(f"| {r['section']} | {r['task']} | {r['anchor']} | {_time(r['anchor_s'])} | "
                     f"{_time(r.get('plain_s'))} | {_seconds(r['ours_s'])} | {_times(r['speedup'])} | "
                     f"{'; '.join(filter(None, [_note(r), extra]))} |")
    if plain:
        lines += ["", "Against the plain numpy/scipy solutions of `benchmarks/plain/anchors.py`:", "",
                  "| § | task | plain | ours | plain / ours | goal; note |",
                  "| --- | --- | ---: | ---: | ---: | --- |"]
        lines += [f"| {r['section']} | {r['task']} | {_time(r['plain_s'])} | {_seconds(r['ours_s'])} | "
                  f"{_times(r['plain_speedup'])} | {_note(r)} |" for r in plain]
    runs: dict[str, list[str]] = {}  # each run (date, cores, versions) and the sections it measured
    for r in summary["rows"]:
        load = " (machine loaded)" if r.get("load_warning") else ""
        sections = runs.setdefault(f"{r['date']}, {r['cores']} cores, {r['versions']}{load}", [])
        if r["section"] not in sections:
            sections.append(r["section"])
    lines += ["", "Measured (each benchmark in one run, all sides of a row in the same run, one thread each):", ""]
    lines += [f"- {', '.join(sections)}: {run}" for run, sections in runs.items()]
    missed = [r for r in summary["rows"] if r.get("met") is False]
    if missed:
        lines += ["", "Where the time goes in each row that misses its goal (measured in the same run; share of the "
                      "library's time):", ""]
        for r in missed:
            shares = ", ".join(f"`{p['op']}` {100 * p['share']:.0f} %" for p in r.get("profile", [])) or "no profile recorded"
            lines.append(f"- {r['section']} {r['task']}: {shares}")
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
