"""What every benchmark records about the machine it ran on (imported by the benchmarks' scripts)."""

from __future__ import annotations

import platform
from pathlib import Path

LOAD_WARNING = 1.2  # 1-minute load average above which timings are suspect on this 2-core machine


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()
