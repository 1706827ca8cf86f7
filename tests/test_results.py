"""The registry of paper values, the status rule, and the results files the notebooks commit."""

import json
import sys
from collections import Counter
from pathlib import Path

import pytest

import neuralcontrol as nc
from neuralcontrol import book
from neuralcontrol.book.results import (EXACT, PAPER_VALUES, RECORD_FIELDS, STATUSES, WALL_TIME, Reproduction,
                                  ReproductionError, compare_records)

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT / "book" / "_ext"))
from run_notebooks import section_notebooks, toc_notebooks  # noqa: E402
from scorecard import is_timing, paper_order, result_anchor, robustness, scorecard_table, value_link  # noqa: E402  the book's scorecard


def test_status_rule():
    assert book.status_of(None, 1.0, None) == "no paper value"
    assert book.status_of(23.07, 23.071, 0.005) == "reproduced"
    assert book.status_of(23.07, 23.08, 0.005) == "differs"
    assert book.status_of(1.0, 1.0, None) == "differs"  # a paper value without a tolerance is never "reproduced"
    assert book.status_of(1.0, float("nan"), 1.0) == "differs"


def test_registry_entries_are_complete():
    for key, ref in PAPER_VALUES.items():
        section, _, name = key.partition(".")
        assert section and name, key
        assert ref.quantity and ref.where, key
        if ref.tolerance is not None:
            assert ref.tolerance >= 0 and ref.tolerance_reason, f"{key}: a tolerance needs its reason"


def test_results_records_and_validates(tmp_path):
    results = book.Results("demo", directory=tmp_path)
    rec = results.record("inventory.dual_dp", 23.0712)
    assert rec["status"] == "reproduced" and rec["paper"] == 23.07
    assert results.record("inventory.dual_cdi", 24.53)["status"] == "differs"
    path = results.save()
    assert path == tmp_path / "demo.json"
    assert [r["key"] for r in book.load_results(tmp_path)] == ["inventory.dual_dp", "inventory.dual_cdi"]
    with pytest.raises(ValueError, match="not in"):
        results.record("no.such_key", 1.0)
    with pytest.raises(ValueError, match="already recorded"):
        results.record("inventory.dual_dp", 1.0)


def test_default_directory_is_results_at_the_book_root(tmp_path, monkeypatch):
    (tmp_path / "_toc.yml").write_text("root: intro\n")
    (tmp_path / "book").mkdir()
    monkeypatch.chdir(tmp_path / "book")  # notebooks run in book/
    assert book.Results("demo").path == tmp_path / "results" / "demo.json"


def test_validate_record_catches_a_status_that_does_not_follow():
    rec = {"key": "k", "quantity": "q", "paper": 10.0, "value": 12.0, "tolerance": 1.0,
           "status": "reproduced", "where": "§1"}
    with pytest.raises(ValueError, match="does not follow"):
        book.validate_record(rec)
    with pytest.raises(ValueError, match="lacks"):
        book.validate_record({"key": "k"})


def committed_result_files():
    return sorted(RESULTS.glob("*.json"))


def test_committed_results_are_well_formed():
    files = committed_result_files()
    assert files, "no results files under results/"
    for path in files:
        records = json.loads(path.read_text())
        assert isinstance(records, list) and records, path
        for rec in records:
            assert set(RECORD_FIELDS) <= set(rec), (path, rec)
            assert rec["status"] in STATUSES
            assert rec["key"] in PAPER_VALUES, f"{path.name}: {rec['key']} not in the registry"
            assert rec["notebook"] == path.stem
            book.validate_record(rec)  # the status follows from paper, value and tolerance


def test_every_section_notebook_has_a_results_file():
    notebooks = section_notebooks()
    assert notebooks, "the table of contents lists no notebook"
    for nb in notebooks:
        assert (RESULTS / f"{nb.stem}.json").exists(), f"{nb.name} writes no results/{nb.stem}.json"


def recorded_keys(notebook: Path) -> list[str]:
    """The keys a notebook's code cells pass to ``record("...")``, in order (the scorecard extension finds the
    recording cell by the same pattern)."""
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    try:
        from scorecard import RECORD_CALL
    finally:
        sys.path.pop(0)
    cells = json.loads(notebook.read_text())["cells"]
    source = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    return RECORD_CALL.findall(source)


