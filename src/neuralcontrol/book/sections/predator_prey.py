"""§2.2 of the paper: a predator–prey ABM under a two-parameter NNC (Figs. 3 and 4)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Optional

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from ...baselines.predator_prey import ABMGradientCheck, Reached, RemovalGridResult, RemovalLoss, averaged_w
from ...controllers.removal import RemovalNNC, removal_control
from ...dynamics.abm_rollout import controlled_rollout, fit_linear_response
from ...dynamics.predator_prey import REPLICA, ABMState, PredatorPreyABM, reached_means
from ..style import COLORS
from ...training import TrainResult, cosine_schedule, train

__all__ = ["Setup", "Calibration", "calibration", "UnseenInstances", "unseen_instances", "PredatorPreyRun",
           "experiment", "free_run", "steady_state", "rule_comparison", "gradient_table", "Evaluation", "evaluate",
           "plot_snapshot", "plot_realisation", "plot_training", "plot_loss_surface"]

PREY, PREDATORS, RICH = 0, 1, 2


@dataclass(frozen=True)
class Setup:
    """The paper's instance (Fig. 4's caption), NetLogo's Wolf Sheep Predation scaled to 255 x 255, and this
    book's training and test of the NNC on it.

    ``prey_reproduce`` / ``predator_reproduce`` follow NetLogo (4 % prey, 5 % predators), not the
    paper's swapped alpha subscripts. ``free_steps`` steps run free, ``controlled_steps`` under
    control (T = 2000 in all); J2 is taken over the last ``last`` = T' steps.
    """

    # the instance
    L: int = 255
    initial_prey: int = 2500
    initial_predators: int = 1250
    prey_gain: float = 4.0          # kappa_1
    predator_gain: float = 20.0     # kappa_2
    prey_reproduce: float = 4.0     # percent per step (NetLogo's sheep-reproduce)
    predator_reproduce: float = 5.0  # percent per step (NetLogo's wolf-reproduce)
    regrowth_time: int = 30         # tau
    rich_fraction: float = 0.5
    walk: str = "heading"
    drift: float = 0.0
    free_steps: int = 1000
    controlled_steps: int = 1000
    last: int = 100                 # T'
    # the goal, relative to the free steady state, and the paper's numbers for its own model
    prey_factor: float = 1.1        # b* = 1.1 x the free steady state
    predator_factor: float = 0.5    # c* = 0.5 x the free steady state
    paper_targets: tuple[float, float] = (4575.0, 948.0)
    paper_w: tuple[float, float] = (0.0083, 0.0047)
    # the training set: free realisations, their states at the onset forked in every epoch
    train_replicas: int = 8
    train_seed: int = 0
    fit_start: int = 300            # the response A is fitted to the free run's steps fit_start..free_steps
    # the training: Adam with short memories, a cosine decay of the rate to lr_floor x lr, and the controller
    # the mean w over the last average_last epochs
    w0: tuple[float, float] = (0.005, 0.005)
    epochs: int = 30
    lr: float = 0.05
    lr_floor: float = 0.1
    betas: tuple[float, float] = (0.5, 0.9)
    average_last: int = 10
    # the test: fresh realisations, run free, then controlled from the same onset states
    test_instances: int = 50
    test_seed: int = 2025

    def abm(self, device: Optional[torch.device | str] = None, **overrides) -> PredatorPreyABM:
        s = replace(self, **overrides) if overrides else self
        return PredatorPreyABM(
            s.L, initial_prey=s.initial_prey, initial_predators=s.initial_predators,
            prey_gain=s.prey_gain, predator_gain=s.predator_gain, prey_reproduce=s.prey_reproduce,
            predator_reproduce=s.predator_reproduce, regrowth_time=s.regrowth_time,
            rich_fraction=s.rich_fraction, walk=s.walk, drift=s.drift, device=device)

    def targets(self, free_means: torch.Tensor) -> torch.Tensor:
        """``(b*, c*)`` relative to a free steady state ``(b, c)``."""
        return torch.tensor([self.prey_factor * float(free_means[0]), self.predator_factor * float(free_means[1])],
                            dtype=torch.float64)


def free_run(abm: PredatorPreyABM, steps: int, replicas: int, seed: int) -> tuple[ABMState, torch.Tensor]:
    """``replicas`` free realisations: the state after ``steps`` and the counts ``(steps+1, replicas, 3)``."""
    state = abm.init(replicas, seed)
    return state, abm.run(state, steps)


def steady_state(counts: torch.Tensor, last: int = 100) -> torch.Tensor:
    """Each replica's mean prey and predators over the last ``last`` steps (steps 901..1000 of a
    1000-step run): ``(replicas, 2)`` float64."""
    return counts[-last:, :, :2].double().mean(0)


@dataclass(frozen=True)
class Calibration:
    """What every seed of the experiment shares: the ABM, the free run of the training realisations (``bank``,
    their states at the onset, and their ``free_counts``), its steady state ``free_mean`` ``(2,)``, the linear
    response ``A`` fitted to it and the targets ``(b*, c*)``."""

    abm: PredatorPreyABM
    bank: ABMState
    free_counts: torch.Tensor
    free_mean: torch.Tensor
    A: torch.Tensor
    targets: torch.Tensor


@lru_cache(maxsize=None)
def calibration(setup: Setup) -> Calibration:
    """The training realisations' free run, its steady state, the surrogate ``A`` and the targets (once per setup)."""
    abm = setup.abm()
    bank, free_counts = free_run(abm, setup.free_steps, replicas=setup.train_replicas, seed=setup.train_seed)
    A = fit_linear_response(free_counts, start=setup.fit_start)
    free_mean = steady_state(free_counts, setup.last).mean(0)
    return Calibration(abm, bank, free_counts, free_mean, A, setup.targets(free_mean))


