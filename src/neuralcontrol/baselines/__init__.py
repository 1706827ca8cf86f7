"""Baselines the learned controllers are measured against: optima (closed form, Pontryagin, direct, dynamic
programming), searches, the adjoint-gradient method and model predictive control."""

from .analytic import CUBIC_VELOCITY_PROBLEM, J10_OPTIMUM, cubic_velocity_optimum
from .adjoint_gradient import AGMResult, adjoint_gradient_method, evaluate_agm
from .direct import DirectResult, best_constant_control, direct_optimum
from .dual_sourcing_dp import DPResult, DualSourcingMDP, PolicyEvaluation, evaluate_policy, solve_average_cost
from .inventory import (
    BaseStockSolution,
    CDIGridResult,
    base_stock_cost,
    cdi_exact_grid,
    cdi_grid_search,
    dual_sourcing_mdp,
    optimal_base_stock,
    policy_costs,
    simulate_policy,
    single_sourcing_policy_cost,
    state_policy,
)
from .mpc import MPCResult, receding_horizon_mpc
from .pontryagin import SweepResult, beverton_holt_sweep
from .predator_prey import (ABMGradientCheck, RemovalEvaluation, RemovalGridResult, RemovalLoss, abm_gradient_check,
                            averaged_w, evaluate_removal, removal_grid_search)

__all__ = [
    "cubic_velocity_optimum", "J10_OPTIMUM", "CUBIC_VELOCITY_PROBLEM", "AGMResult", "adjoint_gradient_method", "evaluate_agm",
    "DirectResult", "direct_optimum", "best_constant_control", "SweepResult", "beverton_holt_sweep",
    "DualSourcingMDP", "DPResult", "PolicyEvaluation", "solve_average_cost", "evaluate_policy",
    "BaseStockSolution", "base_stock_cost", "optimal_base_stock", "single_sourcing_policy_cost", "CDIGridResult", "cdi_grid_search",
    "cdi_exact_grid", "dual_sourcing_mdp", "state_policy", "simulate_policy", "policy_costs",
    "MPCResult", "receding_horizon_mpc",
    "RemovalLoss", "averaged_w", "RemovalGridResult", "removal_grid_search", "ABMGradientCheck", "abm_gradient_check",
    "RemovalEvaluation", "evaluate_removal",
]