def test_results_files_match_what_their_notebooks_record():
    # A stale results file (a key the notebook no longer records, or one it records but the file lacks) would
    # put a row on the scorecard that no cell computed, or hide one that a cell did.
    for nb in toc_notebooks():
        path = RESULTS / f"{nb.stem}.json"
        keys = recorded_keys(nb)
        if not path.exists():
            assert not keys, f"{nb.name} records {keys} but results/{nb.stem}.json is missing"
            continue
        assert [r["key"] for r in json.loads(path.read_text())] == keys, nb.name


def test_the_scorecard_shows_every_record_in_the_papers_order_with_its_status_and_cell():
    records = book.load_results(RESULTS)
    lines, counts = scorecard_table(records)
    rows = [line for line in lines if line.startswith("| ") and "result-" in line]
    assert len(rows) == len(records)  # each once: the results, then the wall times
    timings = [r for r in records if is_timing(r)]
    results = sorted([r for r in records if not is_timing(r)], key=paper_order)
    assert timings and all(PAPER_VALUES[r["key"]].reproduction.compared is False for r in timings)
    for rec, row in zip(results + sorted(timings, key=paper_order), rows):
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[0] == rec["quantity"].replace("|", "\\|") and cells[3] == value_link(rec)
        assert f"<{result_anchor(rec['key'])}>`" in cells[3]
        if not is_timing(rec):
            assert cells[5].split(" [")[0] == rec["status"], (rec["key"], cells[5])
    sections = [paper_order(r) for r in results]
    assert sections == sorted(sections) and sections[0] < sections[-1]
    tally = Counter(r["status"] for r in results)  # wall times are not counted
    assert counts == {s: tally.get(s, 0) for s in STATUSES}
    with_paper = tally["reproduced"] + tally["differs"]
    assert lines[0].startswith(f"**{tally['reproduced']} of {with_paper} reproduced.**")
    notes = [line for line in lines if line[:1].isdigit() and ". " in line]
    assert len(notes) == sum(row.count(" [") for row in rows)  # every note marker has its note


def test_the_scorecard_counts_the_seeds_that_meet_each_trained_claim():
    from neuralcontrol.book.studies import STUDIES
    from neuralcontrol.book.views import within

    records = [r for r in book.load_results(RESULTS) if not is_timing(r)]
    seeds = robustness()
    assert set(seeds) == {key for study in STUDIES.values() for key in study.scorecard}
    lines, _ = scorecard_table(records, seeds)
    rows = {r["key"]: [c.strip() for c in line.strip("|").split(" | ")] for r in records
            for line in lines if f"<{result_anchor(r['key'])}>`" in line}
    for key, cells in rows.items():
        assert cells[6] == seeds.get(key, "—"), key
    k, n = within("mpc")
    assert rows["mpc.J10_nodec"][6] == f"{{ref}}`{k} of {n} <study-mpc>`"


def test_every_difference_on_the_scorecard_gives_its_reason():
    for rec in book.load_results(RESULTS):
        if rec["status"] == "differs":
            assert PAPER_VALUES[rec["key"]].why_differs or rec["note"], f"{rec['key']} differs without a reason"


def test_the_scorecard_refuses_a_status_it_does_not_know():
    rec = {"key": "inventory.dual_dp", "quantity": "q", "paper": 23.07, "value": 23.07, "tolerance": 0.005,
           "status": "close enough", "where": "§2.3.2", "notebook": "inventory"}
    with pytest.raises(ValueError, match="status must be one of"):
        scorecard_table([rec])


def test_the_scorecard_page_uses_the_directive():
    assert "```{scorecard}" in (ROOT / "book" / "scorecard.md").read_text()


# ----------------------------------------------------------------------------- reproduction tolerances
def test_every_registry_entry_has_a_reproduction_tolerance_with_its_reason():
    for key, ref in PAPER_VALUES.items():
        assert isinstance(ref.reproduction, Reproduction), key
        assert ref.reproduction.reason, key


def test_reproduction_tolerance_rule():
    rel = Reproduction(rel=1e-6, reason="r")
    assert rel.allows(1.0, 1.0 + 1e-7) and not rel.allows(1.0, 1.0 + 1e-5)
    assert Reproduction(abs=1e-3, reason="r").allows(0.0, 5e-4)
    assert EXACT.allows(4.0, 4.0) and not EXACT.allows(4.0, 4.0 + 1e-15)
    assert WALL_TIME.allows(1.0, 100.0)
    assert not rel.allows(1.0, float("nan")) and rel.allows(float("inf"), float("inf"))
    with pytest.raises(ValueError, match="rel"):
        Reproduction(rel=-1.0, reason="r")
    with pytest.raises(ValueError, match="reason"):
        Reproduction(rel=1e-6)


