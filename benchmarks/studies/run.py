"""The engine's wall time with 1 and 2 local workers on one study; see run.sh."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from machine import cpu_model  # noqa: E402

from neuralcontrol.book import views  # noqa: E402
from neuralcontrol.book.studies import STUDIES  # noqa: E402
from neuralcontrol.studies import load_records, provenance, run_study  # noqa: E402

STUDY = "beverton_holt"


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--work", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    stored = views.records(STUDY).set_index("seed")
    runs = []
    for workers in (1, 2):
        folder = Path(args.work) / f"workers-{workers}"
        start = time.perf_counter()
        run_study(STUDIES[STUDY], folder, seeds=args.seeds, workers=workers, progress=False)
        wall = time.perf_counter() - start
        new = load_records(STUDY, folder).set_index("seed")
        same = bool(np.array_equal(new["gap"].to_numpy(), stored.loc[new.index, "gap"].to_numpy()))
        runs.append({"workers": workers, "seeds": args.seeds, "wall (s)": round(wall, 1),
                     "seconds of the seeds": round(float(new["wall_s"].sum()), 1), "same records as stored": same})
        print(f"{workers} worker(s): {wall:.1f} s", file=sys.stderr)
    for run in runs:
        run["speed-up"] = round(runs[0]["wall (s)"] / run["wall (s)"], 2)
    info = provenance()
    result = {"study": STUDY, "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "machine": {"cpu": cpu_model(), "cpu_count": os.cpu_count()}, "versions": info["versions"],
              "commit": info["commit"], "runs": runs}
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(runs, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
