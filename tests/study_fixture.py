"""A tiny study for the engine's tests (tests/test_studies.py): each seed sleeps, then returns numbers that are
a pure function of the seed, so a rerun, a retried task or a resumed command must store exactly these."""

import os
import time

from neuralcontrol.studies import Study


def values(seed: int) -> dict:
    return {"value": 0.5 * seed, "square": float(seed * seed), "pair": [float(seed), 1.0]}


def run_tiny(seed: int) -> dict:
    time.sleep(0.2)
    return values(seed)


def run_slow(seed: int) -> dict:
    time.sleep(1.5)
    return values(seed)


TINY = Study("tiny", run_tiny, seeds=6, depends=("studies",), headline="value", within=lambda v: v["value"] < 2,
             claim="value below 2", section="none")
SLOW = Study("slow", run_slow, seeds=8, depends=("studies",), headline="value", within=lambda v: v["value"] < 2,
             claim="value below 2", section="none")


def run_failing(seed: int) -> dict:
    """Seed 2 raises while the file named by STUDY_FIXTURE_FAIL exists (the workers inherit the variable)."""
    flag = os.environ.get("STUDY_FIXTURE_FAIL")
    if seed == 2 and flag and os.path.exists(flag):
        raise RuntimeError("seed 2 diverged")
    return values(seed)


FAILING = Study("failing", run_failing, seeds=4, depends=("studies",))
