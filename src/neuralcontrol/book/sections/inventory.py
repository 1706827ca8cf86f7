"""§2.3 of the paper: single and dual sourcing with NNCs against exact baselines (Figs. 5 and 6).

Two experiments, each a setup (every parameter: the instance, the network, its training, the evaluation) and
a function that runs it for one seed: :func:`single_sourcing` and :func:`dual_sourcing`. Both train with
:func:`train_nnc`; the optima they are scored against are computed once per setup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import pandas as pd
import torch
from torch import nn

from ..._checks import check_nonnegative_int, check_positive
from ...baselines import (BaseStockSolution, DPResult, DualSourcingMDP, dual_sourcing_mdp,
                          evaluate_policy, optimal_base_stock, single_sourcing_policy_cost, solve_average_cost,
                          state_policy)
from ...controllers import NNC, BoundedInteger, FloorPositivePart, InitialInventory, InventoryNNC
from ...dynamics import DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period, rollout
from ...training import TrainResult, cosine_schedule, seed_everything, train

__all__ = ["SingleSourcingSetup", "DualSourcingSetup", "SingleSourcingRun", "DualSourcingRun", "single_sourcing",
           "dual_sourcing", "single_sourcing_optimum", "dual_sourcing_optimum", "train_nnc", "policy_table",
           "PAPER_DEMAND", "stock_unit", "ScaledOrders"]


#: The paper's demand, D ~ U{0, 4} (§2.3): the default of the single-sourcing setup.
PAPER_DEMAND = DiscreteDemand.uniform(0, 4)


def stock_unit(lead_time: int, demand: DiscreteDemand) -> float:
    """The unit of stock the single-sourcing NNC works in: the mean demand over the ``l + 1`` periods an order
    covers, ``(l + 1) E[D]``, over the paper's (l = 0, U{0, 4}: 2).

    The network sees the state ``[I, pipeline]`` divided by the unit and its output is multiplied by it before
    the floor, so its weights are the same numbers whatever the demand's size: a demand c times larger (support
    and lead time alike) has the same network ordering c times more, and RMSprop's steps do not depend on the
    loss's scale. The paper's instance has the unit exactly 1 (its mean over itself), so the book's NNC is
    idinn's as it was.
    """
    lead_time = check_nonnegative_int(lead_time, "lead_time")
    if not isinstance(demand, DiscreteDemand):
        raise ValueError(f"demand must be a DiscreteDemand, got {type(demand).__name__}")
    if demand.mean <= 0:
        raise ValueError(f"demand must have a positive mean for the network's unit to follow from it, got "
                         f"{demand!r}; give the setup a unit")
    return (lead_time + 1) * demand.mean / PAPER_DEMAND.mean


class ScaledOrders(nn.Module):
    """An NNC output map in a unit of stock: ``output(unit * z)``, so that a network working in units of
    ``unit`` orders whole items (``FloorPositivePart`` after the scaling)."""

    def __init__(self, output: nn.Module, unit: float):
        super().__init__()
        self.output = output
        self.unit = check_positive(unit, "unit")

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.output(z * self.unit)

    def extra_repr(self) -> str:
        return f"unit={self.unit}"


@dataclass(frozen=True)
class SingleSourcingSetup:
    """Paper §2.3.1: l = 0, h = 5, b = 495, D ~ U{0, 4}; trained on T = 50 periods and M = 128 paths. Any lead
    time and any :class:`~neuralcontrol.DiscreteDemand` make another instance of the same recipe.

    The network is idinn's: one hidden layer of two CELUs, no bias on the output layer (the input
    layer's bias learns z*), the order ``floor(max(0, .))`` through the straight-through estimator;
    RMSprop with idinn's learning rates (3e-3 for the network, 0.1 for the initial inventory) at a constant
    rate, the kept model the one with the lowest training loss. It works in a unit of stock (``unit``; by
    default :func:`stock_unit`, the lead-time demand's mean over the paper's, so exactly 1 for the paper's
    instance): it sees the state in that unit and orders in it, so the recipe carries over to another demand
    size and lead time. The page scores it on ``eval_paths`` common paths of ``eval_periods`` periods drawn
    with ``eval_seed``.
    """

    holding_cost: float = 5.0  # h
    shortage_cost: float = 495.0  # b
    lead_time: int = 0  # l
    demand: DiscreteDemand = PAPER_DEMAND  # D
    hidden: tuple[int, ...] = (2,)
    unit: float | None = None  # the network's unit of stock; None: stock_unit(lead_time, demand)
    periods: int = 50  # T
    paths: int = 128  # M
    epochs: int = 2000
    lr: float = 3e-3
    initial_lr: float = 0.1
    optimizer: str = "rmsprop"
    cosine_decay: bool = False  # True: the learning rate decays along a cosine to lr_floor x lr
    lr_floor: float = 0.01
    validate_every: int | None = None  # None: no exact validation, the kept model has the lowest training loss
    eval_periods: int = 2000
    eval_paths: int = 256
    eval_seed: int = 2023

    def __post_init__(self):
        check_nonnegative_int(self.lead_time, "lead_time")
        if not isinstance(self.demand, DiscreteDemand):
            raise ValueError(f"demand must be a DiscreteDemand, got {type(self.demand).__name__}")
        if self.unit is not None:
            check_positive(self.unit, "unit")
        else:
            stock_unit(self.lead_time, self.demand)  # a demand of mean 0 has no unit: refused here

    @property
    def system(self) -> SingleSourcing:
        return SingleSourcing(self.holding_cost, self.shortage_cost, self.lead_time)

    @property
    def network_unit(self) -> float:
        """``unit``, or :func:`stock_unit` of the lead time and the demand where it is None."""
        return stock_unit(self.lead_time, self.demand) if self.unit is None else float(self.unit)

    def model(self) -> InventoryNNC:
        system, unit = self.system, self.network_unit
        output = FloorPositivePart()
        if unit != 1.0:  # in unit 1 (the paper's instance) the network is idinn's, without the identity scaling
            output = ScaledOrders(output, unit)
        policy = NNC(1, n_states=system.n_states, closed_loop=True, hidden=self.hidden, activation=nn.CELU,
                     output=output, output_bias=False, state_scale=unit)
        return InventoryNNC(policy, InitialInventory(system.n_states, value=0.0))


@dataclass(frozen=True)
class DualSourcingSetup:
    """Paper §2.3.2: h = 5, b = 495, c_r = 0, c_e = 20, l_r = 2, l_e = 0, D ~ U{0, 4}.

    The network has the paper's seven hidden CELU layers (128, 64, 32, 16, 8, 4, 2); the training
    settings are this book's (see the section): orthogonal weights with gain sqrt(2) and zero biases,
    the output biases set so that the untrained orders are ``initial_orders`` (regular, expedited),
    Adam with a cosine learning-rate decay to 1%, and the kept model chosen by its exact cost, computed on the
    DP's truncation (orders in ``0..max_order``) every ``validate_every`` epochs. The page compares the
    policies on ``test_paths`` common paths of ``test_periods`` periods (drawn with ``test_seed``) from
    ``I_0 = test_initial_inventory``, and searches the capped dual index grid ``cdi_...`` by simulation on
    ``cdi_paths`` common paths and exactly.
    """

    holding_cost: float = 5.0  # h
    shortage_cost: float = 495.0  # b
    regular_order_cost: float = 0.0  # c_r
    expedited_order_cost: float = 20.0  # c_e
    lead_time_regular: int = 2  # l_r
    lead_time_expedited: int = 0  # l_e
    demand_low: int = 0
    demand_high: int = 4
    hidden: tuple[int, ...] = (128, 64, 32, 16, 8, 4, 2)
    max_order: int = 8
    state_scale: float = 10.0
    initial_inventory: float = 6.0
    initial_orders: tuple[float, float] = (2.5, 0.5)
    weight_gain: float = math.sqrt(2)
    periods: int = 50  # T
    paths: int = 256  # M
    epochs: int = 4000
    lr: float = 3e-3
    initial_lr: float = 0.1
    optimizer: str = "adam"
    cosine_decay: bool = True  # the learning rate decays along a cosine to lr_floor x lr (nc.cosine_schedule)
    lr_floor: float = 0.01
    validate_every: int | None = 10  # the kept model is the one with the lowest exact cost at these epochs
    test_periods: int = 1000
    test_paths: int = 500
    test_seed: int = 500
    test_initial_inventory: int = 4
    cdi_expedited_levels: range = range(0, 9)  # S_e
    cdi_regular_levels: range = range(5, 17)  # S_r
    cdi_regular_caps: range = range(0, 9)  # cap
    cdi_periods: int = 1000
    cdi_warmup: int = 100
    cdi_paths: int = 16
    cdi_seed: int = 0

    @property
    def system(self) -> DualSourcing:
        return DualSourcing(self.holding_cost, self.shortage_cost, self.regular_order_cost,
                            self.expedited_order_cost, self.lead_time_regular, self.lead_time_expedited)

    @property
    def demand(self) -> DiscreteDemand:
        return DiscreteDemand.uniform(self.demand_low, self.demand_high)

    def mdp(self) -> DualSourcingMDP:
        """The exact model of the instance, each order in ``0..max_order`` (the network's action set)."""
        return dual_sourcing_mdp(self.system, self.demand, max_order=self.max_order)

    def cdi_grid(self) -> dict[str, range]:
        """The capped dual index grid, as :func:`neuralcontrol.cdi_grid_search` takes it."""
        return dict(expedited_levels=self.cdi_expedited_levels, regular_levels=self.cdi_regular_levels,
                    regular_caps=self.cdi_regular_caps)

    def model(self) -> InventoryNNC:
        system = self.system
        output = BoundedInteger(self.max_order)
        policy = NNC(2, n_states=system.n_states, closed_loop=True, hidden=self.hidden, activation=nn.CELU,
                     output=output, state_scale=self.state_scale)
        layers = [layer for layer in policy.net if isinstance(layer, nn.Linear)]
        with torch.no_grad():
            for layer in layers:
                nn.init.orthogonal_(layer.weight, gain=self.weight_gain)
                nn.init.zeros_(layer.bias)
            layers[-1].bias.copy_(torch.tensor([output.logit(q) for q in self.initial_orders]))
        return InventoryNNC(policy, InitialInventory(system.n_states, value=self.initial_inventory))


def train_nnc(setup: SingleSourcingSetup | DualSourcingSetup, seed: int = 0, progress: bool = False) -> TrainResult:
    """Minimise J3 (the paper's Eq. (20)) on fresh demand paths every epoch. The kept model is the one with the
    lowest training loss or, with ``setup.validate_every``, the lowest exact long-run cost at those epochs."""
    system, demand = setup.system, setup.demand
    seed_everything(seed)
    model = setup.model()
    generator = torch.Generator().manual_seed(seed)

    def loss(model: InventoryNNC, epoch: int) -> torch.Tensor:  # J3 on M paths of T periods
        D = demand.sample((setup.periods, setup.paths, 1), generator=generator)
        x, u = rollout(system, model.initial(setup.paths), setup.periods, controller=model, w=D)
        return average_cost_per_period(system, x, u).mean()

    exact = {}
    if setup.validate_every is not None:  # score the current policy by its exact long-run cost
        mdp = setup.mdp()
        exact = dict(validate=lambda model: evaluate_policy(mdp, state_policy(system, model)).average_cost,
                     validate_every=setup.validate_every)

    groups = [{"params": model.policy.parameters()},
              {"params": model.initial.parameters(), "lr": setup.initial_lr}]
    schedule = cosine_schedule(setup.epochs, setup.lr_floor) if setup.cosine_decay else None
    return train(model, loss, epochs=setup.epochs, lr=setup.lr, optimizer=setup.optimizer, parameters=groups,
                 lr_lambda=schedule, seed=seed, progress=progress, description="sourcing NNC", **exact)


# --- the two experiments ----------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def single_sourcing_optimum(setup: SingleSourcingSetup) -> BaseStockSolution:
    """The optimal base-stock level ``z*`` and its exact cost per period (the same for every seed)."""
    return optimal_base_stock(setup.system, setup.demand)


@dataclass(frozen=True)
class SingleSourcingRun:
    """One seed of the single-sourcing experiment: the training (``fit``, whose ``best_model`` is the policy),
    the rounded learned initial state ``start`` and the policy's ``exact_cost`` from it (None where the learned
    orders let the inventory grow without bound, so that it has no finite long-run cost), and the ``optimum``."""

    setup: SingleSourcingSetup = field(repr=False)
    fit: TrainResult = field(repr=False)
    start: torch.Tensor
    exact_cost: float | None
    optimum: float

    @property
    def policy(self) -> InventoryNNC:
        return self.fit.best_model

    def values(self) -> dict[str, float]:
        """What the seed study records: the exact cost, its relative gap to the optimum, whether the inventory
        stays bounded (1.0, or 0.0 with only ``best_epoch``) and the epoch of the kept model."""
        if self.exact_cost is None:
            return {"bounded": 0.0, "best_epoch": self.fit.best_epoch}
        return {"exact_cost": self.exact_cost, "gap": (self.exact_cost - self.optimum) / self.optimum,
                "bounded": 1.0, "best_epoch": self.fit.best_epoch}


def single_sourcing(seed: int = 0, setup: SingleSourcingSetup = SingleSourcingSetup()) -> SingleSourcingRun:
    """Fig. 5 for one seed: the NNC trained from ``seed``, its policy valued exactly from its learned start."""
    fit = train_nnc(setup, seed)
    start = fit.best_model.initial(1).detach()[0].round()
    try:
        cost = single_sourcing_policy_cost(setup.system, setup.demand, fit.best_model, start)
    except ValueError:  # the learned orders let the inventory grow without bound: no finite long-run cost
        cost = None
    return SingleSourcingRun(setup, fit, start, cost, single_sourcing_optimum(setup).cost)


@lru_cache(maxsize=None)
def dual_sourcing_optimum(setup: DualSourcingSetup) -> DPResult:
    """The optimal average cost ``g*`` by relative value iteration on ``setup.mdp()`` (the same for every seed)."""
    return solve_average_cost(setup.mdp())


@dataclass(frozen=True)
class DualSourcingRun:
    """One seed of the dual-sourcing experiment: the training (``fit``; its ``best_loss`` is the exact long-run
    cost of the kept policy, ``best_model``) and the DP ``optimum`` g*."""

    setup: DualSourcingSetup = field(repr=False)
    fit: TrainResult = field(repr=False)
    optimum: float

    @property
    def policy(self) -> InventoryNNC:
        return self.fit.best_model

    def values(self) -> dict[str, float]:
        """What the seed study records: the kept policy's exact cost, its relative gap to g*, and its epoch."""
        cost = self.fit.best_loss
        return {"exact_cost": cost, "gap": (cost - self.optimum) / self.optimum, "best_epoch": self.fit.best_epoch}


def dual_sourcing(seed: int = 0, setup: DualSourcingSetup = DualSourcingSetup()) -> DualSourcingRun:
    """Fig. 6 for one seed: the NNC trained from ``seed``, kept at its lowest exact cost, against g*."""
    fit = train_nnc(setup, seed)
    return DualSourcingRun(setup, fit, dual_sourcing_optimum(setup).average_cost)


# --- the single-sourcing policy against the base-stock policy -----------------------------------------------

def policy_table(policy, system: SingleSourcing, inventory: range, level: int) -> pd.DataFrame:
    """The learned order and the base-stock order ``max(0, z - I)`` at each inventory level (l = 0)."""
    I = torch.tensor(list(inventory), dtype=torch.float32).reshape(-1, 1)
    with torch.no_grad():
        q = policy(0, I)[:, 0]
    return pd.DataFrame({"I": list(inventory), "NNC order": q.int().tolist(),
                         "base-stock order": torch.relu(level - I[:, 0]).int().tolist()}).set_index("I")