@dataclass(frozen=True)
class UnseenInstances:
    """The test realisations, run free: their counts (steps 0..free_steps) and their states at the onset."""

    free_counts: torch.Tensor
    onset: ABMState


@lru_cache(maxsize=None)
def unseen_instances(setup: Setup) -> UnseenInstances:
    """``setup.test_instances`` fresh realisations (seed ``setup.test_seed``) run free in one batch (once per setup)."""
    onset, free_counts = free_run(calibration(setup).abm, setup.free_steps, setup.test_instances, setup.test_seed)
    return UnseenInstances(free_counts, onset)


@dataclass
class PredatorPreyRun:
    """One seed of the experiment: the training (``fit``; ``reached``, per epoch ``(prey, predators, w1, w2)``),
    the controller ``w`` (the mean of the last epochs' ``w``), its test on the unseen instances and the free
    steady state the test is measured against."""

    fit: TrainResult
    reached: list[Reached]
    w: tuple[float, float]
    evaluation: Evaluation
    free_mean: torch.Tensor

    def values(self) -> dict[str, float]:
        """What the seed study records."""
        test = self.evaluation.summary().loc["trained NNC"]
        return {"w1": self.w[0], "w2": self.w[1], "J2_best": self.fit.best_loss, "test_prey": float(test["prey"]),
                "test_predators": float(test["predators"]),
                "test_prey_ratio": float(test["prey"]) / float(self.free_mean[0]),
                "test_predators_ratio": float(test["predators"]) / float(self.free_mean[1])}


def experiment(seed: int = 0, setup: Setup = Setup()) -> PredatorPreyRun:
    """Train the NNC of Eq. (11) with ``seed`` (it draws every epoch's realisations) and test it on the unseen
    instances."""
    free = calibration(setup)  # the training realisations' free run, the surrogate A and the targets
    model = RemovalNNC(setup.w0)  # Eq. (11): u = -(floor(max(0, b w1)), floor(max(0, c w2)))
    # J2 of Eq. (8): each epoch forks the training states at the onset under a fresh seed and controls them
    loss = RemovalLoss(free.abm, free.bank, free.A, free.targets, steps=setup.controlled_steps, last=setup.last,
                       seed=seed)
    fit = train(model, loss, epochs=setup.epochs, lr=setup.lr, seed=seed, progress=False,
                optimizer_kwargs={"betas": setup.betas}, lr_lambda=cosine_schedule(setup.epochs, setup.lr_floor),
                description="ABM NNC")
    reached = loss.record(len(fit.history))  # per epoch: the reached prey and predators, and the w
    w = averaged_w(reached, setup.average_last)  # the controller: the mean w of the last epochs
    test = evaluate(setup, {"trained NNC": w})  # from the unseen instances' states at the onset
    return PredatorPreyRun(fit, reached, w, test, free.free_mean)


def rule_comparison(setup: Setup, variants: dict[str, dict], replicas: int, seed: int,
                    device=None) -> pd.DataFrame:
    """Free steady state (mean over replicas of steps 901..1000, with the spread over replicas) for
    rule variants given as overrides of ``setup``."""
    rows = []
    for name, overrides in variants.items():
        _, counts = free_run(setup.abm(device, **overrides), setup.free_steps, replicas, seed)
        means = steady_state(counts, setup.last)
        rows.append({"rules": name, "prey": float(means[:, 0].mean()), "prey sd": float(means[:, 0].std()),
                     "predators": float(means[:, 1].mean()), "predators sd": float(means[:, 1].std()),
                     "fewest predators": int(counts[:, :, PREDATORS].min())})
    return pd.DataFrame(rows).set_index("rules")


