"""``python -m neuralcontrol reproduce SECTION``: run one section's computation outside Jupyter.

The computation of a section is its notebook's code, so this runs exactly that code, cell by cell, in one Python
namespace (no kernel), with a progress bar over the cells, from the notebook's folder (``book/``) as Jupyter
would. Figures and results go to ``--out`` (default ``_build/reproduce/<section>/``: ``figures/``,
``results/<section>.json``) through ``save_figure`` and ``Results``, so the committed ones are not touched; what
the cells print, and the value of each cell's last expression, goes to ``<out>/output.txt``. The results are
compared with the committed ``results/<section>.json`` as the notebook gate compares them, within each value's
reproduction tolerance: the run fails if one left it, and ``results/reproduction/<section>.json`` holds the
comparison. Matplotlib draws
off-screen. The Colab set-up cell is skipped. A cell that raises stops the run with its traceback and exit
status 1.

    python -m neuralcontrol reproduce 3.3          # or: reproduce kuramoto
    python -m neuralcontrol reproduce --list
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import io
import json
import os
import sys
import time
import traceback
from pathlib import Path

from ..plotting import FIGURES_ENV
from .results import COMPARE_ENV, PAPER_VALUES, RESULTS_ENV, STRICT_ENV, project_root

SKIP_TAG = "colab-setup"


def sections(root: Path) -> dict[str, str]:
    """Paper section -> notebook, in the book's order: the notebooks of the ``_toc.yml`` parts whose caption names
    a §, each numbered by where the paper reports its results (``PAPER_VALUES``, to two levels: §2.3.1 is 2.3)."""
    import yaml

    toc = yaml.safe_load((root / "_toc.yml").read_text())
    names = [Path(c["file"]).name for part in toc["parts"] if "§" in part.get("caption", "") for c in part["chapters"]]
    numbers = {}
    for key, value in PAPER_VALUES.items():
        number = ".".join(value.where.split(",")[0].split()[0].lstrip("§").split(".")[:2])
        numbers.setdefault(key.split(".")[0], number)
    missing = [name for name in names if name not in numbers]
    if missing:
        raise ValueError(f"_toc.yml: no recorded result says which paper section {missing} belong to")
    return {numbers[name]: name for name in names}


def section_notebook(section: str, root: Path) -> Path:
    """The notebook of ``section``: a paper section number (``"3.3"``, ``"§4"``) or a notebook name."""
    known = sections(root)
    choices = f"{sorted(known)} or {sorted(known.values())}"
    if not isinstance(section, str) or not section.strip():
        raise ValueError(f"section must be one of {choices}, got {section!r}")
    key = section.strip().lstrip("§")
    name = known.get(key, key)
    if name not in known.values():
        raise ValueError(f"section must be one of {choices}, got {section!r}")
    path = root / "book" / f"{name}.ipynb"
    if not path.is_file():
        raise ValueError(f"section {section!r}: no notebook {path} (run from a clone of the repository)")
    return path


def code_cells(notebook: Path) -> list[str]:
    """The sources of the notebook's code cells, the Colab set-up cell left out."""
    cells = json.loads(notebook.read_text())["cells"]
    return ["".join(c["source"]) for c in cells
            if c["cell_type"] == "code" and SKIP_TAG not in c.get("metadata", {}).get("tags", [])]


def run_cell(source: str, namespace: dict, filename: str) -> object:
    """Execute ``source`` in ``namespace``; return the value of a last bare expression (``None`` otherwise)."""
    tree = ast.parse(source, filename=filename)
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    exec(compile(tree, filename, "exec"), namespace)
    if last is not None:
        return eval(compile(ast.Expression(last.value), filename, "eval"), namespace)
    return None


