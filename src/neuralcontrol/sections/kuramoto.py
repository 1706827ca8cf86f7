"""§3.3 of the paper: Kuramoto oscillators on square lattices, NODEC against the adjoint-gradient method
(Fig. 12 and the n = 2500 comparison of energy, order parameter and wall time)."""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from functools import partial
from typing import Callable, Optional

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from torch import nn

from ..baselines.adjoint_gradient import AGMResult, adjoint_gradient_method, piecewise_forward
from ..controllers import NODEC
from ..dynamics.continuous import solve
from ..dynamics.kuramoto import Graph, Kuramoto, critical_coupling, order_parameter, sync_loss
from ..plotting import COLORS
from ..training import TrainResult, smallest_lr, train

__all__ = ["Setup", "nodec_controller", "NODECRun", "train_nodec", "evaluate", "Evaluation",
           "SETUPS", "Comparison", "compare_methods", "phases", "plot_figure12", "plot_comparison"]


@dataclass(frozen=True)
class Setup:
    """A lattice experiment. Phases and frequencies are drawn from one generator seeded with ``seed``:
    first ``theta0`` (``N(0, theta_std)``, or with ``bimodal`` the first half of the nodes, the lattice's
    lower rows, around ``+pi/4`` and the rest around ``-pi/4``), then ``omega ~ N(0, omega_std)``.
    ``K = K_factor * K*`` with ``K*`` in the given convention (:func:`neuralcontrol.critical_coupling`)."""

    rows: int
    cols: int
    T: float
    K_factor: float
    seed: int
    periodic: bool = False
    theta_std: float = 0.2
    omega_std: float = 0.2
    bimodal: bool = False
    convention: str = "reference_code"

    @property
    def n(self) -> int:
        return self.rows * self.cols

    def upper(self) -> torch.Tensor:
        """The nodes sent to ``+pi/4`` by the two-target loss: the first half."""
        return torch.arange(self.n) < self.n // 2

    def build(self, dtype=torch.float64, device=None) -> tuple[Kuramoto, torch.Tensor, float]:
        """``(system, theta0 (1, n), K*)``."""
        graph = Graph.lattice(self.rows, self.cols, periodic=self.periodic)
        gen = torch.Generator().manual_seed(self.seed)
        noise = torch.randn(self.n, generator=gen, dtype=torch.float64) * self.theta_std
        if self.bimodal:
            noise = noise + torch.where(self.upper(), math.pi / 4, -math.pi / 4)
        omega = torch.randn(self.n, generator=gen, dtype=torch.float64) * self.omega_std
        K_star = critical_coupling(graph, omega, self.convention)
        system = Kuramoto(graph, omega.to(dtype=dtype, device=device), self.K_factor * K_star)
        return system, noise[None].to(dtype=dtype, device=device), K_star

    def grid(self, points: int = 101, dtype=torch.float64, device=None) -> torch.Tensor:
        return torch.linspace(0.0, self.T, points, dtype=dtype, device=device)


def nodec_controller(hidden=(16, 16), init: str = "kaiming", init_value: float = 1e-3, seed: int = 0,
                     dtype=torch.float64) -> NODEC:
    """An open-loop NODEC ``u(t)`` with ELU hidden layers, seeded. ``init="constant"`` with ``hidden=(2,)``
    is the reference code's network: every weight and bias ``init_value``; it has no ELU with one hidden
    layer, and with positive pre-activations the ELU is the identity, so both start as the same affine
    function of t. ``"kaiming"``: Kaiming-uniform weights, biases ``init_value``."""
    torch.manual_seed(seed)
    return NODEC(1, hidden=tuple(hidden), activation=nn.ELU, init=init, init_value=init_value).to(dtype)


@dataclass
class NODECRun:
    """A NODEC trained by :func:`train_nodec`: the training result, ``r(T)`` after each epoch's forward solve
    (``order``: the last), and the vector-field evaluations of all forward solves."""

    fit: TrainResult
    orders: list[float]
    evaluations: int

    @property
    def model(self) -> NODEC:
        return self.fit.model

    @property
    def order(self) -> float:
        return self.orders[-1]


