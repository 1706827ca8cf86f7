"""`python -m neuralcontrol reproduce SECTION`, the hidden Colab cell, and the launch configuration."""

import json
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
import yaml

from neuralcontrol.book import reproduce as rp
from neuralcontrol.book.results import ReproductionError

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import colab_setup  # noqa: E402
from run_notebooks import section_notebooks  # noqa: E402


def test_sections_are_the_section_notebooks_of_the_toc_in_order():
    assert list(rp.sections(ROOT).values()) == [p.stem for p in section_notebooks()]
    assert list(rp.sections(ROOT)) == ["2.1", "2.2", "2.3", "3.1", "3.2", "3.3", "4", "5"]
    assert rp.section_notebook("§3.3", ROOT) == rp.section_notebook("kuramoto", ROOT) == ROOT / "book" / "kuramoto.ipynb"


@pytest.mark.parametrize("bad", ["", "9.9", "intro", None])
def test_an_unknown_section_raises(bad):
    with pytest.raises(ValueError, match="section"):
        rp.section_notebook(bad, ROOT)


def test_run_cell_returns_the_last_expression():
    namespace = {}
    assert rp.run_cell("x = 2\nx * 21", namespace, "<t>") == 42
    assert rp.run_cell("y = x", namespace, "<t>") is None and namespace["y"] == 2


def demo_project(tmp_path):
    (tmp_path / "_toc.yml").write_text("root: book/intro\nparts:\n  - caption: Control (paper §4)\n"
                                       "    chapters:\n      - file: book/mpc\n")
    (tmp_path / "book").mkdir()
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("# demo"),
        nbformat.v4.new_code_cell("raise RuntimeError('the Colab cell must be skipped')",
                                  metadata={"tags": ["remove-cell", colab_setup.TAG]}),
        nbformat.v4.new_code_cell("import matplotlib.pyplot as plt\nimport neuralcontrol as nc\nfrom neuralcontrol import book\n"
                                  "results = book.Results('mpc')\nresults.record('mpc.J10_optimal', 1.55)"),
        nbformat.v4.new_code_cell("fig, ax = plt.subplots()\nax.plot([0, 1])\nnc.save_figure(fig, 'fig-demo')\n"
                                  "plt.show()\nprint('cwd', __import__('os').getcwd())"),
        nbformat.v4.new_code_cell("path = results.save()\nresults.records[0]['status']"),
    ]
    nbformat.write(nb, tmp_path / "book" / "mpc.ipynb")  # stands in for the §4 notebook


def test_reproduce_runs_the_notebook_code_and_redirects_figures_and_results(tmp_path, monkeypatch):
    demo_project(tmp_path)
    monkeypatch.chdir(tmp_path)
    out = rp.reproduce("4", tmp_path / "out", progress=False)
    assert (out / "figures" / "fig-demo.png").is_file() and (out / "figures" / "fig-demo.pdf").is_file()
    assert json.loads((out / "results" / "mpc.json").read_text())[0]["value"] == 1.55
    log = (out / "output.txt").read_text()
    assert f"cwd {tmp_path / 'book'}" in log and "reproduced" in log  # ran in book/, logged the last value
    assert not (tmp_path / "results").exists() and not (tmp_path / "book" / "figures").exists()


def test_the_command_line_lists_the_sections():
    run = subprocess.run([sys.executable, "-m", "neuralcontrol", "reproduce", "--list"],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0 and "§3.3" in run.stdout and "kuramoto" in run.stdout


def test_every_notebook_starts_with_the_current_colab_cell():
    for path in colab_setup.toc_notebooks():
        assert colab_setup.has_current_cell(nbformat.read(path, as_version=4)), path.name


def test_launch_buttons_and_requirements_for_binder_and_colab():
    config = yaml.safe_load((ROOT / "_config.yml").read_text())
    assert config["launch_buttons"]["binderhub_url"] == "https://mybinder.org"
    assert config["launch_buttons"]["colab_url"] == "https://colab.research.google.com"
    assert colab_setup.REPOSITORY == config["repository"]["url"] + ".git"
    # Binder and Colab install requirements.txt alone, so it must install the package too (so does `make setup`).
    lines = [l.strip() for l in (ROOT / "requirements.txt").read_text().splitlines()]
    assert "-e ." in lines
    binder = (ROOT / ".binder" / "requirements.txt").read_text().splitlines()
    assert "-r ../requirements.txt" in binder
    # ... with the CPU build of the same torch, from PyTorch's CPU index (PyPI's Linux wheel is the CUDA build)
    pinned = next(l for l in lines if l.startswith("torch=="))
    assert f"{pinned}+cpu" in binder and "--extra-index-url https://download.pytorch.org/whl/cpu" in binder
    assert '".binder/requirements.txt"' in colab_setup.SOURCE  # Colab's cell installs the same file


def test_reproduce_compares_with_the_committed_results(tmp_path, monkeypatch):
    demo_project(tmp_path)
    committed = nc_results(tmp_path / "results", 1.55)
    monkeypatch.chdir(tmp_path)
    out = rp.reproduce("4", tmp_path / "out", progress=False)  # the demo records 1.55: reproduced
    assert json.loads((out / "results" / "reproduction" / "mpc.json").read_text())["rows"][0]["reproduced"]
    nc_results(committed.parent, 1.56)  # a committed value the code no longer gives
    with pytest.raises(ReproductionError, match="mpc.J10_optimal"):
        rp.reproduce("4", tmp_path / "out2", progress=False)


def nc_results(directory, value):
    from neuralcontrol.book import Results

    results = Results("mpc", directory=directory)
    results.record("mpc.J10_optimal", value)
    return results.save()
