"""Merge the per-part JSON files of run_idinn.py and run_ours.py into results.json and results.md.

Standard library only (run it with any Python 3). run.sh calls it as

    python3 merge.py PARTS_DIR --out-dir . --wall-s SECONDS --command "bash run.sh ..."
    python3 merge.py results.json       # render results.md (and the table in results.json) again
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from datetime import datetime, timezone
from pathlib import Path

PARTS = ["dp", "cdi", "single_nnc", "dual_nnc"]
LOAD_WARNING = 1.2  # 1-minute load average above which timings are suspect on this 2-core machine


def machine() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor()
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return {"cpu_model": model, "cpu_count": os.cpu_count(), "memory_gib": mem,
            "platform": platform.platform()}


def _load(path: Path):
    return json.loads(path.read_text()) if path.exists() else None


def fmt_s(v) -> str:
    if v is None:
        return "—"
    if v >= 100:
        return f"{v:.0f} s"
    if v >= 1:
        return f"{v:.2f} s"
    if v >= 1e-3:
        return f"{v * 1e3:.2f} ms"
    return f"{v * 1e6:.0f} µs"


def ratio(a, b) -> str:
    if a is None or b is None or b == 0:
        return "—"
    r = a / b
    return f"{r:.0f}×" if r >= 100 else (f"{r:.1f}×" if r >= 10 else f"{r:.2f}×")


def cdi_params(d: dict) -> str:
    return f"({d['s_e']}, {d['s_r']}, {d.get('q_r', d.get('cap'))})"


def table(idinn: dict, ours: dict, cross: dict) -> list[list[str]]:
    rows = []
    dp_i, dp_o = idinn.get("dp"), ours.get("dp")
    if dp_i and dp_o:
        rows.append(["Dual-sourcing DP: wall time (idinn: `fit`, numba compile excluded; ours: median)",
                     fmt_s(dp_i["fit_wall_s"]), fmt_s(dp_o["wall_s_median"]),
                     ratio(dp_i["fit_wall_s"], dp_o["wall_s_median"])])
        rows.append(["Dual-sourcing DP: idinn's numba compile (first call)", fmt_s(dp_i["numba_jit_warmup_s"]),
                     "—", "—"])
        rows.append(["Dual-sourcing DP: reported cost (idinn: `vf`; ours: `average_cost` [lower, upper])",
                     f"{dp_i['value']:.4f}",
                     f"{dp_o['average_cost']:.4f} [{dp_o['lower_bound']:.6f}, {dp_o['upper_bound']:.6f}]", "—"])
        dp_x = (cross or {}).get("dp_policy")
        rows.append(["Dual-sourcing DP: exact cost of the policy found (both valued by `nc.evaluate_policy`)",
                     f"{dp_x['exact_cost']:.4f}" if dp_x else "—", f"{dp_o['policy_cost']:.4f}", "—"])
    cdi_i, cdi_o = idinn.get("cdi"), ours.get("cdi")
    if cdi_i and cdi_o:
        crn, crn_i, scan = cdi_o["crn_search"], cdi_o["crn_search_idinn_grid"], cdi_o["exact_scan"]
        rule = cdi_o["idinn_rule_exact_scan"]
        xs = {c["sourcing_periods"]: c for c in (cross or {}).get("cdi", [])}
        for run in cdi_i:
            sp = run["sourcing_periods"]
            rows.append([f"CDI grid search on idinn's grid ({run['grid_points']} points), wall time: idinn `fit` "
                         f"(`sourcing_periods={sp}`, batch 1) vs ours `cdi_grid_search` ({crn_i['periods']} periods x "
                         f"{crn_i['trajectories']} common paths)",
                         fmt_s(run["fit_wall_s"]), fmt_s(crn_i["wall_s_median"]),
                         ratio(run["fit_wall_s"], crn_i["wall_s_median"])])
        rows.append([f"CDI `cdi_grid_search` on our grid ({crn['grid_points']} points), wall time", "—",
                     fmt_s(crn["wall_s_median"]), "—"])
        rows.append([f"CDI exact scan of our grid ({scan['grid_points']} x `evaluate_policy`), wall time",
                     "—", fmt_s(scan["wall_s"]), "—"])
        for run in cdi_i:
            sp = run["sourcing_periods"]
            x = xs.get(sp, {})
            rows.append([f"CDI parameters chosen (S_e, S_r, cap): idinn `fit` (`sourcing_periods={sp}`) vs ours "
                         f"`cdi_grid_search`", cdi_params(run["best"]), cdi_params(crn["best"]), "—"])
            rows.append([f"CDI search's own estimate of its choice's cost (idinn `sourcing_periods={sp}`)",
                         f"{run['reported_cost']:.4f}", f"{crn['best_crn_cost']:.4f}", "—"])
            if x:
                rows.append(["CDI exact cost of that choice as a Sun–Van Mieghem CDI (`nc.CappedDualIndexPolicy`)",
                             f"{x['exact_cost_sun_van_mieghem_cdi']:.4f}", f"{crn['best_exact_cost']:.4f}", "—"])
                rows.append(["CDI exact cost of idinn's choice under idinn's own rule (IP_r = I_k)",
                             f"{x['exact_cost_idinn_rule']:.4f}", "—", "—"])
        rows.append(["CDI exact optimum (S_e, S_r, cap) cost: idinn's rule on idinn's grid vs Sun–Van Mieghem "
                     "on our grid",
                     f"{cdi_params(rule['best'])} {rule['best_exact_cost']:.4f}",
                     f"{cdi_params(scan['best'])} {scan['best_exact_cost']:.4f}", "—"])
        rows.append(["CDI exact optimum of the Sun–Van Mieghem CDI on idinn's grid", "—",
                     f"{cdi_params(scan['best_on_idinn_grid'])} {scan['best_on_idinn_grid_exact_cost']:.4f}", "—"])
    for part, label in (("single_nnc", "Single-sourcing NNC training: s/epoch (batch 128, 50 periods)"),
                        ("dual_nnc", "Dual-sourcing NNC training: s/epoch (batch 500, 1000 periods)")):
        a, b = idinn.get(part), ours.get(part)
        if a and b:
            if part == "dual_nnc" and a["periods"] != 1000:
                label = label.replace("1000 periods", f"{a['periods']} periods")
            rows.append([label, fmt_s(a["s_per_epoch"]), fmt_s(b["s_per_epoch"]),
                         ratio(a["s_per_epoch"], b["s_per_epoch"])])
    return rows


def collect(parts_dir: Path, wall_s, command: str) -> dict:
    """results.json's content from the per-part files of one run."""
    idinn, ours, runs = {}, {}, []
    meta = {"idinn": None, "neuralcontrol": None}
    for part in PARTS:
        for side, store, name in (("idinn", idinn, f"idinn_{part}.json"), ("neuralcontrol", ours, f"ours_{part}.json")):
            data = _load(parts_dir / name)
            if data is None:
                continue
            store[part] = data[part]
            keys = ("library", "version", "python", "executable", "torch", "numpy", "numba", "scipy",
                    "torch_threads", "git_commit", "src_uncommitted_changes")
            meta[side] = {k: data[k] for k in keys if k in data}
            runs.append({"part": part, "side": side, "started": data["started"], "wall_s": data["wall_s"],
                         "loadavg_start": data["loadavg_start"], "loadavg_end": data["loadavg_end"]})
    cross_data = _load(parts_dir / "ours_cross.json")
    if idinn.get("dp"):
        idinn["dp"] = {k: v for k, v in idinn["dp"].items() if k != "policy_table"}  # in the parts file only
    quick = bool(next((json.loads(p.read_text()).get("quick") for p in sorted(parts_dir.glob("*.json"))), False))
    loads = [load for r in runs for load in (r["loadavg_start"][0], r["loadavg_end"][0])]
    max_load = max(loads) if loads else None
    return {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "quick": quick,
        "command": command.strip(),
        "total_wall_s": wall_s,
        "machine": machine(),
        "environments": meta,
        "threads": "torch.set_num_threads(1); OMP/MKL/OPENBLAS(/NUMBA)_NUM_THREADS=1 in both processes",
        "runs": runs,
        "max_loadavg_1min": max_load,
        "load_warning": bool(max_load is not None and max_load > LOAD_WARNING),
        "idinn": idinn,
        "neuralcontrol": ours,
        "idinn_answers_valued_exactly_by_neuralcontrol": cross_data["cross"] if cross_data else None,
    }