def train_nodec(system: Kuramoto, theta0: torch.Tensor, T: float, model: NODEC, *, lr: float, epochs: int = 1,
                target_order: Optional[float] = None, method: str = "dopri5", steps: int = 200,
                loss: Optional[Callable[[torch.Tensor], torch.Tensor]] = None) -> NODECRun:
    """SGD on ``J8`` (default) at ``theta(T)``, backpropagating through the solver, as the reference code does:
    ``epochs`` gradient steps, each after a forward solve of ``[0, T]`` (``dopri5``, or ``rk4`` with ``steps``
    equal steps), and a last forward solve that measures the result; training stops early, without a step,
    once ``r(T) >= target_order``. ``model`` is trained in place."""
    loss = loss or (lambda th: sync_loss(system.graph, th))
    t = torch.tensor([0.0, T], dtype=theta0.dtype, device=theta0.device)
    options = {"step_size": T / steps} if method == "rk4" else None
    orders, evaluations = [], [0]

    def loss_fn(model, epoch):
        # The last epoch only measures (`reached` stops before its step), so its solve records no graph:
        # after the step the control is large and that solve takes most of the evaluations.
        with torch.set_grad_enabled(torch.is_grad_enabled() and epoch < epochs):
            s = solve(system, model, theta0, t, method=method, options=options)
        evaluations[0] += s.evaluations
        theta_T = s.x[-1]
        orders.append(float(order_parameter(theta_T.detach())[0]))
        return loss(theta_T).sum()

    def reached(model, epoch, value):
        return epoch == epochs or (target_order is not None and orders[-1] >= target_order)

    fit = train(model, loss_fn, epochs=epochs + 1, lr=lr, optimizer="sgd", seed=None, progress=False, stop=reached)
    return NODECRun(fit=fit, orders=orders, evaluations=evaluations[0])


@dataclass
class Evaluation:
    """A control evaluated on a common fine RK4 grid: phases ``theta`` ``(points, n)`` on ``t``, the
    control on ``t_u``, ``r(T)``, ``J8`` at ``T`` and the energy ``E = int u^2 dt``."""

    t: np.ndarray
    theta: np.ndarray
    t_u: np.ndarray
    u: np.ndarray
    order: float
    J8: float
    energy: float


def evaluate(system: Kuramoto, theta0: torch.Tensor, T: float, control, *, steps: int = 2000,
             points: int = 101) -> Evaluation:
    """Integrate with RK4 at ``T / steps`` (``steps`` a multiple of ``points - 1``): ``control`` is an
    :class:`AGMResult` (piecewise constant, integrated piece by piece so each jump falls on a step) or a
    callable ``u(t, theta)`` such as a NODEC. The energy is exact for the piecewise control and the
    trapezoidal rule on the fine grid for a smooth one."""
    with torch.no_grad():
        if isinstance(control, AGMResult):
            per_piece = steps // len(control.u)
            nodes, theta, _ = piecewise_forward(system, theta0, control.grid, control.u, integrator="rk4",
                                                steps_per_interval=per_piece)
            stride = steps // (points - 1)
            theta, t = theta[::stride, 0], nodes[::stride]
            t_u = control.grid.repeat_interleave(2)[1:-1]
            u = control.u.repeat_interleave(2)
            energy = float((control.u ** 2 * (control.grid[1:] - control.grid[:-1])).sum())
        else:
            t = torch.linspace(0.0, T, points, dtype=theta0.dtype, device=theta0.device)
            theta = solve(system, control, theta0, t, method="rk4", options={"step_size": T / steps}).x[:, 0]
            t_u = torch.linspace(0.0, T, steps + 1, dtype=theta0.dtype, device=theta0.device)
            u = control(t_u, None)[:, 0]
            energy = float(torch.trapezoid(u ** 2, t_u))
        theta_T = theta[-1:]
        return Evaluation(t=t.cpu().numpy(), theta=theta.cpu().numpy(), t_u=t_u.cpu().numpy(), u=u.cpu().numpy(),
                          order=float(order_parameter(theta_T)[0]), J8=float(sync_loss(system.graph, theta_T)[0]),
                          energy=energy)


