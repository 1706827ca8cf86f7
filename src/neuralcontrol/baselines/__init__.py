"""Baselines the learned controllers are measured against."""

from .analytic import CUBIC_VELOCITY_PROBLEM, J10_OPTIMUM, cubic_velocity_optimum
from .adjoint_gradient import AGMResult, adjoint_gradient_method
from .direct import DirectResult, direct_optimum
from .dual_sourcing_dp import DPResult, DualSourcingMDP, PolicyEvaluation, evaluate_policy, solve_average_cost
from .inventory import (
    BaseStockSolution,
    CDIGridResult,
    base_stock_cost,
    cdi_grid_search,
    dual_sourcing_mdp,
    optimal_base_stock,
    state_policy,
)
from .pontryagin import SweepResult, beverton_holt_sweep

__all__ = [
    "cubic_velocity_optimum", "J10_OPTIMUM", "CUBIC_VELOCITY_PROBLEM", "AGMResult", "adjoint_gradient_method", "DirectResult", "direct_optimum", "SweepResult", "beverton_holt_sweep",
    "DualSourcingMDP", "DPResult", "PolicyEvaluation", "solve_average_cost", "evaluate_policy",
    "BaseStockSolution", "base_stock_cost", "optimal_base_stock", "CDIGridResult", "cdi_grid_search",
    "dual_sourcing_mdp", "state_policy",
]
