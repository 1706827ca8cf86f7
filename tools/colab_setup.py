"""The hidden first code cell of every notebook: on Google Colab, fetch the repository and install it.

Colab opens a notebook on its own, without the repository's data, results folder or package. This cell (tagged
``remove-cell``, so the book does not show it; it does nothing anywhere but Colab) clones the repository,
installs ``.binder/requirements.txt`` (``requirements.txt`` with the CPU build of the pinned torch; it installs the
package too) and continues in ``book/`` as the notebook expects.
The editable install is not on ``sys.path`` until the runtime restarts, so the cell adds ``src/`` itself.

    python tools/colab_setup.py             # insert or refresh the cell in every notebook of _toc.yml
    python tools/colab_setup.py --check     # exit 1 if a notebook lacks the current cell
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_notebooks import toc_notebooks  # noqa: E402

REPOSITORY = "https://github.com/neuralcontrol/neuralcontrol.git"  # as _config.yml's repository.url
TAG = "colab-setup"
SOURCE = f'''\
# On Google Colab only: fetch the repository and install it (CPU torch), then run from its book/ folder.
import os, subprocess, sys
if "google.colab" in sys.modules and not os.path.isdir("/content/neuralcontrol"):
    subprocess.run(["git", "clone", "--depth=1", "{REPOSITORY}", "/content/neuralcontrol"], check=True)
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "-r", ".binder/requirements.txt"],
                   cwd="/content/neuralcontrol", check=True)
if "google.colab" in sys.modules:
    sys.path.insert(0, "/content/neuralcontrol/src")
    os.chdir("/content/neuralcontrol/book")'''


def has_current_cell(nb) -> bool:
    code = [c for c in nb.cells if c.cell_type == "code"]
    return bool(code) and code[0].source == SOURCE and TAG in code[0].metadata.get("tags", [])


def ensure_cell(nb) -> bool:
    """Insert (or refresh) the cell before the first code cell; True when the notebook changed."""
    if has_current_cell(nb):
        return False
    nb.cells = [c for c in nb.cells if TAG not in c.metadata.get("tags", [])]
    cell = nbformat.v4.new_code_cell(SOURCE, metadata={"tags": ["remove-cell", TAG]})
    first_code = next((i for i, c in enumerate(nb.cells) if c.cell_type == "code"), len(nb.cells))
    nb.cells.insert(first_code, cell)
    return True


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    stale = []
    for path in toc_notebooks():
        nb = nbformat.read(path, as_version=4)
        if args.check:
            if not has_current_cell(nb):
                stale.append(path.name)
        elif ensure_cell(nb):
            nbformat.write(nb, path)
            print(f"updated {path.name}")
    if stale:
        print("no current Colab cell in: " + ", ".join(stale))
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
