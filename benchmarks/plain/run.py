"""The library against the plain numpy/scipy solutions of ``anchors.py``, side by side in one process, one thread:
each task runs alternately on both sides (``--repeats`` times, the minimum wall time kept) and their answers are
compared before any time is reported. See run.sh.

    python run.py --out results.json [--quick]
"""

from __future__ import annotations

import argparse
import cProfile
import datetime
import json
import os
import pstats
import sys
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))
import anchors  # noqa: E402
from machine import cpu_model  # noqa: E402

import neuralcontrol as nc  # noqa: E402
from neuralcontrol.baselines.inventory import _cdi_grid  # noqa: E402
from neuralcontrol.book.sections import beverton_holt as bh  # noqa: E402
from neuralcontrol.book.sections import mpc  # noqa: E402
from neuralcontrol.studies import provenance  # noqa: E402


#: Functions whose whole time (with what they call) a profile reports first: the vector field with its control.
CUMULATIVE = {("continuous.py", "forward"): "the vector field with its control (ClosedLoop.forward, all it calls)"}


def profile(run, top: int = 6) -> list[dict]:
    """Where ``run``'s time goes (cProfile): the share of the total spent in each function of ``CUMULATIVE``
    with all it calls, then the ``top`` functions by their own time."""
    profiler = cProfile.Profile()
    profiler.enable()
    run()
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (calls, primitive, self, cumulative, callers)}
    total = sum(entry[2] for entry in stats.values())
    whole = [{"op": label, "share": entry[3] / total, "calls": entry[0]} for (file, _, name), entry in stats.items()
             for (suffix, function), label in CUMULATIVE.items() if file.endswith(suffix) and name == function]
    rows = sorted(stats.items(), key=lambda item: -item[1][2])[:top]
    return whole + [{"op": f"{Path(file).name}:{name}" if file != "~" else name, "share": entry[2] / total,
                     "calls": entry[0]} for (file, _, name), entry in rows]


def side_by_side(ours, plain, repeats: int) -> tuple[dict, object, object]:
    """Minimum wall time of each side over ``repeats`` alternating runs, and each side's last answer. A side
    that loses gets the profile of the library's run (where its time goes)."""
    times = {"ours_s": [], "plain_s": []}
    for _ in range(repeats):
        for key, run in (("ours_s", ours), ("plain_s", plain)):
            start = time.perf_counter()
            answer = run()
            times[key].append(time.perf_counter() - start)
            if key == "ours_s":
                ours_answer = answer
            else:
                plain_answer = answer
    row = {key: min(values) for key, values in times.items()}
    row["ratio"] = row["plain_s"] / row["ours_s"]  # above 1: the library is faster
    if row["ratio"] < 1:
        row["profile"] = profile(ours)
    return row, ours_answer, plain_answer


def cdi_search(grid_ranges, trajectories, repeats, periods=1000, warmup=100):
    system, demand = nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4)
    grid = _cdi_grid(*grid_ranges)
    # the plain side gets the library's own demand paths, so both score the same sample
    D = demand.sample((periods, trajectories, 1), generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    D = D[..., 0].numpy()
    row, ours, (mean, error) = side_by_side(
        lambda: nc.cdi_grid_search(system, demand, *grid_ranges, periods=periods, warmup=warmup,
                                   trajectories=trajectories, seed=0),
        lambda: anchors.cdi_grid_search(grid, D, warmup=warmup), repeats)
    row.update(points=len(grid), trajectories=trajectories, periods=periods, best=list(ours.best),
               best_cost=ours.best_cost, best_standard_error=float(ours.standard_errors[np.argmin(ours.costs)]),
               max_difference_of_means=float(np.abs(mean - ours.costs).max()),
               max_difference_of_errors=float(np.abs(error - ours.standard_errors).max()))
    assert row["max_difference_of_means"] < 1e-9 and row["max_difference_of_errors"] < 1e-9, row
    return row


def beverton_holt(instance: dict, repeats: int):
    setup = bh.Setup()
    p = {"T": setup.T, "r": setup.r, "a": setup.a, "gamma": setup.gamma, "c": setup.c, "x0": setup.x0, **instance}
    system = nc.BevertonHolt(r=p["r"], a=p["a"])
    row, ours, plain = side_by_side(
        lambda: nc.beverton_holt_sweep(system, p["x0"], p["T"], gamma=p["gamma"], c=p["c"]),
        lambda: anchors.beverton_holt_sweep(p["x0"], p["T"], p["r"], p["a"], p["gamma"], p["c"]), repeats)
    row.update(instance=p, iterations=ours.iterations, J=ours.J, difference_of_J=abs(ours.J - plain[2]))
    assert row["difference_of_J"] < 1e-12, row
    return row


def cubic_velocity(repeats: int):
    """The §4 system under its optimal control u*(t) = -8 / (2 + t)^3 on the section's 201-point grid."""
    problem = mpc.Setup()
    t = problem.grid()
    u_star = lambda s, x: (-8 / (2 + s) ** 3).reshape(1, 1).expand(x.shape[0], 1)  # noqa: E731
    target = np.array(problem.target)  # x*(T), the analytic end point
    rows = {}
    for name, solver in (("dopri5", {}), ("scipy DOP853", {"method": "scipy_solver", "options": {"solver": "DOP853"}})):
        def ours():
            with torch.no_grad():
                return nc.solve(nc.CubicVelocity(), u_star, problem.initial_state(), t, rtol=1e-10, atol=1e-12,
                                **solver)
        row, solution, plain = side_by_side(ours, lambda: anchors.cubic_velocity_solve(
            lambda s: -8 / (2 + s) ** 3, t.numpy()), repeats)
        row.update(evaluations=solution.evaluations,
                   error_at_T=float(np.abs(solution.x[-1, 0].numpy() - target).max()),
                   plain_error_at_T=float(np.abs(plain[-1] - target).max()))
        rows[name] = row
    return rows


def cdi_exact(point, repeats: int):
    system, demand = nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4)
    mdp = nc.dual_sourcing_mdp(system, demand)
    policy = nc.state_policy(system, nc.CappedDualIndexPolicy(system, *point))
    row, ours, plain = side_by_side(lambda: nc.evaluate_policy(mdp, policy, initial_inventory=point[0]),
                                    lambda: anchors.cdi_exact_cost(*point), repeats)
    row.update(point=list(point), states=ours.n_states, cost=ours.average_cost,
               difference=abs(ours.average_cost - plain))
    assert row["difference"] < 1e-10, row
    return row


