"""The notebook gate end to end, on a small project: nbval executes a notebook that trains and records a
result, the gate compares it with the committed one, and a changed training setting fails the run. Also the
portable part of it: a notebook and the ABM under torch's generic kernels (what another CPU computes)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parent.parent

TRAINING = '''import neuralcontrol as nc
from neuralcontrol import book
from neuralcontrol.book.sections import beverton_holt as bh

fit = bh.train_nnc(bh.Setup(config=bh.NNCConfig(epochs=200, lr={lr})), seed=0)
results = book.Results("beverton_holt")
results.record("beverton_holt.J1_nnc", -fit.best_loss)'''


def project(tmp_path: Path, lr: float) -> Path:
    """A book of one notebook, with the real gate (book/conftest.py) and the results committed at lr 1e-2."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "_toc.yml").write_text("root: book/demo\n")
    (tmp_path / "book").mkdir()
    shutil.copy(ROOT / "book" / "conftest.py", tmp_path / "book" / "conftest.py")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(TRAINING.format(lr=lr)),
                nbformat.v4.new_code_cell('print(f"{len(fit.history)} epochs")', metadata={"tags": ["nbval-check-output"]}),
                nbformat.v4.new_code_cell("path = results.save()")]
    nb.cells[1].outputs = [nbformat.v4.new_output("stream", name="stdout", text="200 epochs\n")]
    nb.cells[1].execution_count = 1
    nbformat.write(nb, tmp_path / "book" / "demo.ipynb")
    committed = {}
    exec(TRAINING.format(lr=1e-2).replace('book.Results("beverton_holt")',
                                          f'book.Results("beverton_holt", directory={str(tmp_path / "results")!r})'),
         committed)
    committed["results"].save()
    return tmp_path


def gate(folder: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-o", "addopts=", "--nbval-lax",
                           "--nbval-current-env", *args, "book/demo.ipynb"],
                          cwd=folder, capture_output=True, text=True, env={**os.environ, **(env or {})}, timeout=300)


def test_the_gate_passes_a_rerun_and_fails_another_learning_rate(tmp_path):
    folder = project(tmp_path / "same", lr=1e-2)
    run = gate(folder)
    assert run.returncode == 0, run.stdout[-3000:]
    report = json.loads((folder / "_build" / "gate" / "results" / "reproduction" / "beverton_holt.json").read_text())
    assert [r["key"] for r in report["rows"]] == ["beverton_holt.J1_nnc"] and report["rows"][0]["reproduced"]
    assert json.loads((folder / "results" / "beverton_holt.json").read_text())  # the committed file is untouched

    folder = project(tmp_path / "other", lr=1.2e-2)  # the same run with another learning rate
    run = gate(folder)
    assert run.returncode != 0
    assert "did not reproduce within its reproduction tolerance" in run.stdout
    assert "beverton_holt.J1_nnc: committed" in run.stdout


def test_strict_mode_compares_every_output_as_text(tmp_path):
    folder = project(tmp_path, lr=1e-2)
    nb = nbformat.read(folder / "book" / "demo.ipynb", as_version=4)
    nb.cells[1].metadata["tags"] = []
    nb.cells[1].outputs[0]["text"] = "201 epochs\n"  # a printed output that differs from the recorded one
    nbformat.write(nb, folder / "book" / "demo.ipynb")
    assert gate(folder).returncode == 0  # tolerant: the cell is not checked
    assert gate(folder, "--reproduction=strict").returncode != 0


def test_a_section_notebook_passes_the_gate_under_generic_kernels(tmp_path):
    # What another CPU computes, on the page that uses the public API alone: every checked output and every
    # assert hold under torch's generic (non-SIMD) kernels. Its figures go elsewhere than the gate's own run.
    env = {**os.environ, "ATEN_CPU_CAPABILITY": "default", "OMP_NUM_THREADS": "1",
           "NEURALCONTROL_FIGURES": str(tmp_path / "figures")}
    run = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-o", "addopts=", "--nbval-lax",
                          "--nbval-current-env", "book/own_system.ipynb"],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:]


ABM_RUN = """
import torch
import neuralcontrol as nc
abm = nc.PredatorPreyABM(60, initial_prey=220, initial_predators=110)
state = abm.init(2, seed=3)
counts = abm.run(state, 150)
print(counts.sum(0).tolist(), torch.cat([state.prey.sum(1), state.predators.sum(1)]).tolist())
"""


@pytest.mark.parametrize("capability", ["default", "avx2"])
def test_the_abm_is_exact_under_other_kernels(capability):
    # The ABM's positions and headings are exact integers, so its counts (and every animal) do not depend on
    # the CPU's vector kernels; with floating-point positions the generic kernels gave another realisation.
    def run(env):
        out = subprocess.run([sys.executable, "-c", ABM_RUN], capture_output=True, text=True, timeout=120,
                             env={**os.environ, "OMP_NUM_THREADS": "1", **env})
        assert out.returncode == 0, out.stderr
        return out.stdout

    assert run({"ATEN_CPU_CAPABILITY": capability}) == run({})
