"""Execute the book's notebooks in place, in the table of contents' order, and time each one.

This is how the committed outputs are produced (``make notebooks``, and the first half of
``make book``): nbclient runs each notebook top to bottom in its own folder, writes the outputs back
without timestamps (``record_timing=False``), and a cell that raises stops the run with exit code 1.
Afterwards ``git diff book/`` shows whether this machine reproduced the committed outputs.

    python tools/run_notebooks.py                 # every notebook in _toc.yml
    python tools/run_notebooks.py book/foo.ipynb  # only these
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import nbformat
import yaml
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

ROOT = Path(__file__).resolve().parent.parent


def toc_notebooks() -> list[Path]:
    """The ``.ipynb`` files named in ``_toc.yml``, in reading order."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())

    def walk(node):
        if isinstance(node, dict):
            if "file" in node or "root" in node:
                yield node.get("file") or node.get("root")
            for value in node.values():
                if isinstance(value, (list, dict)):
                    yield from walk(value)
        elif isinstance(node, list):
            for item in node:
                yield from walk(item)

    paths = [ROOT / f"{name}.ipynb" for name in walk(toc)]
    return [p for p in dict.fromkeys(paths) if p.exists()]


def section_notebooks() -> list[Path]:
    """The notebooks of the paper's sections: those of the ``_toc.yml`` parts whose caption names a §."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    paths = [ROOT / f"{c['file']}.ipynb" for part in toc["parts"] if "§" in part["caption"] for c in part["chapters"]]
    return [p for p in paths if p.exists()]


def run(path: Path, timeout: int) -> float:
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", record_timing=False,
                            resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    nbformat.write(nb, path)
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, help="default: every notebook in _toc.yml")
    parser.add_argument("--timeout", type=int, default=1800, help="seconds per cell")
    args = parser.parse_args()
    notebooks = [p.resolve() for p in args.notebooks] or toc_notebooks()
    times: list[tuple[str, float]] = []
    for path in notebooks:
        name = path.relative_to(ROOT)
        print(f"executing {name} ...", flush=True)
        try:
            elapsed = run(path, args.timeout)
        except CellExecutionError as error:
            print(f"FAILED {name}:\n{error}", file=sys.stderr)
            return 1
        times.append((str(name), elapsed))
        print(f"executed  {name} in {elapsed:.1f} s", flush=True)
    total = sum(t for _, t in times)
    print("\n| notebook | seconds |\n| --- | ---: |")
    for name, elapsed in times:
        print(f"| `{name}` | {elapsed:.0f} |")
    print(f"| total | {total:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
