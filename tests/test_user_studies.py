"""A reader's own seed study: records that cannot mix code, a failing seed that does not abort the others, a
cluster that lacks the reader's module, an unreachable scheduler, and a study without the book's fields."""

import importlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import neuralcontrol.studies as engine
from neuralcontrol.studies import FailedSeeds, Study, UnverifiableInput, compute_record, load_failures, \
    load_records, run_study, study_table

import study_fixture

ROOT = Path(__file__).resolve().parents[1]

# A reader's module (the study's run function) and a helper module it imports: each kind of object a run reaches.
HELPER = "def offset():\n    return 0.25\n"
MODULE = '''
import dataclasses

import numpy as np
import torch

import neuralcontrol as nc
import user_helper

A = np.array([[0.0, 1.0], [-1.0, -0.5]])
GAIN = torch.tensor([1.0, 2.0])
N = 3
SHIFT = 0.0
SYSTEM = nc.SingleSourcing(5.0, 495.0, 3)


@dataclasses.dataclass(frozen=True)
class Settings:
    epochs: int = 10


SETTINGS = Settings()


class Linear:
    def __init__(self, a):
        self.a = a

    def f(self, x):
        return self.a @ x + SHIFT


def run(seed, scale=1.0):
    value = float(np.sum(Linear(A).f(np.ones(2)))) * scale + float(GAIN.sum()) + N + SETTINGS.epochs
    return {"J": value + user_helper.offset() + SYSTEM.l + seed}
'''

# (what changes, the text replaced, its replacement); each must change the code hash
PLANTS = [
    ("a numpy constant", "[-1.0, -0.5]", "[-1.0, -0.6]"),
    ("a tensor constant", "torch.tensor([1.0, 2.0])", "torch.tensor([1.0, 2.5])"),
    ("an integer constant", "N = 3", "N = 4"),
    ("a method of the reader's class", "return self.a @ x", "return 2 * self.a @ x"),
    ("a constant only a method reads", "SHIFT = 0.0", "SHIFT = 0.5"),
    ("a dataclass's default", "epochs: int = 10", "epochs: int = 11"),
    ("a library object's state", "nc.SingleSourcing(5.0, 495.0, 3)", "nc.SingleSourcing(5.0, 495.0, 4)"),
    ("a default argument", "scale=1.0", "scale=2.0"),
]


def _study(folder: Path, module: str = MODULE, helper: str = HELPER, name: str = "user_module") -> Study:
    (folder / f"{name}.py").write_text(module)
    (folder / "user_helper.py").write_text(helper)
    for stale in (name, "user_helper"):
        sys.modules.pop(stale, None)
    importlib.invalidate_caches()
    return Study("mine", importlib.import_module(name).run, seeds=4)


def _store(study: Study, folder: Path, seeds) -> None:
    for seed in seeds:  # what run_study appends, computed here: the refusal comes before any Dask work
        engine._append(folder / f"{study.name}.jsonl", compute_record(study, seed))


def _readers_study(tmp_path: Path, monkeypatch, other: str) -> tuple[Study, Path, Path]:
    """The reader's study, its code in ``tmp_path/code`` (importable here), and a second folder ``other``."""
    code, second = tmp_path / "code", tmp_path / other
    for folder in (code, second):
        folder.mkdir()
    monkeypatch.syspath_prepend(str(code))
    return _study(code), code, second


def test_a_study_refuses_to_resume_after_any_change_of_what_its_run_reaches(tmp_path, monkeypatch):
    study, code, records = _readers_study(tmp_path, monkeypatch, "records")
    original = study.code_hash  # now: a function's source is read from its file when hashed
    _store(study, records, [0, 1])
    assert load_records("mine", records)["J"].tolist() == [18.75, 19.75]  # -0.5 + 3 + 3 + 10 + 0.25 + 3 + seed
    unchanged = _study(code, MODULE + "\n\ndef unrelated():\n    return 1\n")
    assert unchanged.code_hash == original  # what the run does not reach does not count
    plants = PLANTS + [("the imported helper module", None, None)]
    for what, old, new in plants:
        assert old is None or old in MODULE, what
        changed = _study(code, MODULE.replace(old, new)) if old else _study(code, helper=HELPER.replace("0.25", "0.5"))
        assert changed.code_hash != original, what
        with pytest.raises(ValueError, match="2 of 2 stored records .* come from other code"):
            run_study(changed, records, seeds=3, progress=False)
    assert sorted(load_records("mine", records)["seed"]) == [0, 1]  # nothing was appended


def test_an_object_whose_state_the_hash_cannot_see_is_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    module = MODULE.replace("N = 3", "N = 3\nRNG = np.random.default_rng(0)").replace(
        "return {\"J\"", "value += RNG.random()\n    return {\"J\"")
    study = _study(tmp_path, module)
    with pytest.raises(UnverifiableInput, match="user_module.RNG .*Generator"):
        run_study(study, tmp_path / "records", progress=False)
    assert not (tmp_path / "records").exists()


