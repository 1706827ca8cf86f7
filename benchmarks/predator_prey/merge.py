"""Merge mesa.json and ours.json (from run_mesa.py and run_ours.py) into results.json and results.md.

    python merge.py PARTS_DIR --out-dir . --wall-s SECONDS --command "bash run.sh ..."
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks/machine.py
from machine import LOAD_WARNING, cpu_model  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("parts")
    parser.add_argument("--out-dir", default=".")
    parser.add_argument("--wall-s", type=float, default=None)
    parser.add_argument("--command", default="")
    args = parser.parse_args()
    parts = Path(args.parts)
    mesa = json.loads((parts / "mesa.json").read_text())
    ours = json.loads((parts / "ours.json").read_text())
    load = os.getloadavg()[0]
    record = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "command": args.command,
              "wall_s": args.wall_s, "cpu": cpu_model(), "cpu_count": os.cpu_count(),
              "load_average_1min_at_end": load, "mesa": mesa, "ours": ours}
    out = Path(args.out_dir)
    (out / "results.json").write_text(json.dumps(record, indent=1) + "\n")

    s, b, e = ours["single"], ours["batch"], ours["epoch"]
    m = mesa["agent_steps_per_s"]
    lines = [
        "# Predator–prey ABM: Mesa against neuralcontrol",
        "",
        f"Measured {record['date']} on {record['cpu']} ({record['cpu_count']} cores), one thread each, "
        f"Mesa {mesa['mesa_version']} and neuralcontrol {ours['version']} (torch {ours['torch']}); "
        f"255 × 255 torus, 2500 prey and 1250 predators at the start. Command: `{args.command}`"
        + (f", {args.wall_s:.0f} s in all." if args.wall_s else "."),
        "",
        "| run | steps | wall time | agent-steps per second | against Mesa |",
        "| --- | ---: | ---: | ---: | ---: |",
        f"| Mesa's wolf–sheep model, one realisation | {mesa['steps']} | {mesa['run_s']:.1f} s | {m / 1e3:.0f}k | 1× |",
        f"| neuralcontrol, one realisation | {s['steps']} | {s['run_s']:.2f} s | {s['agent_steps_per_s'] / 1e6:.2f}M "
        f"| {s['agent_steps_per_s'] / m:.0f}× |",
        f"| neuralcontrol, {b['replicas']} realisations in one batch | {b['steps']} | {b['run_s']:.1f} s "
        f"| {b['agent_steps_per_s'] / 1e6:.2f}M | {b['agent_steps_per_s'] / m:.0f}× |",
        f"| neuralcontrol, one training epoch ({e['replicas']} realisations, surrogate gradient) | {e['steps']} "
        f"| {e['forward_s']:.1f} s + {e['backward_s']:.2f} s backward | — | — |",
        "",
        "Where a batched step's time goes (torch profiler, self CPU time, 20 steps of the batch):",
        "",
        "| operation | share | calls per step |",
        "| --- | ---: | ---: |",
    ]
    lines += [f"| `{p['op']}` | {100 * p['share']:.0f} % | {p['calls_per_step']:.0f} |" for p in ours["profile"]]
    lines += ["", "Mesa's rules are its own, not NetLogo's: " + mesa.get("notes", "")]
    if load > LOAD_WARNING:
        lines += ["", f"**The machine was loaded** (1-minute load average {load:.2f} at the end): timings are suspect."]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