NOTES = [
    "Sun–Van Mieghem CDI (`nc.CappedDualIndexPolicy`): $q^{\\rm e}_k = (S_e - I_k - q^{\\rm r}_{k-2})^+$, "
    "$q^{\\rm r}_k = \\min((S_r - I_k - q^{\\rm r}_{k-2} - q^{\\rm r}_{k-1})^+, \\mathrm{cap})$. idinn 0.2's rule "
    "sums an empty pipeline slice for the regular inventory position ($l_e = 0$), so its "
    "$q^{\\rm r}_k = \\min((S_r - I_k)^+, \\mathrm{cap})$: the same parameters mean a "
    "different policy, and its grid search scores each point on fresh random demand (no common random numbers).",
    "idinn's DP wall time is `fit` after a separate numba warm-up; it includes the 1000-period simulation that "
    "`fit` always runs for its final log line. Exact costs come from `nc.evaluate_policy` on the truncated MDP.",
]


def boundary_note(result: dict) -> str:
    """The largest stationary probability of a clipped transition among the exact evaluations."""
    masses = []
    dp = result["neuralcontrol"].get("dp")
    cdi = result["neuralcontrol"].get("cdi")
    cross = result["idinn_answers_valued_exactly_by_neuralcontrol"] or {}
    if dp:
        masses.append(dp["boundary_mass"])
    if cdi:
        masses += [cdi["exact_scan"]["max_boundary_mass"], cdi["idinn_rule_exact_scan"].get("max_boundary_mass")]
    if cross.get("dp_policy"):
        masses.append(cross["dp_policy"]["boundary_mass"])
    masses += [c.get("boundary_mass") for c in cross.get("cdi", [])]
    masses = [m for m in masses if m is not None]
    if not masses:
        return ""
    worst = max(masses)
    return (f"Largest boundary mass (stationary probability that the truncation clips a transition) among the "
            f"exact evaluations: {worst:.3g}" + (" — the truncation does not touch these costs." if worst == 0 else "."))


