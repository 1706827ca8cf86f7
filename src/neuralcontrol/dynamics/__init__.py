"""Dynamical systems, one module per system, behind the small interface of :mod:`.base`."""

from .base import DiscreteTimeSystem, rollout
from .beverton_holt import BevertonHolt, harvest_benefit
from .inventory import DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period
from .predator_prey import ABMState, PredatorPreyABM
from .continuous import ClosedLoop, ControlledVectorField, Solution, solve
from .block_move import BlockMove, constant_control_trajectory
from .lotka_volterra import GeneralizedLotkaVolterra
from .cubic import CubicVelocity
from .kuramoto import Graph, Kuramoto, critical_coupling, order_parameter, sync_loss, two_phase_loss

__all__ = ["DiscreteTimeSystem", "rollout", "BevertonHolt", "harvest_benefit",
           "DiscreteDemand", "SingleSourcing", "DualSourcing", "average_cost_per_period",
           "PredatorPreyABM", "ABMState", "ControlledVectorField", "ClosedLoop", "Solution", "solve",
           "BlockMove", "constant_control_trajectory", "GeneralizedLotkaVolterra",
           "CubicVelocity", "Graph", "Kuramoto", "critical_coupling", "order_parameter", "sync_loss", "two_phase_loss"]
