#!/usr/bin/env bash
# On-demand: the library's baselines against the plain numpy/scipy solutions a reader would write
# (benchmarks/plain/anchors.py): CDI Monte Carlo grid search, the Beverton-Holt Pontryagin sweep, the §4 system
# under a given control, the exact cost of a CDI policy, and relative value iteration. Both sides in one process,
# alternately, one thread; their answers are compared before a time is kept. Not part of the tests.
#
#   bash benchmarks/plain/run.sh           # about 2 minutes on 2 cores
#   bash benchmarks/plain/run.sh --quick   # one repetition each
#
# Writes results.json beside this script; stderr goes to results/run.log.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/../common.sh"
cd "$ROOT"
"$OURS_PY" "$HERE/run.py" --out "$HERE/results.json" "${QUICK[@]}" 2>>"$LOG"