def gradient_table(check: ABMGradientCheck) -> pd.DataFrame:
    """The gradient check as a table: one row per estimate, its two components and, for a surrogate, its
    cosine with the finite differences; ``attrs`` holds the response of the reached state and its s.e."""
    rows = {"finite differences": check.finite_differences.tolist(),
            "finite differences (s.e.)": check.finite_differences_se.tolist()}
    rows.update({name: g.tolist() for name, g in check.surrogate.items()})
    table = pd.DataFrame(rows, index=["dJ2/dw1", "dJ2/dw2"]).T
    table["cosine with finite differences"] = [check.cosine(name) if name in check.surrogate else float("nan")
                                               for name in table.index]
    index, columns = ["d/dw1", "d/dw2"], ["prey", "predators"]
    table.attrs["response"] = pd.DataFrame(check.response, index=index, columns=columns)
    table.attrs["response s.e."] = pd.DataFrame(check.response_se, index=index, columns=columns)
    return table


@dataclass
class Evaluation:
    """Fresh instances: the free counts (steps 0..1000), the state at the onset, and for each
    controller its controlled counts (steps 1000..2000) and reached means ``(instances, 2)``."""

    free_counts: torch.Tensor
    onset: ABMState
    controlled: dict[str, torch.Tensor]
    reached: dict[str, np.ndarray]
    removed: dict[str, np.ndarray]

    def summary(self) -> pd.DataFrame:
        rows = []
        for name, m in self.reached.items():
            rows.append({"controller": name, "prey": m[:, 0].mean(), "prey sd": m[:, 0].std(ddof=1),
                         "predators": m[:, 1].mean(), "predators sd": m[:, 1].std(ddof=1),
                         "prey removed per step": self.removed[name][:, 0].mean(),
                         "predators removed per step": self.removed[name][:, 1].mean()})
        return pd.DataFrame(rows).set_index("controller")

    def realisation(self, name: str, replica: int = 0) -> np.ndarray:
        """One replica's counts over all steps 0..2000, ``(2001, 3)``."""
        return torch.cat([self.free_counts[:, replica], self.controlled[name][1:, replica]]).numpy()


def evaluate(setup: Setup, controllers: dict[str, tuple[float, float]]) -> Evaluation:
    """Each controller ``w`` for ``setup.controlled_steps`` from the onset states of the unseen instances, all
    under the same fresh seed ``setup.test_seed + 1``."""
    abm, unseen = calibration(setup).abm, unseen_instances(setup)
    controlled, reached, removed = {}, {}, {}
    for name, w in controllers.items():
        w = torch.tensor(w, dtype=torch.float64)
        run = controlled_rollout(abm, unseen.onset.tile(1, seed=setup.test_seed + 1), lambda x: removal_control(x, w),
                                 setup.controlled_steps)
        controlled[name] = run.counts
        reached[name] = reached_means(run.x, setup.last).numpy()
        removed[name] = run.removed[-setup.last:].double().mean(0).numpy()
    return Evaluation(unseen.free_counts, unseen.onset, controlled, reached, removed)


# ----------------------------------------------------------------------------- figures
def plot_snapshot(abm: PredatorPreyABM, state: ABMState, replica: int = 0, window: int = 51) -> plt.Figure:
    """Fig. 3: nutrient-rich (green) and poor (brown) cells with prey and predators, in a
    ``window x window`` corner of the grid (the paper's 51 x 51) and on the whole grid."""
    L = abm.L
    rich = (state.rich_from.view(state.replicas, L, L)[replica] <= state.t).numpy()
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 4.0))
    cmap = plt.matplotlib.colors.ListedColormap(["#d2b48c", "#7cb342"])
    for ax, size in zip(axes, (window, L)):
        ax.imshow(rich[:size, :size], origin="lower", cmap=cmap, vmin=0, vmax=1,
                  extent=(0, size, 0, size), interpolation="nearest")
        for pool, color, label, marker in ((state.prey, "white", "prey", "o"), (state.predators, "black", "predators", "^")):
            x, y = abm.positions(pool)
            sel = (pool[REPLICA] == replica) & (x < size) & (y < size)
            ax.scatter(x[sel].numpy(), y[sel].numpy(), s=14 if size == window else 0.3,
                       c=color, marker=marker, edgecolors="none" if size == L else "k",
                       linewidths=0.3, label=label)
        ax.set(xlim=(0, size), ylim=(0, size), xticks=[], yticks=[],
               title=f"{size} x {size}" + (" (the paper's window)" if size == window else " (the simulated grid)"))
        ax.grid(False)
    axes[0].legend(loc="upper right", fontsize=8, frameon=True)
    fig.tight_layout()
    return fig