#: The integrator set-ups of the comparison: (method, set-up) -> how that run is configured.
SETUPS = {
    ("NODEC", "rk4"): {"method": "rk4"},
    ("NODEC", "dopri5"): {"method": "dopri5"},
    ("AGM", "rk4"): {"integrator": "rk4"},
    ("AGM", "dopri5"): {"integrator": "dopri5"},
    ("AGM", "reference"): {"integrator": "reference"},
}


@dataclass
class Comparison:
    """One instance, every set-up: ``table`` (one row per run, with its tuned learning rate, r(T),
    energy, median wall time and right-hand-side evaluations) and the evaluations of the tuned controls
    (``controls``, keyed by (method, set-up))."""

    table: pd.DataFrame
    controls: dict


def compare_methods(instance: Setup, *, target_order: float = 0.9999, steps: int = 200, intervals: int = 100,
                    nodecs: Optional[dict] = None, setups=tuple(SETUPS), repeats: int = 5,
                    reference_repeats: int = 3, agm_seed: int = 1, lr_tol: float = 1e-4) -> Comparison:
    """NODEC against the AGM on one instance, as the paper compares them: each method's learning rate is
    the smallest with which one gradient step from its initial control reaches ``r(T) >= target_order``
    (found with the fixed-step RK4 set-up, ``steps`` steps; the AGM's pieces take ``steps / intervals``
    each; to a relative ``lr_tol``: the energy grows like the rate squared, so 1e-4 pins it to 2e-4),
    so both end at about the same order parameter. Then each set-up is timed from scratch
    (forward, gradient, step, forward: what reaching the target costs) ``repeats`` times, the
    reference set-up ``reference_repeats`` times, interleaved, and the median is reported.

    ``nodecs``: name -> keyword arguments of ``nodec_controller`` (default: the 16 x 16 Kaiming
    network, and the reference code's 2-neuron constant-initialised one). The AGM starts from
    ``u = 1 + U(0, 1)`` on each piece (seed ``agm_seed``), as the reference code does.
    """
    system, theta0, _ = instance.build()
    T = instance.T
    nodecs = nodecs or {"NODEC": {}, "NODEC, reference net": {"hidden": (2,), "init": "constant"}}
    u0 = 1 + torch.rand(intervals, generator=torch.Generator().manual_seed(agm_seed), dtype=torch.float64)
    per_piece = steps // intervals

    def nodec_run(net, lr, method, target=None):
        return train_nodec(system, theta0, T, nodec_controller(**net), lr=lr, epochs=1,
                           target_order=target, method=method, steps=steps)

    def agm_run(lr, integrator, target=None):
        return adjoint_gradient_method(system, theta0, T, lr=lr, iterations=1, intervals=intervals, u0=u0,
                                       target_order=target, integrator=integrator, steps_per_interval=per_piece)

    runners, reps, lrs = {}, {}, {}
    for name, net in nodecs.items():
        lr = smallest_lr(lambda lr: nodec_run(net, lr, "rk4", target_order).order >= target_order, 1e-5,
                         rel_tol=lr_tol)
        for method, setup in [key for key in setups if key[0] == "NODEC"]:
            runners[(name, setup)] = partial(nodec_run, net, lr, SETUPS[(method, setup)]["method"])
            reps[(name, setup)], lrs[(name, setup)] = repeats, lr
    if any(key[0] == "AGM" for key in setups):
        lr = smallest_lr(lambda lr: agm_run(lr, "rk4", target_order).order >= target_order, 1e-5, rel_tol=lr_tol)
        for method, setup in [key for key in setups if key[0] == "AGM"]:
            runners[("AGM", setup)] = partial(agm_run, lr, SETUPS[(method, setup)]["integrator"])
            reps[("AGM", setup)], lrs[("AGM", setup)] = reference_repeats if setup == "reference" else repeats, lr
    # The repetitions are interleaved (one of each set-up in turn), so a change in the machine's load
    # during the run affects every set-up alike rather than the ones timed last.
    times, last = {key: [] for key in runners}, {}
    for rep in range(max(reps.values())):
        for key, run in runners.items():
            if rep < reps[key]:
                start = time.perf_counter()
                last[key] = run()
                times[key].append(time.perf_counter() - start)
    rows, controls = [], {}
    for key, run in last.items():
        is_agm = isinstance(run, AGMResult)
        ev = evaluate(system, theta0, T, run.model if not is_agm else run, steps=steps * 10)
        controls[key] = ev
        rows.append({"method": key[0], "set-up": key[1], "lr": lrs[key], "r(T)": ev.order, "energy": ev.energy,
                     "wall (s)": statistics.median(times[key]), "repeats": reps[key],
                     "forward evaluations": run.evaluations["forward"] if is_agm else run.evaluations,
                     "adjoint evaluations": run.evaluations["adjoint"] if is_agm else None})
    return Comparison(table=pd.DataFrame(rows), controls=controls)