def records_with(values: dict) -> list[dict]:
    results = book.Results("demo", directory="/nonexistent")
    for key, value in values.items():
        results.record(key, value)
    return results.records


def test_compare_records_tolerant_and_strict():
    committed = records_with({"mpc.J10_optimal": 1.55, "kuramoto.time_agm": 15.9, "block_move.J4_nodec": 7.8e-7})
    rounding = records_with({"mpc.J10_optimal": 1.55 * (1 + 1e-15), "kuramoto.time_agm": 11.8,
                             "block_move.J4_nodec": 7.8e-7 * (1 + 5e-8)})
    rows = compare_records(committed, rounding)
    assert all(r["reproduced"] for r in rows)  # rounding and a wall time move nothing that counts
    strict = {r["key"]: r["reproduced"] for r in compare_records(committed, rounding, strict=True)}
    assert strict == {"mpc.J10_optimal": False, "kuramoto.time_agm": True, "block_move.J4_nodec": False}
    changed = records_with({"mpc.J10_optimal": 1.55, "kuramoto.time_agm": 1.0, "block_move.J4_nodec": 9e-7})
    bad = [r for r in compare_records(committed, changed) if not r["reproduced"]]
    assert [r["key"] for r in bad] == ["block_move.J4_nodec"] and "relative change" in bad[0]["problem"]


def test_compare_records_catches_a_missing_key_and_a_changed_status():
    committed = records_with({"mpc.J10_optimal": 1.55, "mpc.J10_nodec": 1.5583})
    fewer = records_with({"mpc.J10_optimal": 1.55})
    assert [r["problem"] for r in compare_records(committed, fewer) if not r["reproduced"]] == ["no longer recorded"]
    # 1.5583 + 1e-6 of it stays within reproduction tolerance, but a status change is a change of result
    inside = records_with({"mpc.J10_optimal": 1.55, "mpc.J10_nodec": 1.5583})
    inside[1]["status"] = "differs"
    assert not compare_records(committed, inside)[1]["reproduced"]


def test_saving_under_the_gate_compares_with_the_committed_results(tmp_path, monkeypatch):
    committed, gate = tmp_path / "committed", tmp_path / "gate"
    first = book.Results("mpc", directory=committed)
    first.record("mpc.J10_nodec", 1.5583617947239874)
    first.save()
    monkeypatch.setenv("NEURALCONTROL_COMPARE", str(committed))
    again = book.Results("mpc", directory=gate)
    again.record("mpc.J10_nodec", 1.5583617950503303)  # another CPU's training path: 2e-10
    again.save()
    report = json.loads((gate / "reproduction" / "mpc.json").read_text())
    assert report["rows"][0]["reproduced"] and not report["strict"]
    monkeypatch.setenv("NEURALCONTROL_STRICT", "1")
    with pytest.raises(ReproductionError, match="bit for bit"):
        again.save()
    monkeypatch.setenv("NEURALCONTROL_STRICT", "0")
    other = book.Results("mpc", directory=gate)
    other.record("mpc.J10_nodec", 1.5590)  # another learning rate
    with pytest.raises(ReproductionError, match="mpc.J10_nodec: committed 1.5583617947239874, now 1.559"):
        other.save()
    monkeypatch.setenv("NEURALCONTROL_COMPARE", str(gate))
    with pytest.raises(ValueError, match="points at the folder being written"):
        other.save()


def test_a_damaged_results_file_is_named(tmp_path):
    path = tmp_path / "mpc.json"
    path.write_text("[{")
    with pytest.raises(ValueError, match="mpc.json: not a results file"):
        book.results.read_records(path)
    path.write_text('{"key": 1}')
    with pytest.raises(ValueError, match="list of records"):
        book.results.read_records(path)


def test_a_results_table_shows_each_description_whole():
    results = book.Results("mpc")
    results.record("mpc.J10_mpc_slsqp", 1.9)
    quantity = PAPER_VALUES["mpc.J10_mpc_slsqp"].quantity
    assert len(quantity) > 50  # longer than pandas' default column width
    table = results.table()
    assert quantity in repr(table) and quantity in table._repr_html_()