def test_a_failing_seed_is_recorded_the_others_carry_on_and_it_reruns_only_when_asked(tmp_path, monkeypatch):
    flag = tmp_path / "fail"
    flag.write_text("")
    monkeypatch.setenv("STUDY_FIXTURE_FAIL", str(flag))  # the workers inherit it: seed 2 raises while it exists
    with pytest.raises(FailedSeeds, match=r"seed 2: RuntimeError: seed 2 diverged") as failure:
        run_study(study_fixture.FAILING, tmp_path, workers=1, progress=False)
    assert failure.value.failures == {2: "RuntimeError: seed 2 diverged"}
    assert load_records("failing", tmp_path)["seed"].tolist() == [0, 1, 3]  # the others ran and are stored
    record = load_failures("failing", tmp_path)[2]
    assert record["failed"]["error"] == "RuntimeError" and "run_failing" in record["failed"]["traceback"]
    start = time.perf_counter()
    with pytest.raises(FailedSeeds, match="seed 2"):  # not retried unless asked, and nothing else to run
        run_study(study_fixture.FAILING, tmp_path, workers=1, progress=False)
    assert time.perf_counter() - start < 5  # no cluster was started for it
    flag.unlink()  # the cause is fixed
    records = run_study(study_fixture.FAILING, tmp_path, workers=1, progress=False, retry_failed=True)
    assert records["seed"].tolist() == [0, 1, 2, 3] and records["value"].tolist() == [0.0, 0.5, 1.0, 1.5]
    assert load_failures("failing", tmp_path) == {}


def test_the_command_reports_a_failed_seed_in_a_line_and_exits_non_zero(tmp_path):
    flag = tmp_path / "fail"
    flag.write_text("")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tests"), STUDY_FIXTURE_FAIL=str(flag))
    result = subprocess.run([sys.executable, "-m", "neuralcontrol", "study", "study_fixture:FAILING", "--workers",
                             "1", "--out", str(tmp_path)], env=env, cwd=ROOT, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 1, result.stderr
    assert "1 seed(s) failed (seed 2: RuntimeError: seed 2 diverged)" in result.stderr
    assert "Traceback" not in result.stderr  # the traceback is in the failure record, not on the screen
    assert len(load_records("failing", tmp_path)) == 3


def test_an_unreachable_scheduler_is_named_with_its_timeout(tmp_path):
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=r"no Dask scheduler answered at tcp://127.0.0.1:9 within 1 s"):
        run_study(study_fixture.TINY, tmp_path, scheduler="tcp://127.0.0.1:9", connect_timeout=1, progress=False)
    assert time.perf_counter() - start < 20
    with pytest.raises(ValueError, match="connect_timeout"):
        run_study(study_fixture.TINY, tmp_path, scheduler="tcp://127.0.0.1:9", connect_timeout=0)


def test_an_external_cluster_gets_the_readers_module_it_lacks(tmp_path, monkeypatch):
    study, code, elsewhere = _readers_study(tmp_path, monkeypatch, "cluster")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the cluster cannot import the module
    dask = str(Path(sys.executable).with_name("dask"))
    address_file = tmp_path / "scheduler.json"
    processes = [subprocess.Popen([dask, "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file",
                                   str(address_file)], cwd=elsewhere, env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)]
    try:
        for _ in range(600):
            if address_file.exists() and address_file.read_text().strip():
                break
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        processes.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard"],
                                          cwd=elsewhere, env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        from distributed import Client

        def _missing(names):  # defined here, so it travels to the cluster by value
            import importlib.util

            return [name for name in names if importlib.util.find_spec(name) is None]

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=120)
            assert "user_module" in client.run(_missing, ["user_module", "user_helper"]).popitem()[1]
        records = run_study(study, tmp_path / "records", seeds=2, scheduler=address, progress=False)
    finally:
        for process in reversed(processes):
            process.terminate()
            process.wait(timeout=30)
    assert records["J"].tolist() == [18.75, 19.75]


def test_a_readers_study_needs_no_book_fields_and_records_its_device(tmp_path, monkeypatch):
    study = Study("plain", study_fixture.run_tiny, seeds=2)
    assert study.depends is None and study.code_hash == engine.code_hash(engine.LIBRARY, (study_fixture.run_tiny,))
    records = run_study(study, tmp_path, workers=1, progress=False)
    assert records["device"].tolist() == ["cpu", "cpu"]
    row = study_table({"plain": study}, tmp_path).loc["plain"]
    assert row["N"] == 2 and "median" not in row.index and "within" not in row.index
    with pytest.raises(ValueError, match="depends must be a tuple"):
        Study("plain", study_fixture.run_tiny, seeds=2, depends="training")
    with pytest.raises(ValueError, match="within must be a function"):
        Study("plain", study_fixture.run_tiny, seeds=2, within=0.01)

    import torch

    # an accelerator the run allocated memory on is named (the GPU calls stand in for one here)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    monkeypatch.setattr(torch.cuda, "reset_peak_memory_stats", lambda index: None)
    monkeypatch.setattr(torch.cuda, "max_memory_allocated", lambda index: 1024 * (index == 1))
    monkeypatch.setattr(torch.cuda, "get_device_name", lambda index: f"GPU {index}")
    used = []
    with engine._watched_devices(used):
        pass
    assert used == ["cuda:1 (GPU 1)"]
