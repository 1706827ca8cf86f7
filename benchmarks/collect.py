"""Gather the benchmarks' results into ``benchmarks/summary.json``, the file the book's performance page reads.

``make bench`` runs every benchmark (each writes its own ``results.json`` with its date, machine and versions)
and then this script, which keeps one headline row per comparison: what was timed, this library's time, the
anchor's, and anchor / ours. The book never reruns a benchmark: it shows this file as it stands.

    .venv/bin/python benchmarks/collect.py
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from machine import cpu_model  # noqa: E402


def _load(name: str) -> dict | None:
    path = HERE / name / "results.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _row(section, task, anchor, ours_s, anchor_s, run, note=""):
    return {"section": section, "task": task, "anchor": anchor, "ours_s": ours_s, "anchor_s": anchor_s,
            "speedup": anchor_s / ours_s, "date": run["date"], "cores": run["cores"], "versions": run["versions"],
            "load_warning": run.get("load_warning", False), "note": note}


def inventory_rows(data: dict) -> list[dict]:
    env = data["environments"]
    run = {"date": data["date"][:16].replace("T", " ") + " UTC", "cores": data["machine"]["cpu_count"],
           "versions": f"neuralcontrol {env['neuralcontrol']['version']}, torch {env['neuralcontrol']['torch']}, "
                       f"idinn {env['idinn']['version']}", "load_warning": bool(data.get("load_warning"))}
    ours, idinn = data["neuralcontrol"], data["idinn"]
    return [
        _row("§2.3", "dual-sourcing dynamic program, to convergence", "idinn 0.2 DynamicProgrammingController",
             ours["dp"]["wall_s_median"], idinn["dp"]["fit_wall_s"], run, "numba compile excluded"),
        _row("§2.3", "CDI grid search, idinn's 729 points, 1000 periods", "idinn 0.2 CappedDualIndexController",
             ours["cdi"]["crn_search_idinn_grid"]["wall_s_median"], idinn["cdi"][0]["fit_wall_s"], run,
             "ours: 16 common paths per point; idinn: one"),
        _row("§2.3", "single-sourcing NNC training, per epoch (batch 128, 50 periods)",
             "idinn 0.2 SingleSourcingNeuralController", ours["single_nnc"]["s_per_epoch"],
             idinn["single_nnc"]["s_per_epoch"], run),
        _row("§2.3", "dual-sourcing NNC training, per epoch (batch 500, 1000 periods)",
             "idinn 0.2 DualSourcingNeuralController", ours["dual_nnc"]["s_per_epoch"],
             idinn["dual_nnc"]["s_per_epoch"], run),
    ]


def predator_prey_rows(data: dict) -> list[dict]:
    run = {"date": data["date"], "cores": data["cpu_count"],
           "versions": f"neuralcontrol {data['ours']['version']}, torch {data['ours']['torch']}, "
                       f"mesa {data['mesa']['mesa_version']}", "load_warning": data["load_average_1min_at_end"] > data["cpu_count"]}
    per_step_ours = 1 / data["ours"]["single"]["agent_steps_per_s"]
    per_step_mesa = 1 / data["mesa"]["agent_steps_per_s"]
    return [_row("§2.2", "ABM, one replica, 255 × 255 grid: time per agent-step", "Mesa 3.3 wolf–sheep",
                 per_step_ours, per_step_mesa, run, "Mesa's rules differ in detail (see the section)")]


def kuramoto_rows(data: dict) -> list[dict]:
    run = {"date": data["date"], "cores": data["cpu_count"],
           "versions": f"neuralcontrol {data['neuralcontrol']}, torch {data['torch']}",
           "load_warning": data["load_average_1min_at_end"] > data["cpu_count"]}
    wall = {(r["n"], r["method"], r["set-up"]): r["wall (s)"] for r in data["rows"]}
    rows = []
    for n in sorted({r["n"] for r in data["rows"]}):
        rows.append(_row("§3.3", f"one control to r(T) = 0.9999, n = {n}", "AGM, the reference code's set-up",
                         wall[(n, "NODEC", "dopri5")], wall[(n, "AGM", "reference")], run,
                         "NODEC with dopri5; paper: 72× at n = 2500"))
        rows.append(_row("§3.3", f"the same, both fixed-step RK4, n = {n}", "AGM, fixed-step RK4",
                         wall[(n, "NODEC", "rk4")], wall[(n, "AGM", "rk4")], run, "same steps for both"))
    return rows


def collect() -> dict:
    rows = []
    for name, rows_of in (("predator_prey", predator_prey_rows), ("inventory", inventory_rows),
                          ("kuramoto", kuramoto_rows)):
        data = _load(name)
        if data is not None:
            rows += rows_of(data)
    return {
        "collected": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "collected_on": {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version()},
        "rows": rows,
    }


if __name__ == "__main__":
    summary = collect()
    (HERE / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"wrote {HERE / 'summary.json'}: {len(summary['rows'])} rows")
