"""Execute the book's notebooks in place, two at a time, longest first, and time each one.

This is how the committed outputs are produced (``make notebooks``, and the first half of
``make book``): nbclient runs each notebook top to bottom in its own folder and its own kernel, writes the
outputs back without timestamps (``record_timing=False``), and a cell that raises fails the run (exit code
1, after the notebooks already running have finished). Afterwards ``git diff book/`` shows whether this
machine reproduced the committed outputs: on another CPU, trained numbers move in their last digits, within
the reproduction tolerances that ``make test`` checks.

Notebooks start longest first by their last recorded time (``book/execution_times.json``, rewritten after
every run of the whole book), so that the workers finish together. Each kernel gets one torch thread unless
``OMP_NUM_THREADS`` says otherwise.

    python tools/run_notebooks.py                 # every notebook in _toc.yml
    python tools/run_notebooks.py book/foo.ipynb  # only these
    python tools/run_notebooks.py --jobs 1        # one at a time
"""

from __future__ import annotations

import argparse
import asyncio
import datetime
import json
import os
import sys
import time
from pathlib import Path

import nbformat
import yaml
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

ROOT = Path(__file__).resolve().parent.parent
TIMES = ROOT / "book" / "execution_times.json"
sys.path.insert(0, str(ROOT / "benchmarks"))
from machine import cpu_model  # noqa: E402  (one definition, shared with the benchmarks' records)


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


def recorded_seconds() -> dict[str, float]:
    if not TIMES.is_file():
        return {}
    return {name: float(s) for name, s in json.loads(TIMES.read_text())["seconds"].items()}


def longest_first(paths: list[Path]) -> list[Path]:
    seconds = recorded_seconds()
    return sorted(paths, key=lambda p: -seconds.get(p.stem, 0.0))


async def execute(path: Path, timeout: int, slots: asyncio.Semaphore) -> float:
    async with slots:
        name = path.relative_to(ROOT)
        print(f"executing {name} ...", flush=True)
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3", record_timing=False,
                                resources={"metadata": {"path": str(path.parent)}})
        start = time.perf_counter()
        await client.async_execute()
        elapsed = time.perf_counter() - start
        nbformat.write(nb, path)
        print(f"executed  {name} in {elapsed:.1f} s", flush=True)
        return elapsed


async def execute_all(paths: list[Path], jobs: int, timeout: int) -> list[float | BaseException]:
    slots = asyncio.Semaphore(jobs)  # FIFO: the notebooks start in the order given
    tasks = [asyncio.create_task(execute(p, timeout, slots)) for p in paths]
    return await asyncio.gather(*tasks, return_exceptions=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, help="default: every notebook in _toc.yml")
    parser.add_argument("--jobs", type=int, default=2, help="notebooks executed at once (default 2)")
    parser.add_argument("--timeout", type=int, default=1800, help="seconds per cell")
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error(f"--jobs must be a positive integer, got {args.jobs}")
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # the kernels inherit it: one torch thread each
    every = not args.notebooks
    notebooks = longest_first([p.resolve() for p in args.notebooks] or toc_notebooks())
    start = time.perf_counter()
    outcomes = asyncio.run(execute_all(notebooks, args.jobs, args.timeout))
    wall = time.perf_counter() - start
    failed = [(p, o) for p, o in zip(notebooks, outcomes) if isinstance(o, BaseException)]
    for path, error in failed:
        detail = str(error) if isinstance(error, CellExecutionError) else repr(error)
        print(f"FAILED {path.relative_to(ROOT)}:\n{detail}", file=sys.stderr)
    if failed:
        return 1
    times = dict(zip([p.stem for p in notebooks], outcomes))
    order = [p.stem for p in toc_notebooks() if p.stem in times]
    print(f"\n{len(times)} notebooks, {args.jobs} at a time, {os.environ['OMP_NUM_THREADS']} thread(s) each, "
          f"on {cpu_model()}: {wall:.0f} s wall, {sum(times.values()):.0f} s in all\n")
    print("| notebook | seconds |\n| --- | ---: |")
    for name in order:
        print(f"| `book/{name}.ipynb` | {times[name]:.0f} |")
    print(f"| total (wall, {args.jobs} at a time) | {sum(times.values()):.0f} ({wall:.0f}) |")
    if every:
        TIMES.write_text(json.dumps({
            "cpu": cpu_model(), "jobs": args.jobs, "threads": os.environ["OMP_NUM_THREADS"],
            "date": datetime.date.today().isoformat(), "wall": round(wall, 1),
            "seconds": {name: round(times[name], 1) for name in order}}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
