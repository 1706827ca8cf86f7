"""Mesa half of the predator-prey speed benchmark: Mesa's own Wolf Sheep model, run unchanged.

Runs `mesa.examples.advanced.wolf_sheep.WolfSheep` (its rules, its data collector) once, seeded, with
the paper's parameters on a 255 x 255 torus, and times the step loop apart from model construction.
Agent-steps = sum over steps of the living sheep + wolves at the start of each step.

    python run_mesa.py [--steps N | --quick] [--seed S] [--out FILE.json]
"""

import argparse
import json
import platform
import time

import mesa
from mesa.examples.advanced.wolf_sheep.agents import Sheep, Wolf
from mesa.examples.advanced.wolf_sheep.model import WolfSheep
from mesa.experimental.devs import ABMSimulator

GRID = 255
PARAMS = dict(
    width=GRID,
    height=GRID,  # the model always builds a torus (OrthogonalVonNeumannGrid(torus=True))
    initial_sheep=2500,
    initial_wolves=1250,
    grass=True,
    grass_regrowth_time=30,
    sheep_gain_from_food=4,
    wolf_gain_from_food=20,
    sheep_reproduce=0.04,
    wolf_reproduce=0.05,
)

# What differs from NetLogo's Wolf Sheep Predation, as read in the installed Mesa source.
NOTES = (
    "Mesa's own WolfSheep (`mesa.examples.advanced.wolf_sheep`), rules unchanged, its DataCollector on. "
    "Differences from NetLogo: animals hop to one of the 4 von Neumann neighbour cells of a torus grid "
    "instead of NetLogo's continuous walk (rt random 50, lt random 50, fd 1); the moves are not random: "
    "sheep pick a neighbour cell with no wolf, preferring grown grass (stay put if every neighbour has a "
    "wolf), wolves pick a neighbour cell holding sheep if any; offspring stay in the parent's cell "
    "(NetLogo: rt random-float 360 fd 1); reproduction is a probability per step (0.04/0.05, NetLogo's "
    "percent 4/5) and is skipped on the step an animal dies; initial energy is uniform real in "
    "[0, 2*gain) (NetLogo: integer random); grass regrows by a scheduled event exactly regrowth_time "
    "steps after being eaten instead of a per-patch countdown; each step the data collector also "
    "counts grown grass over all 65,025 patches."
)


def count(model, kind):
    # agents_by_type has no key for a type that has no agents yet; an extinct type keeps an empty set
    agents = model.agents_by_type.get(kind)
    return len(agents) if agents is not None else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="50 steps")
    ap.add_argument("--out", help="write the result as JSON here")
    args = ap.parse_args()
    steps = 50 if args.quick else args.steps

    t0 = time.perf_counter()
    simulator = ABMSimulator()  # the model needs one: grass regrowth is scheduled as events
    model = WolfSheep(seed=args.seed, simulator=simulator, **PARAMS)
    setup_s = time.perf_counter() - t0

    agent_steps = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        agent_steps += count(model, Sheep) + count(model, Wolf)
        simulator.run_for(1)  # one tick: model.step, then the grass regrowth events due this tick
    run_s = time.perf_counter() - t0

    result = {
        "tool": "mesa",
        "mesa_version": mesa.__version__,
        "python": platform.python_version(),
        "steps": steps,
        "seed": args.seed,
        "setup_s": setup_s,
        "run_s": run_s,
        "agent_steps": agent_steps,
        "agent_steps_per_s": agent_steps / run_s,
        "final_sheep": count(model, Sheep),
        "final_wolves": count(model, Wolf),
        "grid": GRID,
        "notes": NOTES,
    }
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
    print(
        f"mesa {result['mesa_version']}: {steps} steps, seed {args.seed}, setup {setup_s:.2f} s, "
        f"run {run_s:.2f} s, {agent_steps} agent-steps, {result['agent_steps_per_s']:,.0f} agent-steps/s, "
        f"final sheep {result['final_sheep']}, wolves {result['final_wolves']}"
    )


if __name__ == "__main__":
    main()
