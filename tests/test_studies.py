"""The seed-study engine (neuralcontrol.studies) on a tiny study: records, resume, damaged records, a lost
worker, an interrupted command, stale records. Dask runs for real here: a LocalCluster of worker processes."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from neuralcontrol.studies import RECORD_KEYS, DamagedRecords, Study, load_records, run_study, stale_studies, \
    verification_seeds, verify_studies, \
    study_table

import study_fixture
from study_fixture import SLOW, TINY

ROOT = Path(__file__).resolve().parents[1]


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_each_seed_is_one_record_with_its_provenance_that_pandas_reads(tmp_path):
    records = run_study(TINY, tmp_path, seeds=4, workers=2, progress=False)
    assert list(records["seed"]) == [0, 1, 2, 3]
    assert list(records["value"]) == [0.0, 0.5, 1.0, 1.5]  # the run's values, unchanged by the round trip
    raw = pd.read_json(tmp_path / "tiny.jsonl", lines=True)  # the format a reader loads directly
    assert sorted(raw["seed"]) == [0, 1, 2, 3]
    for record in _lines(tmp_path / "tiny.jsonl"):
        assert set(RECORD_KEYS) <= set(record)
        assert record["code_hash"] == TINY.code_hash
        assert record["versions"]["torch"] and record["versions"]["dask"] and record["cpu"]
        assert record["values"]["pair"] == [float(record["seed"]), 1.0]


def test_a_rerun_skips_the_stored_seeds_and_adds_the_missing_ones(tmp_path, capsys):
    run_study(TINY, tmp_path, seeds=3, workers=1, progress=False)
    first = {r["seed"]: r["finished"] for r in _lines(tmp_path / "tiny.jsonl")}
    records = run_study(TINY, tmp_path, seeds=5, workers=1, progress=True)
    assert "3 seed(s) stored, 2 to run" in capsys.readouterr().err
    lines = _lines(tmp_path / "tiny.jsonl")
    assert sorted(r["seed"] for r in lines) == [0, 1, 2, 3, 4]  # each once
    assert {r["seed"]: r["finished"] for r in lines if r["seed"] < 3} == first  # the stored ones untouched
    assert len(records) == 5


@pytest.mark.parametrize("damage, reason", [
    (lambda text: text[:-10], "incomplete line"),  # an interrupted write: no newline at the end
    (lambda text: text + "{not json\n", "not JSON"),
    (lambda text: text + text.splitlines()[0] + "\n", "already on line"),
    (lambda text: text.replace('"value": 0.5', '"value": NaN'), "not finite"),
    (lambda text: text + json.dumps({"study": "tiny", "seed": 9}) + "\n", "missing"),
])
def test_a_damaged_record_is_reported_never_averaged_and_its_seed_runs_again(tmp_path, damage, reason):
    run_study(TINY, tmp_path, seeds=3, workers=1, progress=False)
    path = tmp_path / "tiny.jsonl"
    path.write_text(damage(path.read_text()))
    with pytest.raises(DamagedRecords, match=reason) as error:
        load_records("tiny", tmp_path)
    assert str(path) in str(error.value) and error.value.lines
    records = run_study(TINY, tmp_path, seeds=3, workers=1, progress=False)
    assert list(records["seed"]) == [0, 1, 2] and list(records["value"]) == [0.0, 0.5, 1.0]
    assert (tmp_path / "tiny.rejected.jsonl").read_text().strip()  # what was set aside is kept, with its reason


def test_a_killed_worker_loses_no_record_and_duplicates_none(tmp_path):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(cluster)
    try:
        pids = list(client.run(os.getpid).values())

        def kill_one():  # mid-study: each worker is busy with a 1.5 s seed
            time.sleep(2.5)
            os.kill(pids[0], signal.SIGKILL)

        killer = threading.Thread(target=kill_one)
        killer.start()
        records = run_study(SLOW, tmp_path, seeds=8, client=client, progress=False)
        killer.join()
        assert pids[0] not in client.run(os.getpid).values()  # the worker was replaced: it did die
    finally:
        client.close()
        cluster.close()
    lines = _lines(tmp_path / "slow.jsonl")
    assert sorted(r["seed"] for r in lines) == list(range(8))
    assert list(records["value"]) == [0.5 * s for s in range(8)]


def test_an_interrupted_command_resumes_where_it_stopped(tmp_path):
    command = [sys.executable, "-m", "neuralcontrol", "study", "study_fixture:SLOW", "--seeds", "8", "--workers", "1",
               "--out", str(tmp_path)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])}
    path = tmp_path / "slow.jsonl"
    # Ctrl-C as a terminal delivers it: the default disposition, whatever the test process has (in full gate runs
    # a pytest worker had SIGINT ignored, and a child started with it ignored never sees it)
    process = subprocess.Popen(command, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and (not path.exists() or len(path.read_text().splitlines()) < 2):
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    stored = len(_lines(path))
    assert 2 <= stored < 8
    rerun = subprocess.run(command, env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{stored} seed(s) stored, {8 - stored} to run" in rerun.stderr
    assert sorted(r["seed"] for r in _lines(path)) == list(range(8))


def test_records_from_other_code_are_flagged_stale(tmp_path):
    run_study(TINY, tmp_path, seeds=2, workers=1, progress=False)
    assert stale_studies({"tiny": TINY}, tmp_path) == {}
    path = tmp_path / "tiny.jsonl"
    path.write_text(path.read_text().replace(TINY.code_hash, "0123456789abcdef", 1))
    assert "1 of 2 records" in stale_studies({"tiny": TINY}, tmp_path)["tiny"]
    table = study_table({"tiny": TINY}, tmp_path)
    assert bool(table.loc["tiny", "stale"]) and table.loc["tiny", "within"] == 2
    assert table.loc["tiny", "records"] == "1 of 2 from older code than the current"


def test_the_code_hash_ignores_docstrings_and_comments_but_not_code(tmp_path, monkeypatch):
    import neuralcontrol.studies as engine

    package = tmp_path / "pkg"
    package.mkdir()
    module = package / "m.py"
    monkeypatch.setattr(engine, "PACKAGE", package)
    module.write_text('"""Doc."""\nx = 1  # one\n')
    before = engine.code_hash(("m",))
    module.write_text('"""Another doc."""\n\n# a comment\nx = 1\n')
    assert engine.code_hash(("m",)) == before
    module.write_text('x = 2\n')
    assert engine.code_hash(("m",)) != before


def test_the_code_hash_follows_a_run_function_into_its_helpers_and_constants(tmp_path, monkeypatch):
    import importlib

    import neuralcontrol.studies as engine

    monkeypatch.syspath_prepend(str(tmp_path))

    def run_hash(source):
        (tmp_path / "study_module.py").write_text(source)
        sys.modules.pop("study_module", None)
        return engine.code_hash((), (importlib.import_module("study_module").run,))

    base = "N = 3\n\ndef helper(s):\n    return s * N\n\ndef run(seed):\n    return {'v': helper(seed)}\n"
    before = run_hash(base)
    assert run_hash(base.replace("def run(seed):", 'def run(seed):\n    """Doc."""')) == before
    assert run_hash(base.replace("N = 3", "N = 4")) != before  # a constant it reads
    assert run_hash(base.replace("s * N", "s + N")) != before  # a helper it calls
    assert run_hash(base + "\ndef unrelated():\n    return 1\n") == before  # what it does not use


def test_bad_input_is_refused_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="seeds"):
        run_study(TINY, tmp_path, seeds=0)
    with pytest.raises(ValueError, match="workers"):
        run_study(TINY, tmp_path, workers=0)
    with pytest.raises(ValueError, match="scheduler"):
        run_study(TINY, tmp_path, scheduler=" ")
    with pytest.raises(ValueError, match="study must be a Study"):
        run_study("tiny", tmp_path)
    with pytest.raises(ValueError, match="name"):
        Study("not a name", study_fixture.run_tiny, 2, ("studies",), "value", bool, "", "none")
    with pytest.raises(ValueError, match="depends"):
        Study("x", study_fixture.run_tiny, 2, ("no_such_module",), "value", bool, "", "none")
    assert not list(tmp_path.iterdir())


def _rehash(path: Path, new_hash: str) -> None:
    path.write_text("".join(json.dumps(dict(r, code_hash=new_hash), sort_keys=True) + "\n" for r in _lines(path)))


def test_verification_seeds_spread_over_the_stored_ones_and_skip_seed_0():
    assert verification_seeds(range(10), 2) == [3, 7]
    assert verification_seeds(range(20), 2) == [7, 13]
    assert verification_seeds(range(20), 3) == [5, 10, 15]
    assert verification_seeds([0, 1], 2) == [1] and verification_seeds([0], 2) == [0]
    with pytest.raises(ValueError, match="k must be"):
        verification_seeds(range(10), 0)


def test_records_that_reproduce_are_restamped_with_the_current_code(tmp_path):
    run_study(TINY, tmp_path, workers=1, progress=False)
    path = tmp_path / "tiny.jsonl"
    before = load_records("tiny", tmp_path)
    _rehash(path, "0123456789abcdef")  # records from "other code" whose values the current code reproduces
    assert "tiny" in stale_studies({"tiny": TINY}, tmp_path)
    table = verify_studies([TINY], tmp_path, k=2, workers=1, progress=False)
    assert table.loc["tiny", "outcome"] == "verified" and table.loc["tiny", "seeds re-run"] == "2 4"
    assert table.loc["tiny", "largest change"] == 0.0
    assert stale_studies({"tiny": TINY}, tmp_path) == {}
    after = load_records("tiny", tmp_path)
    values = ["value", "square", "pair", "wall_s", "commit", "seed"]
    pd.testing.assert_frame_equal(before[values], after[values])  # values and their provenance untouched
    stamps = [r["verified"] for r in _lines(path)]
    assert all(s["seeds"] == [2, 4] and s["code_hash"] == TINY.code_hash for s in stamps)
    assert (after["verified"] == stamps[0]["commit"]).all()
    # current records need no re-run
    assert verify_studies([TINY], tmp_path, workers=1, progress=False).loc["tiny", "outcome"] == "current"


def test_records_that_do_not_reproduce_are_set_aside_and_the_study_rerun(tmp_path):
    run_study(TINY, tmp_path, workers=1, progress=False)
    path = tmp_path / "tiny.jsonl"
    records = _lines(path)
    for r in records:
        r["code_hash"] = "0123456789abcdef"
        if r["seed"] == 4:
            r["values"]["square"] *= 1.01  # the code now computes another value for a re-run seed
    path.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
    kept = verify_studies([TINY], tmp_path, k=2, workers=1, progress=False, rerun=False)
    assert kept.loc["tiny", "outcome"].startswith("stale (square: stored 16.16")
    assert path.read_text() == "".join(json.dumps(r, sort_keys=True) + "\n" for r in records)  # left as it was
    table = verify_studies([TINY], tmp_path, k=2, workers=1, progress=False)
    assert table.loc["tiny", "outcome"].endswith("; rerun")
    assert (tmp_path / "tiny.superseded.jsonl").read_text().count("\n") == 6
    fresh = load_records("tiny", tmp_path)
    assert list(fresh["seed"]) == list(range(6)) and set(fresh["code_hash"]) == {TINY.code_hash}
    assert list(fresh["square"]) == [float(s * s) for s in range(6)]


def test_a_run_can_be_named_by_its_import_path_and_return_an_object_with_values():
    by_path = Study("tiny", "study_fixture:run_tiny", seeds=2, depends=("studies",), headline="value",
                    within=lambda v: True, claim="-", section="none")
    assert by_path.function is study_fixture.run_tiny and by_path.code_hash == TINY.code_hash
    assert by_path.values(3) == {"value": 1.5, "square": 9.0, "pair": [3.0, 1.0]}
    with pytest.raises(ValueError, match="cannot be imported"):
        Study("x", "study_fixture:no_such_function", seeds=2, depends=("studies",), headline="value",
              within=lambda v: True, claim="-", section="none").function
    with pytest.raises(ValueError, match="run must be a function"):
        Study("x", "no colon", seeds=2, depends=("studies",), headline="value", within=lambda v: True, claim="-",
              section="none")
