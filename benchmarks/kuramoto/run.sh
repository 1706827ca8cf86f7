#!/usr/bin/env bash
# On-demand speed benchmark: NODEC against the adjoint-gradient method on square lattices of Kuramoto
# oscillators (paper §3.3), n = 400, 1600, 2500 and 10 000, every integrator set-up, one thread. Not part
# of the tests. The anchor is the paper's reference code (asikist/nnc), which does not install here: its
# integrator choices are reproduced as the AGM's "reference" set-up and run in the same process.
#
#   bash benchmarks/kuramoto/run.sh           # full run (about 15 minutes on 2 cores)
#   bash benchmarks/kuramoto/run.sh --quick   # smoke run, n = 400 and 1600, one repetition
#
# Writes results.json and results.md beside this script; stderr goes to results/run.log.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/../common.sh"
cd "$HERE"
"$OURS_PY" run.py --out-dir "$HERE" "${QUICK[@]}" 2>>"$LOG"
