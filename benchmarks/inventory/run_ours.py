"""neuralcontrol side of the inventory speed benchmark (runs in the project venv, /work/main/.venv).

The same instances and quantities as run_idinn.py, through neuralcontrol's public API, single-threaded:

* dual sourcing, exact DP: ``solve_average_cost(dual_sourcing_mdp(system, demand))``;
* capped dual index: ``cdi_grid_search`` (common random numbers) and an exact scan of the same grid with
  ``evaluate_policy``; plus the exact optimum of idinn's own CDI rule (its inventory positions, see
  ``idinn_cdi_policy``) over idinn's default grid;
* neural training speed: one epoch = rollout + average cost per period + backward + RMSprop step.

With ``--idinn results/idinn.json`` it also values idinn's answers exactly: the policy table of idinn's DP
and the CDI parameters idinn's grid search picked (under both CDI definitions).

    python run_ours.py [--quick] [--only PART ...] [--idinn IDINN.json ...] [--out OURS.json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy / torch are imported

import argparse
import itertools
import json
import platform
import statistics
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import torch

torch.set_num_threads(1)

import neuralcontrol as nc  # noqa: E402

SYSTEM = nc.DualSourcing(holding_cost=5.0, shortage_cost=495.0, regular_order_cost=0.0, expedited_order_cost=20.0,
                         lead_time_regular=2, lead_time_expedited=0)
DEMAND = nc.DiscreteDemand.uniform(0, 4)
IDINN_GRID = (range(2, 11), range(2, 11), range(2, 11))  # idinn's default s_e, s_r, q_r ranges


def _median_time(fn, reps: int):
    times, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def bench_dp(quick: bool) -> dict:
    reps = 3 if quick else 7
    mdp = nc.dual_sourcing_mdp(SYSTEM, DEMAND)
    wall, times, r = _median_time(lambda: nc.solve_average_cost(mdp), reps)
    return {
        "call": "nc.solve_average_cost(nc.dual_sourcing_mdp(system, demand))",
        "average_cost": r.average_cost, "lower_bound": r.lower_bound, "upper_bound": r.upper_bound,
        "policy_cost": r.policy_cost, "boundary_mass": r.boundary_mass, "iterations": r.iterations,
        "converged": r.converged, "n_states": r.n_states, "max_order": mdp.max_order,
        "inventory_range": [mdp.inventory_min, mdp.inventory_max],
        "wall_time": r.wall_time,  # the library's own timer (last repetition)
        "wall_s_median": wall, "wall_s_reps": times,
    }


def cdi_exact(se: int, sr: int, cap: int, mdp, initial_inventory: int):
    policy = nc.state_policy(SYSTEM, nc.CappedDualIndexPolicy(SYSTEM, se, sr, cap))
    return nc.evaluate_policy(mdp, policy, initial_inventory=initial_inventory)


def idinn_cdi_policy(se: int, sr: int, cap: int):
    """idinn 0.2's CDI rule for l_e = 0, as its code computes it: ``q_e = (S_e - I_k - q^r_{k-l_r})^+`` and
    ``q_r = min((S_r - I_k)^+, cap)``. Its regular inventory position sums the empty slice
    ``past_regular_orders[:, -l_r : 0]``, so it is the net inventory ``I_k`` alone."""

    def policy(I, regular, expedited):
        q_e = np.maximum(0, se - (I + regular[:, 0]))
        q_r = np.minimum(np.maximum(0, sr - I), cap)
        return q_r, q_e

    return policy


def bench_cdi(quick: bool) -> dict:
    if quick:
        grid = (range(0, 6), range(2, 9), range(0, 6))
        periods, trajectories, reps = 200, 16, 1
        idinn_grid = (range(2, 5), range(2, 5), range(2, 5))
    else:
        grid = (range(0, 11), range(2, 21), range(0, 11))
        periods, trajectories, reps = 1000, 16, 3
        idinn_grid = IDINN_GRID
    kwargs = dict(periods=periods, warmup=periods // 10, trajectories=trajectories)
    wall, times, g = _median_time(lambda: nc.cdi_grid_search(SYSTEM, DEMAND, *grid, **kwargs), reps)
    # The same CRN search on idinn's grid (729 points), for a like-for-like time per grid point.
    wall_i, times_i, gi = _median_time(lambda: nc.cdi_grid_search(SYSTEM, DEMAND, *idinn_grid, **kwargs), reps)

    # Exact scan. Caps up to 10 allow regular orders above the default max_order (2 * d_max = 8), so the
    # scan's truncated MDP allows orders up to max(cap); boundary_mass says whether truncation mattered.
    points = list(itertools.product(*grid))
    max_order = max(2 * DEMAND.max, max(grid[2]))
    mdp = nc.dual_sourcing_mdp(SYSTEM, DEMAND, max_order=max_order)
    t0 = time.perf_counter()
    exact, boundary = [], 0.0
    for se, sr, cap in points:
        e = cdi_exact(se, sr, cap, mdp, initial_inventory=se)
        exact.append(e.average_cost)
        boundary = max(boundary, e.boundary_mass)
    scan_s = time.perf_counter() - t0
    exact = np.array(exact)
    best = int(np.argmin(exact))
    crn_best_exact = exact[points.index(g.best)]
    on_idinn_grid = [i for i, p in enumerate(points) if all(v in r for v, r in zip(p, idinn_grid))]
    best_idinn_grid = on_idinn_grid[int(np.argmin(exact[on_idinn_grid]))]

    # The exact optimum of idinn's own CDI rule over idinn's grid, started as idinn starts (I_0 = 6).
    ipoints = list(itertools.product(*idinn_grid))
    mdp_i = nc.dual_sourcing_mdp(SYSTEM, DEMAND, max_order=max(2 * DEMAND.max, max(idinn_grid[2])))
    t0 = time.perf_counter()
    ievals = [nc.evaluate_policy(mdp_i, idinn_cdi_policy(*p), initial_inventory=6) for p in ipoints]
    iexact = np.array([e.average_cost for e in ievals])
    iscan_s = time.perf_counter() - t0
    ibest = int(np.argmin(iexact))

    as_dict = lambda p: {"s_e": int(p[0]), "s_r": int(p[1]), "cap": int(p[2])}  # noqa: E731
    return {
        "crn_search": {
            "call": f"nc.cdi_grid_search(system, demand, range({grid[0].start}, {grid[0].stop}), "
                    f"range({grid[1].start}, {grid[1].stop}), range({grid[2].start}, {grid[2].stop}), "
                    f"periods={periods}, warmup={periods // 10}, trajectories={trajectories})",
            "periods": periods, "warmup": periods // 10, "trajectories": trajectories,
            "grid_points": len(g.costs), "best": as_dict(g.best), "best_crn_cost": g.best_cost,
            "best_exact_cost": float(crn_best_exact),
            "wall_s_median": wall, "wall_s_reps": times, "s_per_grid_point": wall / len(g.costs),
        },
        "crn_search_idinn_grid": {
            "grid": "s_e, s_r, cap in range(2, 11) (idinn's defaults)" if not quick else "range(2, 5) each",
            "periods": periods, "warmup": periods // 10, "trajectories": trajectories,
            "grid_points": len(gi.costs), "best": as_dict(gi.best), "best_crn_cost": gi.best_cost,
            "wall_s_median": wall_i, "wall_s_reps": times_i, "s_per_grid_point": wall_i / len(gi.costs),
        },
        "exact_scan": {
            "call": "for every grid point: nc.evaluate_policy(mdp, nc.state_policy(system, "
                    "nc.CappedDualIndexPolicy(system, s_e, s_r, cap)), initial_inventory=s_e).average_cost",
            "mdp": f"nc.dual_sourcing_mdp(system, demand, max_order={max_order})",
            "grid_points": len(points), "best": as_dict(points[best]), "best_exact_cost": float(exact[best]),
            "best_on_idinn_grid": as_dict(points[best_idinn_grid]),
            "best_on_idinn_grid_exact_cost": float(exact[best_idinn_grid]),
            "max_boundary_mass": boundary,
            "wall_s": scan_s, "s_per_grid_point": scan_s / len(points),
        },
        "idinn_rule_exact_scan": {
            "what": "exact cost of idinn's CDI rule (IP_r = I_k, see run_ours.idinn_cdi_policy) on idinn's "
                    "grid, initial inventory 6",
            "grid_points": len(ipoints), "best": as_dict(ipoints[ibest]), "best_exact_cost": float(iexact[ibest]),
            "max_boundary_mass": max(e.boundary_mass for e in ievals),
            "wall_s": iscan_s,
        },
    }


def bench_single_nnc(quick: bool) -> dict:
    epochs, reps = (50, 1) if quick else (300, 3)
    batch, periods = 128, 50
    system = nc.SingleSourcing(5, 495, 0)
    demand = nc.DiscreteDemand.uniform(0, 4)
    per_epoch = []
    for rep in range(reps):
        torch.manual_seed(rep)
        nnc = nc.NNC(1, n_states=1, closed_loop=True, hidden=(2,), activation=torch.nn.CELU,
                     output=nc.FloorPositivePart(), output_bias=False)
        init = nc.InitialInventory(1, value=4)
        opt = torch.optim.RMSprop(list(nnc.parameters()) + list(init.parameters()), lr=3e-3)
        t0 = time.perf_counter()
        for _ in range(epochs):
            opt.zero_grad()
            w = demand.sample((periods, batch, 1))
            with nc.flushed_subnormals():
                x, u = nc.rollout(system, init(batch), periods, controller=nnc, w=w)
                loss = nc.average_cost_per_period(system, x, u).mean()
                loss.backward()
            opt.step()
        per_epoch.append((time.perf_counter() - t0) / epochs)
    return {
        "call": "epoch = rollout(SingleSourcing(5, 495, 0), InitialInventory(1, value=4)(128), 50, NNC(1, n_states=1, "
                "closed_loop=True, hidden=(2,), CELU, FloorPositivePart(), output_bias=False), w=uniform(0,4) "
                "(50, 128, 1)); average_cost_per_period(...).mean().backward(), all under nc.flushed_subnormals(); RMSprop.step()",
        "batch": batch, "periods": periods, "epochs_per_rep": epochs, "reps": reps,
        "s_per_epoch_reps": per_epoch, "s_per_epoch": statistics.median(per_epoch),
    }


def bench_dual_nnc(quick: bool) -> dict:
    periods, epochs = (100, 2) if quick else (1000, 3)
    batch = 500
    demand = nc.DiscreteDemand.uniform(0, 4)
    torch.manual_seed(0)
    nnc = nc.NNC(2, n_states=3, closed_loop=True, hidden=(128, 64, 32, 16, 8, 4, 2), activation=torch.nn.CELU,
                 output=nc.BoundedInteger(8), state_scale=10.0)
    init = nc.InitialInventory(3, value=6)
    opt = torch.optim.RMSprop(list(nnc.parameters()) + list(init.parameters()), lr=3e-3)
    times, costs = [], []

    def epoch() -> float:
        opt.zero_grad()
        w = demand.sample((periods, batch, 1))
        # Subnormals flushed: the CELU backward makes them over the long closed loop, and each one sends
        # the matrix products down a slow path (about 2x per epoch); the gradients stay the same to the bit.
        with nc.flushed_subnormals():
            x, u = nc.rollout(SYSTEM, init(batch), periods, controller=nnc, w=w)
            loss = nc.average_cost_per_period(SYSTEM, x, u).mean()
            loss.backward()
        opt.step()
        return float(loss.detach())

    for _ in range(epochs):
        t0 = time.perf_counter()
        costs.append(epoch())
        times.append(time.perf_counter() - t0)
    from torch.profiler import ProfilerActivity, profile  # where an epoch's time goes, after the timed ones
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        epoch()
    events = [e for e in prof.key_averages() if e.key.startswith("aten::")]
    total = sum(e.self_cpu_time_total for e in events)
    top = sorted(events, key=lambda e: -e.self_cpu_time_total)[:8]
    return {
        "profile": [{"op": e.key, "share": e.self_cpu_time_total / total, "calls_per_period": e.count / periods}
                    for e in top],
        "call": "epoch = rollout(DualSourcing(), InitialInventory(3, value=6)(500), 1000, NNC(2, n_states=3, "
                "closed_loop=True, hidden=(128, 64, 32, 16, 8, 4, 2), CELU, BoundedInteger(8), state_scale=10), "
                "w=uniform(0,4)); average_cost_per_period(...).mean().backward(), all under nc.flushed_subnormals(); "
                "RMSprop.step()",
        "batch": batch, "periods": periods, "epochs": epochs,
        "s_per_epoch_epochs": times, "s_per_epoch": statistics.median(times), "training_costs": costs,
    }


def cross_evaluate(idinn_json: list[Path]) -> dict:
    """Exact costs of idinn's answers (read from run_idinn.py's JSON files, merged)."""
    data = {}
    for path in idinn_json:
        data.update(json.loads(path.read_text()))
    out = {"source": [str(p) for p in idinn_json]}
    if "dp" in data:
        table = {(x, r1): (qr, qe) for x, r1, qr, qe in data["dp"]["policy_table"]}
        missing = []

        def policy(I, regular, expedited):
            keys = zip((I + regular[:, 0]).tolist(), regular[:, 1].tolist())
            orders = []
            for key in keys:
                if key not in table:
                    missing.append(key)
                orders.append(table.get(key, (0, 0)))
            q = np.array(orders, dtype=np.int64).reshape(-1, 2)
            return q[:, 0], q[:, 1]

        max_order = max(2 * DEMAND.max, max(max(v) for v in table.values()))
        mdp = nc.dual_sourcing_mdp(SYSTEM, DEMAND, max_order=max_order)
        e = nc.evaluate_policy(mdp, policy, initial_inventory=0)
        out["dp_policy"] = {
            "what": "exact average cost of idinn's DP policy table (qf), from I_0 = 0 and empty pipelines",
            "exact_cost": e.average_cost, "reachable_states": e.n_states, "boundary_mass": e.boundary_mass,
            "states_missing_from_table": len(set(missing)), "mdp_max_order": max_order,
        }
    if "cdi" in data:
        out["cdi"] = []
        for run in data["cdi"]:
            se, sr, cap = run["best"]["s_e"], run["best"]["s_r"], run["best"]["q_r"]
            mdp = nc.dual_sourcing_mdp(SYSTEM, DEMAND, max_order=max(2 * DEMAND.max, cap))
            ours = cdi_exact(se, sr, cap, mdp, initial_inventory=se)
            rule = nc.evaluate_policy(mdp, idinn_cdi_policy(se, sr, cap), initial_inventory=run["init_inventory"])
            out["cdi"].append({
                "sourcing_periods": run["sourcing_periods"], "best": run["best"],
                "idinn_reported_cost": run["reported_cost"],
                "exact_cost_sun_van_mieghem_cdi": ours.average_cost,  # nc.CappedDualIndexPolicy at these params
                "exact_cost_idinn_rule": rule.average_cost,           # idinn's own (IP_r = I_k) rule
                "boundary_mass": max(ours.boundary_mass, rule.boundary_mass),
            })
    return out


def _git(*args) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(nc.__file__).parent).stdout.strip()
    except Exception:  # noqa: BLE001
        return ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: small grids, few epochs")
    parser.add_argument("--idinn", type=Path, nargs="+", default=None,
                        help="run_idinn.py's JSON file(s) with its dp / cdi parts, to value idinn's answers")
    parser.add_argument("--out", default=None, help="write the JSON here (also printed)")
    parser.add_argument("--only", nargs="+", default=None, choices=["dp", "cdi", "single_nnc", "dual_nnc", "cross"],
                        help="run these parts only ('cross': value idinn's answers, needs --idinn)")
    args = parser.parse_args()
    parts = args.only or ["dp", "cdi", "single_nnc", "dual_nnc"] + (["cross"] if args.idinn else [])
    if "cross" in parts and args.idinn is None:
        parser.error("--only cross needs --idinn")

    import scipy
    result = {
        "library": "neuralcontrol", "version": nc.__version__, "quick": args.quick,
        "git_commit": _git("rev-parse", "HEAD"),
        "src_uncommitted_changes": bool(_git("status", "--porcelain", "--", ".")),
        "python": platform.python_version(), "executable": sys.executable,
        "torch": torch.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
        "torch_threads": torch.get_num_threads(),
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "loadavg_start": list(os.getloadavg()),
    }
    t0 = time.perf_counter()
    benches = {"dp": bench_dp, "cdi": bench_cdi, "single_nnc": bench_single_nnc, "dual_nnc": bench_dual_nnc,
               "cross": lambda quick: cross_evaluate(args.idinn)}
    for name in parts:
        t = time.perf_counter()
        result[name] = benches[name](args.quick)
        print(f"[ours] {name}: {time.perf_counter() - t:.1f} s  (load {os.getloadavg()[0]:.2f})",
              file=sys.stderr, flush=True)
    result["wall_s"] = time.perf_counter() - t0
    result["loadavg_end"] = list(os.getloadavg())
    text = json.dumps(result, indent=1)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    else:
        print(text)


if __name__ == "__main__":
    main()