def cdi_exact_scan(grid_ranges, repeats: int):
    system, demand = nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4)
    grid = _cdi_grid(*grid_ranges)
    row, ours, plain = side_by_side(lambda: nc.cdi_exact_grid(system, demand, *grid_ranges),
                                    lambda: np.array([anchors.cdi_exact_cost(*p) for p in grid.tolist()]), repeats)
    row.update(points=len(grid), best=list(ours.best), best_cost=ours.best_cost,
               max_difference=float(np.abs(ours.costs - plain).max()))
    assert row["max_difference"] < 1e-10, row
    return row


def value_iteration(repeats: int):
    """Relative value iteration on the paper's instance: the default (plain RVI, damped only if the span stalls)
    against the damping tau = 0.5 this library used before; the anchor here is that damped run."""
    mdp = nc.dual_sourcing_mdp(nc.DualSourcing(), nc.DiscreteDemand.uniform(0, 4))
    row, ours, damped = side_by_side(lambda: nc.solve_average_cost(mdp),
                                     lambda: nc.solve_average_cost(mdp, aperiodicity=0.5), repeats)
    row.update(iterations=ours.iterations, damped_iterations=damped.iterations, g=ours.average_cost,
               damped_g=damped.average_cost, policy_cost=ours.policy_cost, damped_policy_cost=damped.policy_cost)
    assert abs(ours.policy_cost - damped.policy_cost) < 1e-12 and abs(ours.average_cost - damped.average_cost) < 1e-9
    return row


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--quick", action="store_true", help="one repetition each")
    args = parser.parse_args()
    torch.set_num_threads(1)
    r = 1 if args.quick else 5
    start = time.perf_counter()
    book_grid = (range(0, 9), range(5, 17), range(0, 9))  # the inventory section's CDI grid
    idinn_grid = (range(2, 11),) * 3  # idinn's default grid: 729 points
    tasks = {
        "cdi_search": lambda: cdi_search((range(3, 6), range(8, 13), range(1, 7)), 48, r),
        "cdi_search_idinn_grid": lambda: cdi_search(idinn_grid, 16, max(1, r // 2)),
        "bh_sweep": lambda: beverton_holt({}, 3 * r),
        "bh_sweep_long": lambda: beverton_holt({"T": 50, "r": 2.0, "a": 0.05, "gamma": 0.9, "c": 0.5, "x0": 3.0}, r),
        "cubic_velocity": lambda: cubic_velocity(3 * r),
        "cdi_exact": lambda: cdi_exact((4, 9, 3), 5 * r),
        "cdi_exact_scan": lambda: cdi_exact_scan(book_grid, max(1, r // 2)),
        "value_iteration": lambda: value_iteration(3 * r),
    }
    results = {}
    for name, task in tasks.items():
        print(f"== {name}", file=sys.stderr, flush=True)
        results[name] = task()
    info = provenance()
    record = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "command": "bash benchmarks/plain/run.sh" + (" --quick" if args.quick else ""),
              "wall_s": time.perf_counter() - start, "cpu": cpu_model(), "cpu_count": os.cpu_count(), "threads": 1,
              "load_average_1min_at_end": os.getloadavg()[0], "versions": info["versions"], "commit": info["commit"],
              "repeats": r, "tasks": results}
    Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
    for name, row in results.items():
        for label, one in (row.items() if name == "cubic_velocity" else [("", row)]):
            print(f"{name} {label}: ours {one['ours_s'] * 1e3:.2f} ms, plain {one['plain_s'] * 1e3:.2f} ms, "
                  f"plain / ours {one['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
