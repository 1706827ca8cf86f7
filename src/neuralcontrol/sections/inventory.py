"""§2.3 of the paper: single and dual sourcing with NNCs against exact baselines (Figs. 5 and 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..baselines import CDIGridResult, dual_sourcing_mdp, evaluate_policy, state_policy
from ..controllers import NNC, BoundedInteger, FloorPositivePart, InitialInventory, InventoryNNC
from ..dynamics import DiscreteDemand, DualSourcing, SingleSourcing, average_cost_per_period, rollout
from ..plotting import COLORS
from ..training import TrainResult, seed_everything, train

__all__ = ["SingleSourcingSetup", "DualSourcingSetup", "train_nnc", "policy_table", "exact_grid_table",
           "plot_single_sourcing", "plot_orders"]


@dataclass(frozen=True)
class SingleSourcingSetup:
    """Paper §2.3.1: l = 0, h = 5, b = 495, D ~ U{0, 4}; trained on T = 50 periods and M = 128 paths.

    The network is idinn's: one hidden layer of two CELUs, no bias on the output layer (the input
    layer's bias learns z*), the order ``floor(max(0, .))`` through the straight-through estimator;
    RMSprop with idinn's learning rates (3e-3 for the network, 0.1 for the initial inventory).
    """

    holding_cost: float = 5.0
    shortage_cost: float = 495.0
    lead_time: int = 0
    demand_low: int = 0
    demand_high: int = 4
    periods: int = 50
    paths: int = 128
    epochs: int = 2000
    lr: float = 3e-3
    initial_lr: float = 0.1
    optimizer: str = "rmsprop"
    hidden: tuple[int, ...] = (2,)

    @property
    def system(self) -> SingleSourcing:
        return SingleSourcing(self.holding_cost, self.shortage_cost, self.lead_time)

    @property
    def demand(self) -> DiscreteDemand:
        return DiscreteDemand.uniform(self.demand_low, self.demand_high)

    def model(self) -> InventoryNNC:
        system = self.system
        policy = NNC(1, n_states=system.n_states, closed_loop=True, hidden=self.hidden, activation=nn.CELU,
                     output=FloorPositivePart(), output_bias=False)
        return InventoryNNC(policy, InitialInventory(system.n_states, value=0.0))


@dataclass(frozen=True)
class DualSourcingSetup:
    """Paper §2.3.2: h = 5, b = 495, c_r = 0, c_e = 20, l_r = 2, l_e = 0, D ~ U{0, 4}.

    The network has the paper's seven hidden CELU layers (128, 64, 32, 16, 8, 4, 2); the training
    settings are this book's (see the section): orthogonal weights with gain sqrt(2) and zero biases,
    the output biases set so that the untrained orders are ``initial_orders`` (regular, expedited),
    Adam with a cosine learning-rate decay to 1%, and the kept model chosen by its exact cost.
    """

    holding_cost: float = 5.0
    shortage_cost: float = 495.0
    regular_order_cost: float = 0.0
    expedited_order_cost: float = 20.0
    lead_time_regular: int = 2
    lead_time_expedited: int = 0
    demand_low: int = 0
    demand_high: int = 4
    hidden: tuple[int, ...] = (128, 64, 32, 16, 8, 4, 2)
    max_order: int = 8
    state_scale: float = 10.0
    initial_inventory: float = 6.0
    initial_orders: tuple[float, float] = (2.5, 0.5)
    weight_gain: float = math.sqrt(2)
    periods: int = 50
    paths: int = 256
    epochs: int = 4000
    lr: float = 3e-3
    initial_lr: float = 0.1
    optimizer: str = "adam"
    cosine_decay: bool = True
    validate_every: int = 10  # the kept model is the one with the lowest exact cost at these epochs

    @property
    def system(self) -> DualSourcing:
        return DualSourcing(self.holding_cost, self.shortage_cost, self.regular_order_cost,
                            self.expedited_order_cost, self.lead_time_regular, self.lead_time_expedited)

    @property
    def demand(self) -> DiscreteDemand:
        return DiscreteDemand.uniform(self.demand_low, self.demand_high)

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

    def lr_lambda(self, epoch: int) -> float:
        """Cosine decay from 1 to 0.01 over the epochs (constant 1 without ``cosine_decay``)."""
        if not self.cosine_decay:
            return 1.0
        return 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * epoch / self.epochs))


def train_nnc(setup, seed: int = 0, progress: bool = False) -> TrainResult:
    """Minimise J3 (the paper's Eq. (20)) on fresh demand paths every epoch; the best model is kept."""
    system, demand = setup.system, setup.demand
    seed_everything(seed)
    model = setup.model()
    generator = torch.Generator().manual_seed(seed)

    def loss(model: InventoryNNC, epoch: int) -> torch.Tensor:
        D = demand.sample((setup.periods, setup.paths, 1), generator=generator)
        x, u = rollout(system, model.initial(setup.paths), setup.periods, controller=model, w=D)
        return average_cost_per_period(system, x, u).mean()

    validate = None
    if isinstance(system, DualSourcing):
        mdp = dual_sourcing_mdp(system, demand, max_order=setup.max_order)

        def validate(model: InventoryNNC) -> float:  # the exact long-run cost of the current policy
            return evaluate_policy(mdp, state_policy(system, model)).average_cost

    groups = [{"params": model.policy.parameters()},
              {"params": model.initial.parameters(), "lr": setup.initial_lr}]
    return train(model, loss, epochs=setup.epochs, lr=setup.lr, optimizer=setup.optimizer, parameters=groups,
                 seed=seed, progress=progress, description="sourcing NNC",
                 lr_lambda=getattr(setup, "lr_lambda", None), validate=validate,
                 validate_every=getattr(setup, "validate_every", 25))


def policy_table(policy, system: SingleSourcing, inventory: range, level: int) -> pd.DataFrame:
    """The learned order and the base-stock order ``max(0, z - I)`` at each inventory level (l = 0)."""
    I = torch.tensor(list(inventory), dtype=torch.float32).reshape(-1, 1)
    with torch.no_grad():
        q = policy(0, I)[:, 0]
    return pd.DataFrame({"I": list(inventory), "NNC order": q.int().tolist(),
                         "base-stock order": torch.relu(level - I[:, 0]).int().tolist()}).set_index("I")


def exact_grid_table(result: CDIGridResult) -> pd.DataFrame:
    """The exact CDI grid (:func:`neuralcontrol.cdi_exact_grid`) as a table, best point first."""
    table = pd.DataFrame(result.parameters, columns=["S_e", "S_r", "cap"])
    table["exact cost"] = result.costs
    return table.sort_values("exact cost", kind="stable").reset_index(drop=True)


def plot_single_sourcing(history: list[float], optimum: float, inventory: np.ndarray, orders: np.ndarray) -> plt.Figure:
    """Fig. 5: (a) cost per period against epochs with the optimum, (b) orders and inventory of one path."""
    fig, (ax_a, ax_b) = plt.subplots(1, 2)
    ax_a.plot(np.arange(1, len(history) + 1), history, color=COLORS["nnc"], lw=1, label="NNC (training loss)")
    ax_a.axhline(optimum, color=COLORS["optimum"], ls="--", label=f"base-stock optimum {optimum:g}")
    ax_a.set(xscale="log", yscale="log", xlabel="epoch", ylabel="cost per period", title="(a)")
    ax_a.legend()
    k = np.arange(len(orders))
    ax_b.step(k, orders, where="post", color=COLORS["optimum"], label="order $q_k$")
    ax_b.plot(np.arange(len(inventory)), inventory, color=COLORS["baseline"], ls="--", label="inventory $I_k$")
    ax_b.set(xlabel="period $k$", ylabel="units", title="(b)")
    ax_b.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # beside the panel: the path fills it
    fig.tight_layout()
    return fig


def plot_orders(orders: dict[str, np.ndarray], periods: int = 100) -> plt.Figure:
    """Fig. 6: (a) regular and (b) expedited orders over time for each policy."""
    fig, axes = plt.subplots(1, 2)
    colors = {"NNC": COLORS["nnc"], "CDI": COLORS["baseline"], "DP": COLORS["optimum"]}
    for name, u in orders.items():
        for ax, j in zip(axes, (0, 1)):
            ax.step(np.arange(periods), u[:periods, j], where="post", color=colors.get(name), lw=1.2,
                    alpha=0.85, label=name)
    axes[0].set(xlabel="period $k$", ylabel="regular order $q^r_k$", title="(a)")
    axes[1].set(xlabel="period $k$", ylabel="expedited order $q^e_k$", title="(b)")
    axes[0].legend()
    fig.tight_layout()
    return fig
