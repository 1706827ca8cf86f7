"""neuralcontrol: the reproducible companion to Böttcher (2025), *Control of dynamical systems with
neural networks*. A flat public namespace over dynamics, controllers, baselines and training."""

from .baselines import (
    CUBIC_VELOCITY_PROBLEM,
    J10_OPTIMUM,
    cubic_velocity_optimum,
    AGMResult,
    adjoint_gradient_method,
    BaseStockSolution,
    CDIGridResult,
    DirectResult,
    DPResult,
    DualSourcingMDP,
    PolicyEvaluation,
    SweepResult,
    base_stock_cost,
    beverton_holt_sweep,
    cdi_grid_search,
    direct_optimum,
    dual_sourcing_mdp,
    evaluate_policy,
    optimal_base_stock,
    solve_average_cost,
    state_policy,
)
from .controllers import (
    NNC,
    NNCEnsemble,
    NODEC,
    BaseStockPolicy,
    BoundedInteger,
    CappedDualIndexPolicy,
    InitialInventory,
    ClampBound,
    FloorPositivePart,
    RemovalNNC,
    RoundSTE,
    SigmoidBound,
    floor_positive_part,
    mlp,
    removal_control,
    round_ste,
)
from .abm_control import ControlledRun, controlled_rollout, fit_linear_response, j2_loss, reached_means
from .costs import ContinuousCost, FiniteHorizonCost
from .dynamics import (
    BevertonHolt,
    DiscreteDemand,
    DiscreteTimeSystem,
    ABMState,
    BlockMove,
    ClosedLoop,
    ControlledVectorField,
    DualSourcing,
    GeneralizedLotkaVolterra,
    CubicVelocity,
    Graph,
    Kuramoto,
    critical_coupling,
    order_parameter,
    sync_loss,
    two_phase_loss,
    PredatorPreyABM,
    SingleSourcing,
    Solution,
    average_cost_per_period,
    constant_control_trajectory,
    harvest_benefit,
    rollout,
    solve,
)
from .plotting import COLORS, save_figure, use_book_style
from .results import PAPER_VALUES, Results, load_results, project_root, status_of, validate_record
from .training import TrainResult, default_device, load_checkpoint, seed_everything, train, trajectory_loss

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "DiscreteTimeSystem", "rollout", "BevertonHolt", "harvest_benefit",
    "DiscreteDemand", "SingleSourcing", "DualSourcing", "average_cost_per_period",
    "PredatorPreyABM", "ABMState", "RemovalNNC", "removal_control",
    "ControlledVectorField", "ClosedLoop", "Solution", "solve", "BlockMove", "constant_control_trajectory",
    "GeneralizedLotkaVolterra", "NODEC", "ContinuousCost",
    "CubicVelocity", "cubic_velocity_optimum", "J10_OPTIMUM", "CUBIC_VELOCITY_PROBLEM", "Graph", "Kuramoto", "critical_coupling", "order_parameter", "sync_loss", "two_phase_loss",
    "adjoint_gradient_method", "AGMResult",
    "fit_linear_response", "controlled_rollout", "ControlledRun", "reached_means", "j2_loss",
    "FiniteHorizonCost",
    "NNC", "NNCEnsemble", "mlp", "BaseStockPolicy", "CappedDualIndexPolicy", "InitialInventory", "SigmoidBound", "ClampBound", "FloorPositivePart", "RoundSTE", "BoundedInteger",
    "floor_positive_part", "round_ste",
    "beverton_holt_sweep", "SweepResult", "direct_optimum", "DirectResult",
    "BaseStockSolution", "base_stock_cost", "optimal_base_stock", "CDIGridResult", "cdi_grid_search",
    "DualSourcingMDP", "DPResult", "PolicyEvaluation", "solve_average_cost", "evaluate_policy",
    "dual_sourcing_mdp", "state_policy",
    "train", "trajectory_loss", "TrainResult", "seed_everything", "default_device", "load_checkpoint",
    "use_book_style", "save_figure", "COLORS",
    "PAPER_VALUES", "Results", "load_results", "project_root", "status_of", "validate_record",
]