def phases(system: Kuramoto, theta0: torch.Tensor, t: torch.Tensor, controller) -> Evaluation:
    """``theta`` on ``t`` under ``controller`` (dopri5), with r(T), J8(T); energy by the trapezoidal rule
    on ``t``."""
    with torch.no_grad():
        s = solve(system, controller, theta0, t, method="dopri5")
        theta, u = s.x[:, 0], s.u[:, 0, 0]
        return Evaluation(t=t.cpu().numpy(), theta=theta.cpu().numpy(), t_u=t.cpu().numpy(), u=u.cpu().numpy(),
                          order=float(order_parameter(theta[-1:])[0]), J8=float(sync_loss(system.graph, theta[-1:])[0]),
                          energy=float(torch.trapezoid(u ** 2, t)))


def plot_figure12(instance: Setup, runs: dict[str, Evaluation]) -> plt.Figure:
    """Fig. 12: phases over time (top) and the final phase map on the lattice (bottom), one column per
    run. The map's origin is the lower left, so the first half of the nodes (sent to +pi/4) is the
    lower half of the image, as in the paper's figure."""
    fig, axes = plt.subplots(2, len(runs), figsize=(8.0, 6.0), gridspec_kw={"height_ratios": [1, 1.1]},
                             layout="constrained")
    letters = "abcdef"
    for k, (title, ev) in enumerate(runs.items()):
        ax = axes[0, k]
        ax.plot(ev.t, ev.theta[:, ::8], color=COLORS["nnc"], lw=0.3, alpha=0.35)
        for ref in (-math.pi / 4, 0.0, math.pi / 4):
            ax.axhline(ref, color="black", ls="--", lw=0.8)
        ax.set(xlabel="$t$", ylabel=r"$\theta_i(t)$" if k == 0 else None, title=f"({letters[k]}) {title}",
               ylim=(-math.pi, math.pi))
        ax = axes[1, k]
        image = ax.imshow(ev.theta[-1].reshape(instance.rows, instance.cols), origin="lower", cmap="RdBu",
                          vmin=-math.pi / 2, vmax=math.pi / 2)
        ax.set(title=f"({letters[k + len(runs)]}) " + r"$\theta_i(T)$", xticks=[], yticks=[])
    fig.colorbar(image, ax=axes[1, :].tolist(), shrink=0.8, label=r"$\theta_i(T)$")
    return fig


def plot_comparison(controls: dict[str, Evaluation]) -> plt.Figure:
    """The n = 2500 comparison: (a) the controls, (b) 1 - r(t), one line per named evaluation."""
    fig, (ax_u, ax_r) = plt.subplots(1, 2)
    styles = [(COLORS["baseline"], "-"), (COLORS["nnc"], "--"), (COLORS["reference"], ":")]
    for (name, ev), (color, ls) in zip(controls.items(), styles):
        ax_u.plot(ev.t_u, ev.u, color=color, ls=ls, label=name)
        r = np.abs(np.exp(1j * ev.theta).mean(1))
        ax_r.plot(ev.t, 1 - r, color=color, ls=ls, label=name)
    ax_u.set(xlabel="$t$", ylabel="$u(t)$", title="(a) control")
    ax_r.set(xlabel="$t$", ylabel="$1 - r(t)$", yscale="log", title="(b) order parameter")
    ax_u.legend(fontsize=8)
    fig.tight_layout()
    return fig
