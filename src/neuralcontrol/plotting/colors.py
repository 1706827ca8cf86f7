"""Colours named by role, so every figure draws the optimum, the learned controller, a baseline and a reference
alike."""

__all__ = ["COLORS"]

#: Each role's colour in every figure (the optimum, the learned controller (NNC or NODEC), a baseline method, and
#: a reference such as a target, a bound or a sample of paths).
COLORS = {
    "optimum": "#000000",
    "nnc": "#d62728",
    "baseline": "#1f77b4",
    "reference": "#7f7f7f",
}
