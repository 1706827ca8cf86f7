"""What every benchmark records about the machine it ran on (imported by the benchmarks' scripts)."""

from __future__ import annotations

from neuralcontrol.studies import cpu_model  # noqa: F401  one home: the seed studies record it too

LOAD_WARNING = 1.2  # 1-minute load average above which timings are suspect on this 2-core machine
