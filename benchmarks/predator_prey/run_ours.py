"""neuralcontrol half of the predator-prey speed benchmark (see run.sh).

On the paper's setup (255 x 255 torus, 2500 prey, 1250 predators), one thread:
  single   one realisation, T = 2000 free steps
  batch    50 realisations in one batch, T = 2000 (the 50 unseen instances of the section)
  epoch    one training epoch: 8 realisations x 1000 controlled steps with the surrogate gradient
  profile  where the time of a step goes (torch profiler: 20 steps of the 50-replica batch, and 200 steps
           of one realisation)
Agent-steps = sum over steps of the living prey + predators at the start of each step, as for Mesa.

    python run_ours.py [--quick] [--out FILE.json]
"""

import argparse
import json
import platform
import time

import torch

import neuralcontrol as nc
from neuralcontrol.book.sections import predator_prey as pp


def timed_run(abm, replicas, steps, seed):
    state = abm.init(replicas, seed)
    start = time.perf_counter()
    counts = abm.run(state, steps)
    wall = time.perf_counter() - start
    agents = int(counts[:-1, :, :2].sum())
    return state, {"replicas": replicas, "steps": steps, "run_s": wall, "agent_steps": agents,
                   "agent_steps_per_s": agents / wall, "replica_steps_per_s": replicas * steps / wall,
                   "final_prey_mean": float(counts[-1, :, 0].double().mean()),
                   "final_predators_mean": float(counts[-1, :, 1].double().mean())}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="T = 200 instead of 2000, 5 replicas")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    steps = 200 if args.quick else 2000
    replicas = 5 if args.quick else 50
    setup = pp.Setup()
    abm = setup.abm()
    out = {"tool": "neuralcontrol", "version": nc.__version__, "torch": torch.__version__,
           "python": platform.python_version(), "threads": torch.get_num_threads(), "grid": setup.L}
    print("single realisation ...", flush=True)
    _, out["single"] = timed_run(abm, 1, steps, seed=0)
    print("batch ...", flush=True)
    state, out["batch"] = timed_run(abm, replicas, steps, seed=1)

    print("training epoch ...", flush=True)
    bank, counts = abm.free_run(1000 if not args.quick else 300, 8, seed=0)
    A = nc.fit_linear_response(counts, start=counts.shape[0] // 3)
    targets = setup.targets(pp.steady_state(counts).mean(0))
    model = nc.RemovalNNC((0.005, 0.005))
    start = time.perf_counter()
    run = nc.controlled_rollout(abm, bank.tile(1, seed=1), model, 1000 if not args.quick else 200, A=A)
    loss = nc.j2_loss(nc.reached_means(run.x, 100), targets)
    forward = time.perf_counter() - start
    loss.backward()
    out["epoch"] = {"replicas": 8, "steps": run.x.shape[0] - 1, "forward_s": forward,
                    "backward_s": time.perf_counter() - start - forward}

    print("profile ...", flush=True)
    from torch.profiler import ProfilerActivity, profile

    def where_time_goes(state, steps):
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(steps):
                abm.step(state)
        ops = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
        total = sum(e.self_cpu_time_total for e in ops)
        return [{"op": e.key, "share": e.self_cpu_time_total / total, "calls_per_step": e.count / steps}
                for e in ops[:8]]

    out["profile"] = where_time_goes(state, 20)  # the 50-replica batch, after its run
    single = abm.init(1, seed=0)
    abm.run(single, 500)  # into the populations' usual range first
    out["profile_single"] = where_time_goes(single, 200)
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    s, b = out["single"], out["batch"]
    print(f"single: {s['run_s']:.2f} s, {s['agent_steps_per_s'] / 1e6:.2f}M agent-steps/s; "
          f"batch of {replicas}: {b['run_s']:.1f} s, {b['agent_steps_per_s'] / 1e6:.2f}M agent-steps/s")


if __name__ == "__main__":
    main()
