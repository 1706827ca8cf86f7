#!/usr/bin/env python3
"""One line per notebook of a notebook-gate run: its cells, whether they passed, and how far its recorded
results moved from the committed ones.

    python -m pytest ... --junitxml=_build/gate/junit.xml   # the gate run (make test writes none by itself)
    python tools/gate_summary.py _build/gate/junit.xml _build/gate/results/reproduction

The largest relative change is over the values the gate compares (wall times are not compared); 0 means
every value came out bit for bit.
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path


def cell_outcomes(junit: Path) -> dict[str, list[bool]]:
    """notebook -> for each cell, whether it passed (from pytest's JUnit XML)."""
    outcomes: dict[str, list[bool]] = defaultdict(list)
    for case in ET.parse(junit).getroot().iter("testcase"):
        name = case.get("classname", "") + "::" + case.get("name", "")
        if ".ipynb" not in name:
            continue
        notebook = Path(name.split(".ipynb")[0].replace(".", "/")).name
        outcomes[notebook].append(case.find("failure") is None and case.find("error") is None)
    return dict(outcomes)


def largest_changes(reports: Path) -> dict[str, tuple[int, float, int]]:
    """notebook -> (compared values, largest relative change, values that did not reproduce)."""
    out = {}
    for path in sorted(reports.glob("*.json")):
        rows = [r for r in json.loads(path.read_text())["rows"] if r["compared"]]
        changes = [r["relative_change"] for r in rows if r["relative_change"] is not None]
        out[path.stem] = (len(rows), max(changes, default=0.0), sum(not r["reproduced"] for r in rows))
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    cells, changes = cell_outcomes(Path(argv[0])), largest_changes(Path(argv[1]))
    print("| notebook | cells passed | values compared | largest relative change | result |")
    print("| --- | ---: | ---: | ---: | --- |")
    ok = True
    for notebook in sorted(cells):
        passed = cells[notebook]
        n, largest, failed = changes.get(notebook, (0, 0.0, 0))
        good = all(passed) and not failed
        ok &= good
        change = "—" if not n else ("0" if largest == 0 else f"{largest:.1e}")
        print(f"| {notebook} | {sum(passed)} / {len(passed)} | {n} | {change} | {'passed' if good else 'FAILED'} |")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
