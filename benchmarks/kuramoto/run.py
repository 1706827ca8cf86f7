"""The Kuramoto scaling benchmark (see run.sh): NODEC and the AGM, every set-up, on 20 x 20 to 100 x 100
open lattices with the n = 2500 experiment's settings (T = 0.5, K = 0.1 K*, seed 1, target r(T) >= 0.9999).

    python run.py --out-dir . [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import torch
from tqdm import tqdm

import neuralcontrol
from neuralcontrol.book.sections import kuramoto as ku

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks/machine.py
from machine import LOAD_WARNING, cpu_model  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out-dir", default=".")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    sides = (20, 40) if args.quick else (20, 40, 50, 100)
    repeats, reference_repeats = (1, 1) if args.quick else (3, 1)
    start = time.perf_counter()
    rows = []
    for side in tqdm(sides, desc="lattices", file=sys.stderr):
        # the section's comparison on a side x side lattice, everything else as the section's Setup has it
        setup = ku.Setup(instance=dataclasses.replace(ku.Setup().instance, rows=side, cols=side), repeats=repeats,
                         reference_repeats=reference_repeats)
        comparison = ku.compare_methods(setup, ku.experiment(0, setup), reference_net=False)
        for row in comparison.table.to_dict("records"):
            rows.append({"n": setup.instance.n, **{k: (None if v != v else v) for k, v in row.items()}})
    wall = time.perf_counter() - start
    record = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "command": "bash benchmarks/kuramoto/run.sh" + (" --quick" if args.quick else ""),
              "wall_s": wall, "cpu": cpu_model(), "cpu_count": os.cpu_count(), "threads": 1,
              "load_average_1min_at_end": os.getloadavg()[0], "neuralcontrol": neuralcontrol.__version__,
              "torch": torch.__version__, "repeats": repeats, "reference_repeats": reference_repeats, "rows": rows}
    out = Path(args.out_dir)
    (out / "results.json").write_text(json.dumps(record, indent=1) + "\n")

    lines = [
        "# Kuramoto: NODEC against the adjoint-gradient method",
        "",
        f"Measured {record['date']} on {record['cpu']} ({record['cpu_count']} cores), one thread, neuralcontrol "
        f"{record['neuralcontrol']} (torch {record['torch']}); open square lattices, T = 0.5, K = 0.1 K*, each "
        f"method from its initial control to r(T) >= 0.9999 in one gradient step (forward, gradient, step, "
        f"forward). Median of {repeats} runs ({reference_repeats} for the reference set-up). "
        f"Command: `{record['command']}`, {wall:.0f} s in all.",
        "",
        "| n | method | set-up | wall time | forward evaluations | adjoint evaluations | r(T) | energy |",
        "| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        adjoint = "autograd" if r["adjoint evaluations"] is None else f"{int(r['adjoint evaluations'])}"
        lines.append(f"| {r['n']} | {r['method']} | {r['set-up']} | {r['wall (s)']:.3f} s | {r['forward evaluations']} "
                     f"| {adjoint} | {r['r(T)']:.6f} | {r['energy']:.1f} |")
    if record["load_average_1min_at_end"] > LOAD_WARNING:
        lines += ["", f"Load average at the end: {record['load_average_1min_at_end']:.2f}: other work shared the "
                  "CPU, so the times are upper bounds."]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