def reproduce(section: str, out: str | os.PathLike | None = None, *, progress: bool = True) -> Path:
    """Run ``section``'s notebook code; return the output folder (figures/, results/, output.txt)."""
    root = project_root()
    notebook = section_notebook(section, root)
    out = Path(out) if out is not None else root / "_build" / "reproduce" / notebook.stem
    out = out.resolve()
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "results").mkdir(parents=True, exist_ok=True)
    cells = code_cells(notebook)

    import matplotlib

    matplotlib.use("Agg")  # off-screen; plt.show() is then a no-op
    import matplotlib.pyplot as plt
    import pandas as pd
    from tqdm import tqdm

    pd.set_option("display.width", 200)  # tables in output.txt as wide as they are, not folded at 80 columns
    pd.set_option("display.max_columns", None)

    saved = {k: os.environ.get(k) for k in (FIGURES_ENV, RESULTS_ENV, COMPARE_ENV, STRICT_ENV)}
    os.environ[FIGURES_ENV] = str(out / "figures")
    os.environ[RESULTS_ENV] = str(out / "results")
    if (root / "results").is_dir():  # a clone of the repository: compare with its committed results
        os.environ[COMPARE_ENV] = str(root / "results")
    os.environ[STRICT_ENV] = "0"
    cwd = os.getcwd()
    namespace: dict = {"__name__": "__main__"}
    start = time.perf_counter()
    try:
        os.chdir(notebook.parent)
        with open(out / "output.txt", "w") as log:
            bar = tqdm(cells, desc=f"reproduce {notebook.stem}", unit="cell", disable=not progress)
            for i, source in enumerate(bar, start=1):
                buffer = io.StringIO()
                try:
                    with contextlib.redirect_stdout(buffer), _quiet_show():
                        value = run_cell(source, namespace, f"<{notebook.stem} cell {i}>")
                finally:
                    log.write(f"--- cell {i}\n{buffer.getvalue()}")
                    plt.close("all")
                if value is not None:
                    log.write(f"{value}\n")
                log.flush()
            log.write(f"--- done in {time.perf_counter() - start:.1f} s\n")
    finally:
        os.chdir(cwd)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return out


@contextlib.contextmanager
def _quiet_show():
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*non-interactive.*")  # plt.show() under Agg
        yield


def find_study(name: str):
    """A study of the book (:data:`neuralcontrol.book.studies.STUDIES`) or ``package.module:attribute``, a
    :class:`neuralcontrol.Study` of a reader's own."""
    import importlib

    from .studies import STUDIES
    from ..studies import Study

    if ":" in name:
        module, _, attribute = name.partition(":")
        try:
            study = getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"study {name!r}: {error}") from None
        if not isinstance(study, Study):
            raise ValueError(f"study {name!r} is a {type(study).__name__}, not a Study")
        return study
    if name not in STUDIES:
        raise ValueError(f"study must be one of {sorted(STUDIES)}, 'all' or module:attribute, got {name!r}")
    return STUDIES[name]


def _chosen(name: str) -> list:
    from .studies import STUDIES

    return list(STUDIES.values()) if name == "all" else [find_study(name)]


