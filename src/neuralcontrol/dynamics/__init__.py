"""Dynamical systems, one module per system with its costs, behind the small interfaces of :mod:`.base`
(discrete time) and :mod:`.continuous` (continuous time)."""

from .base import DiscreteTimeSystem, rollout
from .beverton_holt import BevertonHolt, harvest_benefit
from .inventory import DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period, holding_and_shortage
from .predator_prey import ABMState, PredatorPreyABM, j2_loss, reached_means
from .abm_rollout import ControlledRun, controlled_rollout, fit_linear_response
from .continuous import (ClosedLoop, ControlledVectorField, RK4Discretisation, Solution, euler_maruyama, rk4_step,
                         solve, solve_piecewise, stitch)
from .block_move import BlockMove, constant_control_trajectory, mechanical_work, terminal_error
from .lotka_volterra import Dosing, GeneralizedLotkaVolterra, GLVData, load_glv, treatment_cost
from .cubic import CubicVelocity, control_effort
from .kuramoto import (Graph, Kuramoto, LatticeInstance, PhaseEvaluation, TerminalPhaseLoss, critical_coupling,
                       evaluate_phases, order_parameter, sync_loss, two_phase_loss)

__all__ = ["DiscreteTimeSystem", "rollout", "BevertonHolt", "harvest_benefit",
           "DiscreteDemand", "SingleSourcing", "DualSourcing", "average_cost_per_period", "holding_and_shortage",
           "PredatorPreyABM", "ABMState", "reached_means", "j2_loss", "ControlledRun", "controlled_rollout",
           "fit_linear_response",
           "ControlledVectorField", "ClosedLoop", "Solution", "solve", "solve_piecewise", "stitch", "rk4_step",
           "RK4Discretisation", "euler_maruyama",
           "BlockMove", "constant_control_trajectory", "mechanical_work", "terminal_error",
           "GeneralizedLotkaVolterra", "Dosing", "treatment_cost", "GLVData", "load_glv", "CubicVelocity", "control_effort",
           "Graph", "Kuramoto", "critical_coupling", "order_parameter", "sync_loss", "two_phase_loss",
           "TerminalPhaseLoss", "PhaseEvaluation", "evaluate_phases", "LatticeInstance"]
