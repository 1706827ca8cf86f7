"""§2.2 of the paper: a predator–prey ABM under a two-parameter NNC (Figs. 3 and 4)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Optional

import pandas as pd
import torch

from ...baselines.predator_prey import Reached, RemovalEvaluation, RemovalLoss, averaged_w, evaluate_removal
from ...controllers.removal import RemovalNNC
from ...dynamics.abm_rollout import fit_linear_response
from ...dynamics.predator_prey import ABMState, PredatorPreyABM, reached_means
from ...training import TrainResult, cosine_schedule, train

__all__ = ["Setup", "Calibration", "calibration", "UnseenInstances", "unseen_instances", "PredatorPreyRun",
           "experiment", "steady_state", "rule_comparison", "evaluate"]

PREDATORS = 1  # the predators' column of the ABM's counts (prey, predators, rich cells)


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


def steady_state(counts: torch.Tensor, last: int) -> torch.Tensor:
    """Each replica's mean prey and predators over the last ``last`` steps of free counts ``(steps+1, replicas, 3)``
    (:func:`neuralcontrol.reached_means`): ``(replicas, 2)`` float64."""
    return reached_means(counts[:, :, :2].double(), last)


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
    bank, free_counts = abm.free_run(setup.free_steps, replicas=setup.train_replicas, seed=setup.train_seed)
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
    onset, free_counts = calibration(setup).abm.free_run(setup.free_steps, setup.test_instances, setup.test_seed)
    return UnseenInstances(free_counts, onset)


@dataclass
class PredatorPreyRun:
    """One seed of the experiment: the training (``fit``; ``reached``, per epoch ``(prey, predators, w1, w2)``),
    the controller ``w`` (the mean of the last epochs' ``w``), its test on the unseen instances and the free
    steady state the test is measured against."""

    fit: TrainResult
    reached: list[Reached]
    w: tuple[float, float]
    evaluation: RemovalEvaluation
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
        _, counts = setup.abm(device, **overrides).free_run(setup.free_steps, replicas, seed)
        means = steady_state(counts, setup.last)
        rows.append({"rules": name, "prey": float(means[:, 0].mean()), "prey sd": float(means[:, 0].std()),
                     "predators": float(means[:, 1].mean()), "predators sd": float(means[:, 1].std()),
                     "fewest predators": int(counts[:, :, PREDATORS].min())})
    return pd.DataFrame(rows).set_index("rules")


def evaluate(setup: Setup, controllers: dict[str, tuple[float, float]]) -> RemovalEvaluation:
    """Each controller ``w`` for ``setup.controlled_steps`` from the onset states of the unseen instances, all
    under the same fresh seed ``setup.test_seed + 1``."""
    unseen = unseen_instances(setup)
    return evaluate_removal(calibration(setup).abm, unseen.onset, unseen.free_counts, controllers,
                            steps=setup.controlled_steps, last=setup.last, seed=setup.test_seed + 1)
