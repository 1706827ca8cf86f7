"""Gather the benchmarks' results into ``benchmarks/summary.json``, the file the book's performance page reads.

``make bench`` runs every benchmark (each writes its own ``results.json`` with its date, machine and versions)
and then this script, which keeps one headline row per comparison: what was timed, this library's time, the
anchor tool's where there is one, the plain numpy/scipy solution's where there is one (``benchmarks/plain``),
the ratios, and the row's goal with whether it is met. The book never reruns a benchmark: it shows this file as
it stands.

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


def _row(section, task, anchor, ours_s, anchor_s, run, note="", *, plain_s=None):
    """One row without a goal (:func:`_goal_row` adds one). ``anchor_s`` / ``plain_s``: None where the row has no
    such side."""
    return {"section": section, "task": task, "anchor": anchor, "ours_s": ours_s, "anchor_s": anchor_s,
            "speedup": None if anchor_s is None else anchor_s / ours_s, "plain_s": plain_s,
            "plain_speedup": None if plain_s is None else plain_s / ours_s, "goal": None, "met": None,
            "date": run["date"], "cores": run["cores"], "versions": run["versions"],
            "load_warning": run.get("load_warning", False), "note": note}


#: Where a row slower than its target is explained: the measured profile of where its time goes.
PROFILE_NOTE = "where its time goes: under the table"


def inventory_rows(data: dict, plain: dict | None = None) -> list[dict]:
    env = data["environments"]
    run = {"date": data["date"][:16].replace("T", " ") + " UTC", "cores": data["machine"]["cpu_count"],
           "versions": f"neuralcontrol {env['neuralcontrol']['version']}, torch {env['neuralcontrol']['torch']}, "
                       f"idinn {env['idinn']['version']}", "load_warning": bool(data.get("load_warning"))}
    ours, idinn = data["neuralcontrol"], data["idinn"]
    return [
        _row("§2.3", "dual-sourcing dynamic program, to convergence", "idinn 0.2 `DynamicProgrammingController`",
             ours["dp"]["wall_s_median"], idinn["dp"]["fit_wall_s"], run, "numba compile excluded"),
        _row("§2.3", "CDI grid search, idinn's 729 points, 1000 periods", "idinn 0.2 `CappedDualIndexController`",
             ours["cdi"]["crn_search_idinn_grid"]["wall_s_median"], idinn["cdi"][0]["fit_wall_s"], run,
             "ours and plain: 16 common paths per point; idinn: one"
             + ("" if plain is None else "; plain: numpy, timed beside ours in benchmarks/plain"),
             plain_s=None if plain is None else plain["tasks"]["cdi_search_idinn_grid"]["plain_s"]),
        _row("§2.3", "single-sourcing NNC training, per epoch (batch 128, 50 periods)",
             "idinn 0.2 `SingleSourcingNeuralController`", ours["single_nnc"]["s_per_epoch"],
             idinn["single_nnc"]["s_per_epoch"], run),
        _goal_row(_row("§2.3", "dual-sourcing NNC training, per epoch (batch 500, 1000 periods)",
                       "idinn 0.2 `DualSourcingNeuralController`", ours["dual_nnc"]["s_per_epoch"],
                       idinn["dual_nnc"]["s_per_epoch"], run), "≥ 5× idinn", lambda r: r["speedup"] >= 5,
                  ours["dual_nnc"].get("profile")),
    ]


def _goal_row(row: dict, goal: str, test, profile: list | None = None) -> dict:
    """``row`` with its goal; a row that misses it carries ``profile`` (where its time goes, as measured)."""
    met = bool(test(row))
    if met:
        return {**row, "goal": goal, "met": True}
    return {**row, "goal": goal, "met": False, "profile": profile or [],
            "note": "; ".join(filter(None, [row["note"], PROFILE_NOTE]))}


def predator_prey_rows(data: dict) -> list[dict]:
    run = {"date": data["date"], "cores": data["cpu_count"],
           "versions": f"neuralcontrol {data['ours']['version']}, torch {data['ours']['torch']}, "
                       f"mesa {data['mesa']['mesa_version']}", "load_warning": data["load_average_1min_at_end"] > data["cpu_count"]}
    ours = data["ours"]
    per_step_ours = 1 / ours["single"]["agent_steps_per_s"]
    per_step_mesa = 1 / data["mesa"]["agent_steps_per_s"]
    # Mesa on the same work, from its agent-step rate: it runs far fewer steps in its own benchmark
    mesa_s = {k: ours[k]["agent_steps"] * per_step_mesa for k in ("single", "batch")}
    return [_row("§2.2", "ABM, one replica, 255 × 255 grid: time per agent-step", "Mesa 3.3 wolf–sheep",
                 per_step_ours, per_step_mesa, run, "Mesa's rules differ in detail (see the section)"),
            _goal_row(_row("§2.2", f"ABM, one realisation of T = {ours['single']['steps']} free steps",
                           "Mesa 3.3 wolf–sheep", ours["single"]["run_s"], mesa_s["single"], run,
                           "Mesa's time from its agent-step rate"), "≤ 1.5 s", lambda r: r["ours_s"] <= 1.5,
                      ours.get("profile_single", ours.get("profile"))),
            _goal_row(_row("§2.2", f"ABM, {ours['batch']['replicas']} replicas of T = {ours['batch']['steps']} in one batch",
                           "Mesa 3.3 wolf–sheep", ours["batch"]["run_s"], mesa_s["batch"], run,
                           "Mesa's time from its agent-step rate"), "≤ 45 s", lambda r: r["ours_s"] <= 45,
                      ours.get("profile"))]


def kuramoto_rows(data: dict) -> list[dict]:
    run = {"date": data["date"], "cores": data["cpu_count"],
           "versions": f"neuralcontrol {data['neuralcontrol']}, torch {data['torch']}",
           "load_warning": data["load_average_1min_at_end"] > data["cpu_count"]}
    wall = {(r["n"], r["method"], r["set-up"]): r["wall (s)"] for r in data["rows"]}
    rows = []
    for n in sorted({r["n"] for r in data["rows"]}):
        row = _row("§3.3", f"one control to r(T) = 0.9999, n = {n}", "AGM, the reference code's set-up",
                   wall[(n, "NODEC", "dopri5")], wall[(n, "AGM", "reference")], run,
                   "NODEC with dopri5; paper: 72× at n = 2500")
        rows.append(_goal_row(row, "≤ 0.3 s", lambda r: r["ours_s"] <= 0.3, data.get("profile")) if n == 2500 else row)
        rows.append(_row("§3.3", f"the same, both fixed-step RK4, n = {n}", "AGM, fixed-step RK4",
                         wall[(n, "NODEC", "rk4")], wall[(n, "AGM", "rk4")], run, "same steps for both"))
    return rows


def plain_rows(data: dict) -> list[dict]:
    """The library against the plain numpy/scipy solutions of ``benchmarks/plain/anchors.py``: goal, as fast."""
    run = {"date": data["date"], "cores": data["cpu_count"],
           "versions": f"neuralcontrol {data['versions']['neuralcontrol']}, torch {data['versions']['torch']}, "
                       f"numpy {data['versions']['numpy']}, scipy {data['versions']['scipy']}",
           "load_warning": data["load_average_1min_at_end"] > data["cpu_count"]}
    t = data["tasks"]
    as_fast = lambda r: r["plain_speedup"] >= 1  # noqa: E731

    def row(section, task, result, note=""):
        return _goal_row(_row(section, task, "—", result["ours_s"], None, run, note, plain_s=result["plain_s"]),
                         "≥ 1× plain", as_fast, result.get("profile"))

    cdi, exact = t["cdi_search"], t["cdi_exact"]
    sweep, long_sweep, cubic = t["bh_sweep"], t["bh_sweep_long"], t["cubic_velocity"]
    vi = t["value_iteration"]
    return [
        row("§2.1", f"Pontryagin sweep, one x0 (the section's instance, T = {sweep['instance']['T']}, "
                    f"{sweep['iterations']} sweeps)", sweep),
        row("§2.1", f"Pontryagin sweep, T = {long_sweep['instance']['T']}, c = {long_sweep['instance']['c']} "
                    f"({long_sweep['iterations']} sweeps)", long_sweep),
        row("§2.3", f"CDI grid search by simulation, {cdi['points']} points × {cdi['trajectories']} common paths × "
                    f"{cdi['periods']} periods, with standard errors", cdi),
        row("§2.3", f"exact cost of one CDI policy {tuple(exact['point'])} ({exact['states']} states)", exact),
        row("§2.3", f"exact costs of the section's CDI grid ({t['cdi_exact_scan']['points']} policies)",
            t["cdi_exact_scan"]),
        _row("§2.3", "dual-sourcing dynamic program (relative value iteration), paper's instance",
             "the same, damped (τ = 0.5), which needs more iterations", vi["ours_s"], vi["plain_s"], run,
             f"{vi['iterations']} against {vi['damped_iterations']} iterations"),
        *[row("§4", f"the §4 system under a given control u*(t), rtol 1e-10, {name}", result,
              f"{result['evaluations']} evaluations; error at T {result['error_at_T']:.0e} "
              f"(plain RK45 at rtol 1e-12: {result['plain_error_at_T']:.0e})") for name, result in cubic.items()],
    ]


def collect() -> dict:
    rows = []
    plain = _load("plain")
    for name, rows_of in (("predator_prey", predator_prey_rows), ("inventory", lambda d: inventory_rows(d, plain)),
                          ("kuramoto", kuramoto_rows), ("plain", plain_rows)):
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