def render(result: dict) -> str:
    rows = table(result["idinn"], result["neuralcontrol"], result["idinn_answers_valued_exactly_by_neuralcontrol"])
    result["table"] = [dict(zip(["quantity", "idinn", "neuralcontrol", "ratio"], r)) for r in rows]
    m, meta, max_load = result["machine"], result["environments"], result["max_loadavg_1min"]
    env_i, env_o = meta["idinn"] or {}, meta["neuralcontrol"] or {}
    wall_s = result["total_wall_s"]
    lines = [
        "# Inventory benchmark: idinn vs neuralcontrol" + (" (quick smoke run)" if result["quick"] else ""),
        "",
        f"{result['date']} · {m['cpu_model']}, {m['cpu_count']} cores · single-threaded · "
        f"whole run {fmt_s(wall_s) if wall_s else '—'}",
        "",
        f"idinn {env_i.get('version', '?')} (Python {env_i.get('python', '?')}, torch {env_i.get('torch', '?')}, "
        f"numpy {env_i.get('numpy', '?')}, numba {env_i.get('numba', '?')}) · neuralcontrol "
        f"{env_o.get('version', '?')} at {env_o.get('git_commit', '?')[:7]}"
        f"{' + uncommitted src changes' if env_o.get('src_uncommitted_changes') else ''} (Python "
        f"{env_o.get('python', '?')}, torch {env_o.get('torch', '?')}, numpy {env_o.get('numpy', '?')})",
        "",
        "Ratio = idinn / neuralcontrol (how many times faster neuralcontrol is). Costs are per period.",
        "",
        "| quantity | idinn | neuralcontrol | ratio |",
        "| --- | ---: | ---: | ---: |",
    ]
    lines += [f"| {q} | {a} | {b} | {r} |" for q, a, b, r in rows]
    lines += [""] + [f"- {note}" for note in NOTES + [boundary_note(result)] if note]
    if max_load is not None:
        lines += [f"- 1-minute load average during the run: max {max_load:.2f}."]
    if result["load_warning"]:
        lines += ["", f"**Warning:** the load average exceeded {LOAD_WARNING} on this {m['cpu_count']}-core machine "
                      "(other jobs were running), so the wall times are inflated and noisy; rerun on a quiet machine."]
    lines += ["", f"Command: `{result['command'].strip()}`. Details, all timings and repetitions: `results.json`."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("parts", type=Path, help="the folder of per-part JSON files, or an earlier results.json "
                                                 "to render again")
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).parent)
    parser.add_argument("--wall-s", type=float, default=None, help="the whole run's wall time")
    parser.add_argument("--command", default="")
    args = parser.parse_args()
    if args.parts.is_file():
        result = json.loads(args.parts.read_text())
    else:
        result = collect(args.parts, args.wall_s, args.command)
    md = render(result)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    (args.out_dir / "results.json").write_text(json.dumps(result, indent=1, ensure_ascii=False) + "\n")
    (args.out_dir / "results.md").write_text(md)
    print(md, end="")


if __name__ == "__main__":
    main()