def _guarded(action, interrupted: str):
    """``action()``, or the command's exit status where it fails: 2 on bad input, 130 when interrupted."""
    from ..studies import FailedSeeds

    try:
        return action()
    except FailedSeeds as error:  # the other seeds are stored
        print(f"error: {error}", file=sys.stderr)
        return 1
    except (ValueError, ConnectionError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(interrupted, file=sys.stderr)
        return 130


def study_main(args) -> int:
    from .studies import STUDIES
    from ..studies import run_study, stale_studies, study_table

    folder = Path(args.out) if args.out else project_root() / "results" / "studies"
    if args.list or args.name is None:
        table = study_table(STUDIES, folder)
        with __import__("pandas").option_context("display.width", 200, "display.max_columns", None):
            print(table[[c for c in ("result", "N", "median", "within", "records") if c in table]].to_string())
        return 0 if args.list else 2
    studies = _guarded(lambda: _chosen(args.name), "")
    if isinstance(studies, int):
        return studies

    def run_all():
        for study in studies:
            records = run_study(study, folder, seeds=args.seeds, scheduler=args.scheduler, workers=args.workers,
                                retry_failed=args.retry_failed, connect_timeout=args.connect_timeout)
            print(f"{study.name}: {len(records)} records in {folder / (study.name + '.jsonl')}")

    status = _guarded(run_all, "interrupted: the seeds finished so far are stored; rerun the command to resume")
    if isinstance(status, int):
        return status
    for name, why in stale_studies({s.name: s for s in studies}, folder).items():
        print(f"warning: study {name}: {why}", file=sys.stderr)
    return 0


def verify_main(args) -> int:
    from ..studies import verify_studies

    folder = Path(args.out) if args.out else project_root() / "results" / "studies"
    table = _guarded(lambda: verify_studies(_chosen(args.name), folder, k=args.seeds_per_study, force=args.force,
                                            rerun=not args.no_rerun, scheduler=args.scheduler, workers=args.workers,
                                            connect_timeout=args.connect_timeout),
                     "interrupted: the studies verified so far are re-stamped; rerun the command for the rest")
    if isinstance(table, int):
        return table
    with __import__("pandas").option_context("display.width", 200, "display.max_columns", None,
                                             "display.max_colwidth", 80):
        print(table.drop(columns="code_hash").to_string())
    return 0 if all(o in ("verified", "current") for o in table["outcome"]) or not args.no_rerun else 1


def _cluster_arguments(parser) -> None:
    parser.add_argument("--scheduler", help="a Dask scheduler's address (default: a LocalCluster, one worker per core)")
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--out", help="folder of the records (default: results/studies/)")
    parser.add_argument("--connect-timeout", type=float, default=30.0,
                        help="seconds to wait for --scheduler to answer (default 30)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m neuralcontrol", description="neuralcontrol's command line")
    commands = parser.add_subparsers(dest="command", required=True)
    study = commands.add_parser("study", help="run a seed study on Dask (resumes: stored seeds are skipped)")
    study.add_argument("name", nargs="?", help="a study of the book, 'all', or module:attribute (a Study of your own)")
    study.add_argument("--seeds", type=int, help="how many seeds, 0..N-1 (default: the study's own N)")
    _cluster_arguments(study)
    study.add_argument("--list", action="store_true", help="list the studies and their stored records, and exit")
    study.add_argument("--retry-failed", action="store_true",
                       help="run the seeds that failed before again (their failures are in NAME.failed.jsonl)")
    verify = commands.add_parser("verify", help="check stored study records against the current code by re-running a "
                                                 "few seeds per study; re-stamp them, or rerun a study that moved")
    verify.add_argument("name", nargs="?", default="all", help="a study of the book, 'all' (default) or module:attribute")
    verify.add_argument("--seeds-per-study", type=int, default=2, help="seeds re-run per study (default 2)")
    verify.add_argument("--force", action="store_true", help="verify studies whose records are current too")
    verify.add_argument("--no-rerun", action="store_true", help="report a study that does not reproduce; do not rerun it")
    _cluster_arguments(verify)
    run = commands.add_parser("reproduce", help="run one section's computation outside Jupyter")
    run.add_argument("section", nargs="?", help="a paper section (2.1, 2.2, 2.3, 3.1, 3.2, 3.3, 4, 5) or notebook name")
    run.add_argument("--out", help="output folder (default: _build/reproduce/<section>/)")
    run.add_argument("--list", action="store_true", help="list the sections and exit")
    args = parser.parse_args(argv)
    if args.command == "study":
        return study_main(args)
    if args.command == "verify":
        return verify_main(args)
    if args.list or args.section is None:
        for number, name in sections(project_root()).items():
            print(f"§{number:<4} {name}")
        return 0 if args.list else 2
    try:
        out = reproduce(args.section, args.out)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except Exception:  # a cell raised: show where, then fail
        traceback.print_exc()
        return 1
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    print(f"wrote {out}: {len(figures)} figures ({', '.join(figures)}), results/, output.txt")
    for report in sorted((out / "results" / "reproduction").glob("*.json")):
        rows = [r for r in json.loads(report.read_text())["rows"] if r["compared"]]
        largest = max((r["relative_change"] for r in rows), default=0.0)
        print(f"{report.stem}: all {len(rows)} compared results within their reproduction tolerance of the "
              f"committed ones (largest relative change {largest:.1e})")
    return 0
