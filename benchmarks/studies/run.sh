#!/usr/bin/env bash
# On-demand: the seed-study engine's speed-up with local Dask workers. Runs the Beverton-Holt study (20 seeds, the
# book's own scale) into a fresh folder with 1 worker, then with 2 (one single-threaded worker per core), and
# checks that both give the same records as results/studies/. Not part of the tests.
#
#   bash benchmarks/studies/run.sh           # about 6 minutes on 2 cores
#   bash benchmarks/studies/run.sh --quick   # 4 seeds
#
# Writes results.json beside this script; the study's own output goes to results/run.log.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/../common.sh"
SEEDS=20
[ "${QUICK[*]:-}" = "--quick" ] && SEEDS=4
cd "$ROOT"
"$OURS_PY" "$HERE/run.py" --seeds "$SEEDS" --work "$PARTS_DIR" --out "$HERE/results.json" 2>>"$LOG"