def plot_realisation(counts: np.ndarray, onset: int, targets, paper_targets) -> plt.Figure:
    """Fig. 4 (b): prey, predators and rich cells over one realisation, the onset and the targets."""
    k = np.arange(counts.shape[0])
    fig, (ax, ax_rich) = plt.subplots(1, 2, figsize=(8.0, 3.4), gridspec_kw={"width_ratios": [2, 1]})
    ax.plot(k, counts[:, PREY], color=COLORS["baseline"], lw=1.0, label="prey $b_k$")
    ax.plot(k, counts[:, PREDATORS], color=COLORS["nnc"], lw=1.0, label="predators $c_k$")
    ax.axhline(targets[0], color=COLORS["baseline"], ls="--", lw=1.0, label=r"$\bar b^*$ (ours)")
    ax.axhline(targets[1], color=COLORS["nnc"], ls="--", lw=1.0, label=r"$\bar c^*$ (ours)")
    ax.axhline(paper_targets[0], color=COLORS["baseline"], ls=":", lw=1.0, label="paper's targets")
    ax.axhline(paper_targets[1], color=COLORS["nnc"], ls=":", lw=1.0)
    ax.axvline(onset, color=COLORS["reference"], ls="--", lw=1.0)
    ax.set(xlabel="time step $k$", ylabel="individuals", title="(b) prey and predators")
    ax.legend(fontsize=7, ncol=2)
    ax_rich.plot(k, counts[:, RICH], color="#7cb342", lw=1.0)
    ax_rich.axvline(onset, color=COLORS["reference"], ls="--", lw=1.0)
    ax_rich.set(xlabel="time step $k$", ylabel="nutrient-rich cells $a_k$", title="rich cells")
    fig.tight_layout()
    return fig


def plot_training(history: list[float], reached: list[tuple[float, float]], targets) -> plt.Figure:
    """J2 and the reached means over the epochs."""
    fig, (ax_j, ax_m) = plt.subplots(1, 2)
    ax_j.semilogy(np.arange(len(history)), history, color=COLORS["nnc"], marker=".")
    ax_j.set(xlabel="epoch", ylabel="$J_2$", title="(a) training loss")
    r = np.asarray(reached)
    ax_m.plot(r[:, 0] - targets[0], color=COLORS["baseline"], marker=".", label=r"$\bar b - \bar b^*$")
    ax_m.plot(r[:, 1] - targets[1], color=COLORS["nnc"], marker=".", label=r"$\bar c - \bar c^*$")
    ax_m.axhline(0, color=COLORS["reference"], lw=1.0)
    ax_m.set(xlabel="epoch", ylabel="reached minus target", title="(b) reached state")
    ax_m.legend()
    fig.tight_layout()
    return fig


def plot_loss_surface(grid: RemovalGridResult, trained, paper_w) -> plt.Figure:
    """log10 J2 over the grid, with the grid optimum, the trained ``w`` and the paper's ``w``."""
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    dw1, dw2 = np.diff(grid.w1s).mean(), np.diff(grid.w2s).mean()
    image = ax.imshow(np.log10(grid.J).T, origin="lower", aspect="auto", cmap="viridis",
                      extent=(grid.w1s[0] - dw1 / 2, grid.w1s[-1] + dw1 / 2, grid.w2s[0] - dw2 / 2, grid.w2s[-1] + dw2 / 2))
    fig.colorbar(image, ax=ax, label=r"$\log_{10} J_2$")
    ax.plot(*grid.best, marker="s", ms=9, mfc="none", mec="white", mew=2, ls="none", label="grid arg-min")
    ax.plot(*grid.fitted_optimum, marker="D", ms=7, mfc="none", mec="orange", mew=2, ls="none",
            label="fitted-plane optimum")
    ax.plot(*trained, marker="*", ms=13, color=COLORS["nnc"], ls="none", label="trained NNC")
    ax.plot(*paper_w, marker="o", ms=8, mfc="none", mec="black", mew=1.5, ls="none", label="paper's trained $w$")
    ax.set(xlabel="$w_1$ (prey removal)", ylabel="$w_2$ (predator removal)")
    ax.grid(False)
    ax.legend(fontsize=8, loc="upper right", frameon=True)
    fig.tight_layout()
    return fig
