"""Kuramoto oscillators on an undirected graph with a multiplicative control (paper §3.3).

    dtheta_i/dt = omega_i + (K u_i / n) sum_j a_ij sin(theta_j - theta_i)        the paper's Eqs. (31), (32)

The coupling ``c_i(theta) = sum_j a_ij sin(theta_j - theta_i)`` is computed as
``cos(theta) * (A sin(theta)) - sin(theta) * (A cos(theta))`` with ``A`` a sparse CSR matrix (on an open
lattice, shifted additions that give the same sums), so memory and time are linear in the number of edges
(``n = 10^4`` is cheap). Its vector-Jacobian product is written by hand (:class:`_Coupling`): the Jacobian
``J_ik = a_ik cos(theta_k - theta_i) - delta_ik sum_j a_ij cos(theta_j - theta_i)`` is symmetric, so
``J^T v = J v`` costs one more sparse product; autograd through an edge list (gather and ``index_add``) was
8x slower here. The same product is the right-hand side of the adjoint system of the adjoint-gradient method
(:mod:`neuralcontrol.baselines.adjoint_gradient`).

A NODEC is trained on a terminal loss of the phases with :class:`TerminalPhaseLoss` (the ``loss_fn`` and ``stop``
hook of :func:`neuralcontrol.train`), and any control is measured on a grid by :func:`evaluate_phases`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import torch

from .._checks import check_finite, check_nonnegative, check_nonnegative_int, check_positive, check_positive_int, check_state
from ..costs import control_energy
from .continuous import ControlledVectorField, check_time_grid, solve

__all__ = ["Graph", "Kuramoto", "coupling", "coupling_jvp", "critical_coupling", "order_parameter",
           "order_parameter_pairs", "sync_loss", "two_phase_loss", "K_STAR_CONVENTIONS", "TerminalPhaseLoss",
           "PhaseEvaluation", "evaluate_phases", "LatticeInstance"]


class Graph:
    """An undirected graph on ``n`` nodes: ``edges`` ``(E, 2)`` with ``i < j``, each edge once, and
    non-negative ``weights`` (the adjacency entries ``a_ij = a_ji``; 1 by default)."""

    def __init__(self, n: int, edges, weights=None):
        self.n = check_positive_int(n, "n")
        edges = torch.as_tensor(np.asarray(edges, dtype=np.int64).reshape(-1, 2))
        if edges.numel() and (edges.min() < 0 or edges.max() >= n):
            raise ValueError(f"edges must hold node indices in [0, {n}), got min {int(edges.min())}, max {int(edges.max())}")
        if (edges[:, 0] == edges[:, 1]).any():
            raise ValueError("edges contains a self-loop; sin(theta_i - theta_i) = 0, so drop it")
        edges = torch.sort(edges, dim=1).values
        if len(torch.unique(edges, dim=0)) != len(edges):
            raise ValueError("edges lists an edge twice; give each undirected edge once")
        w = torch.ones(len(edges), dtype=torch.float64) if weights is None else torch.as_tensor(weights, dtype=torch.float64)
        if w.shape != (len(edges),):
            raise ValueError(f"weights must have shape ({len(edges)},), got {tuple(w.shape)}")
        if not torch.isfinite(w).all() or (w < 0).any():
            raise ValueError("weights must be finite and >= 0")
        self.edges, self.weights = edges, w
        self._csr: dict = {}
        self._open_lattice: Optional[tuple[int, int]] = None  # (rows, cols), set by lattice()

    @classmethod
    def from_adjacency(cls, adjacency) -> "Graph":
        """From a dense symmetric adjacency matrix with a zero diagonal (a NumPy array or a tensor)."""
        A = np.asarray(adjacency.detach().cpu() if torch.is_tensor(adjacency) else adjacency, dtype=np.float64)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"adjacency must be a square matrix, got shape {A.shape}")
        if not np.isfinite(A).all():
            raise ValueError("adjacency contains NaN or infinite values")
        if not np.array_equal(A, A.T):
            raise ValueError("adjacency must be symmetric: the model is for undirected networks")
        if np.any(np.diag(A) != 0):
            raise ValueError("adjacency must have a zero diagonal")
        i, j = np.nonzero(np.triu(A, 1))
        return cls(A.shape[0], np.stack([i, j], 1), A[i, j])

    @classmethod
    def lattice(cls, rows: int, cols: int, *, periodic: bool = False) -> "Graph":
        """A ``rows x cols`` square lattice, node ``r * cols + c`` at row ``r``, column ``c`` (the order of
        ``networkx.grid_graph``), open or periodic boundaries (a periodic side needs at least 3 sites)."""
        rows, cols = check_positive_int(rows, "rows"), check_positive_int(cols, "cols")
        if periodic and min(rows, cols) < 3:
            raise ValueError("a periodic lattice needs rows and cols >= 3 (else edges repeat)")
        index = np.arange(rows * cols).reshape(rows, cols)
        right = np.roll(index, -1, axis=1) if periodic else index[:, 1:]
        down = np.roll(index, -1, axis=0) if periodic else index[1:, :]
        left = index if periodic else index[:, :-1]
        up = index if periodic else index[:-1, :]
        edges = np.concatenate([np.stack([left.ravel(), right.ravel()], 1), np.stack([up.ravel(), down.ravel()], 1)])
        graph = cls(rows * cols, edges)
        if not periodic:
            graph._open_lattice = (rows, cols)
        return graph

    @classmethod
    def erdos_renyi(cls, n: int, p: float, generator: Optional[torch.Generator] = None) -> "Graph":
        """G(n, p): each of the n (n - 1) / 2 pairs is an edge with probability ``p`` (for tests)."""
        i, j = torch.triu_indices(n, n, 1)
        keep = torch.rand(i.numel(), generator=generator, dtype=torch.float64) < p
        return cls(n, torch.stack([i[keep], j[keep]], 1))

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def adjacency(self, dtype=torch.float64, device=None) -> torch.Tensor:
        """The dense ``n x n`` adjacency (tests and small graphs only)."""
        A = torch.zeros(self.n, self.n, dtype=dtype, device=device)
        i, j = self.edges.T.to(device)
        A[i, j] = A[j, i] = self.weights.to(dtype=dtype, device=device)
        return A

    def laplacian(self):
        """The combinatorial Laplacian ``L = D - A`` as a SciPy sparse matrix."""
        import scipy.sparse as sp

        i, j = self.edges.T.numpy()
        w = self.weights.numpy()
        A = sp.coo_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(self.n, self.n)).tocsr()
        return sp.diags(np.asarray(A.sum(1)).ravel()) - A

    def csr(self, dtype=torch.float64, device=None) -> torch.Tensor:
        """The adjacency as a torch sparse CSR matrix, built once per dtype and device."""
        device = torch.device(device or "cpu")
        key = (dtype, device)
        if key not in self._csr:
            i, j = self.edges.T
            index = torch.stack([torch.cat([i, j]), torch.cat([j, i])])
            values = torch.cat([self.weights, self.weights]).to(dtype)
            coo = torch.sparse_coo_tensor(index, values, (self.n, self.n), check_invariants=True).coalesce()
            with warnings.catch_warnings():  # "sparse CSR support is in beta": products are all we use
                warnings.simplefilter("ignore", UserWarning)
                self._csr[key] = coo.to_sparse_csr().to(device)
        return self._csr[key]

    def neighbour_sums(self, x: torch.Tensor) -> torch.Tensor:
        """``A x`` for each row of ``x`` ``(k, n)``: ``sum_j a_ij x_j``, shape ``(k, n)``."""
        if self._open_lattice is not None:
            return _open_lattice_sums(x, *self._open_lattice)
        return (self.csr(x.dtype, x.device) @ x.T).T


def _open_lattice_sums(x: torch.Tensor, rows: int, cols: int) -> torch.Tensor:
    """``A x`` on an open lattice (unit weights) by four shifted additions, cheaper than the sparse product
    where its per-call cost dominates (n = 2500: a sixth of a no-graph dopri5 solve). The additions follow a
    CSR row's order, by column index (up, left, right, down), so the sums are the CSR product's to the bit
    (except for a multiple of four rows of ``x``, which MKL's kernel sums in another order)."""
    X = x.reshape(-1, rows, cols)
    out = torch.zeros_like(X)
    out[:, 1:].add_(X[:, :-1])
    out[:, :, 1:].add_(X[:, :, :-1])
    out[:, :, :-1].add_(X[:, :, 1:])
    out[:, :-1].add_(X[:, 1:])
    return out.reshape(x.shape)


def _products(graph: Graph, *columns: torch.Tensor, sparse: bool = False) -> list[torch.Tensor]:
    """``[A x for x in columns]`` for a batch ``(batch, n)`` each, in one product (``sparse``: the CSR product
    on every graph)."""
    stacked = torch.cat(columns, 0)  # (k * batch, n)
    out = (graph.csr(stacked.dtype, stacked.device) @ stacked.T).T if sparse else graph.neighbour_sums(stacked)
    return list(out.split(columns[0].shape[0], 0))


class _Coupling(torch.autograd.Function):
    """``c(theta)`` with a hand-written backward: ``J^T v = J v`` (the Jacobian is symmetric)."""

    @staticmethod
    def forward(ctx, theta, graph):
        s, c = torch.sin(theta), torch.cos(theta)
        As, Ac = _products(graph, s, c)
        ctx.save_for_backward(s, c, As, Ac)
        ctx.graph = graph
        return c * As - s * Ac

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, v):
        s, c, As, Ac = ctx.saved_tensors
        Avc, Avs = _products(ctx.graph, v * c, v * s)
        return c * Avc + s * Avs - v * (c * Ac + s * As), None


def coupling(graph: Graph, theta: torch.Tensor) -> torch.Tensor:
    """``c_i = sum_j a_ij sin(theta_j - theta_i)`` for ``theta`` ``(batch, n)``."""
    if torch.is_grad_enabled() and theta.requires_grad:
        return _Coupling.apply(theta, graph)
    # Without a graph to record, the same products without the autograd.Function, whose set-up cost about
    # as much as the products themselves (a measuring solve calls this hundreds of times).
    s, c = torch.sin(theta), torch.cos(theta)
    As, Ac = _products(graph, s, c)
    return c * As - s * Ac


def coupling_jvp(graph: Graph, theta: torch.Tensor, v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(c(theta), J(theta) v)`` without autograd: the adjoint system's right-hand side needs both."""
    s, c = torch.sin(theta), torch.cos(theta)
    # The CSR product even on an open lattice: with a multiple of four columns MKL's kernel sums each row in
    # another order than the shifted additions, and the adjoint-gradient method's recorded runs used it.
    As, Ac, Avc, Avs = _products(graph, s, c, v * c, v * s, sparse=True)
    return c * As - s * Ac, c * Avc + s * Avs - v * (c * Ac + s * As)


class Kuramoto(ControlledVectorField):
    """The paper's Eq. (31) with the paper's Eq. (32): ``f(t, theta, u) = omega + (K u / n) c(theta)``.

    Args:
        graph: the undirected network.
        omega: natural frequencies ``(n,)`` (or ``(batch, n)``, one set per initial condition).
        K: coupling strength >= 0 (the dynamics divide it by ``n``, as the paper and its code do).
        control: ``"global"`` (one ``u(t)`` for all nodes, the paper's experiments) or ``"node"``
            (``u_i(t)`` per node).
    """

    def __init__(self, graph: Graph, omega, K: float, *, control: str = "global"):
        if not isinstance(graph, Graph):
            raise ValueError(f"graph must be a Graph, got {type(graph).__name__}")
        omega = torch.as_tensor(omega, dtype=torch.float64) if not torch.is_tensor(omega) else omega
        if omega.shape[-1:] != (graph.n,) or omega.dim() > 2:
            raise ValueError(f"omega must have shape ({graph.n},) or (batch, {graph.n}), got {tuple(omega.shape)}")
        check_finite(omega, "omega")
        if control not in ("global", "node"):
            raise ValueError(f"control must be 'global' or 'node', got {control!r}")
        self.graph, self.omega, self.control = graph, omega, control
        self.K = check_nonnegative(K, "K")
        self.n_states = graph.n
        self.n_controls = 1 if control == "global" else graph.n

    @property
    def gain(self) -> float:
        """``K / n``, the factor in front of ``u c(theta)``."""
        return self.K / self.graph.n

    def f(self, t: torch.Tensor, theta: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        return self.omega.to(theta) + self.gain * u * coupling(self.graph, theta)


K_STAR_CONVENTIONS = ("paper", "dorfler", "reference_code")


def critical_coupling(graph: Graph, omega, convention: str) -> float:
    """The critical coupling ``K*`` from ``x = L^dagger omega`` (Dörfler et al. 2013).

    ``convention`` has no default: the three differ by large factors (on a 50 x 50 lattice the reference
    code's is about 39,000 times the paper's formula), so every call says which it means.

    - ``"paper"``: ``max over edges |x_i - x_j|``, the paper's formula. It is the threshold of
      ``theta_i' = omega_i + K sum_j a_ij sin(...)``, without the ``1/n`` of the paper's Eq. (32).
    - ``"dorfler"``: ``n`` times that, the same condition for the dynamics as written (``K/n``).
    - ``"reference_code"``: ``n x max over all pairs |x_i - x_j|``, what the paper's code
      (``calculate_critical_coupling_constant`` in asikist/nnc) computes and uses.

    ``L^dagger omega`` is the minimum-norm solution of ``L x = omega - mean(omega)`` on each connected
    component, found by a sparse solve with one node grounded (no dense pseudo-inverse, so n = 10^4
    takes milliseconds).
    """
    import scipy.sparse.csgraph as csgraph
    import scipy.sparse.linalg as spla

    if convention not in K_STAR_CONVENTIONS:
        raise ValueError(f"convention must be one of {K_STAR_CONVENTIONS}, got {convention!r}")
    omega = np.asarray(omega.detach().cpu() if torch.is_tensor(omega) else omega, dtype=np.float64)
    if omega.shape != (graph.n,):
        raise ValueError(f"omega must have shape ({graph.n},), got {omega.shape}")
    if not np.isfinite(omega).all():
        raise ValueError("omega contains NaN or infinite values")
    L = graph.laplacian().tocsr()
    x = np.zeros(graph.n)
    _, labels = csgraph.connected_components(L, directed=False)
    for component in np.unique(labels):
        nodes = np.flatnonzero(labels == component)
        if len(nodes) == 1:
            continue
        rhs = omega[nodes] - omega[nodes].mean()  # the part of omega in the range of L
        sub = L[nodes][:, nodes]
        xc = np.zeros(len(nodes))
        xc[1:] = spla.spsolve(sub[1:, 1:].tocsc(), rhs[1:])  # ground node 0 of the component
        x[nodes] = xc - xc.mean()  # the pseudo-inverse's solution is orthogonal to the null space
    if convention == "reference_code":
        return float(graph.n * (x.max() - x.min()))
    i, j = graph.edges.T.numpy()
    edge_max = float(np.abs(x[i] - x[j]).max()) if graph.n_edges else 0.0
    return edge_max if convention == "paper" else graph.n * edge_max


def order_parameter(theta: torch.Tensor) -> torch.Tensor:
    """``r = |(1/n) sum_j exp(i theta_j)|`` over the last dimension, the paper's Eq. (39), in O(n)."""
    return torch.sqrt(torch.cos(theta).mean(-1) ** 2 + torch.sin(theta).mean(-1) ** 2)


def order_parameter_pairs(theta: torch.Tensor) -> torch.Tensor:
    """The paper's form ``(1/n) sqrt(sum_ij cos(theta_j - theta_i))`` (O(n^2); for checking the above)."""
    n = theta.shape[-1]
    d = theta[..., None, :] - theta[..., :, None]
    return torch.sqrt(torch.cos(d).sum((-1, -2)).clamp_min(0)) / n


def sync_loss(graph: Graph, theta: torch.Tensor, *, half: bool = True) -> torch.Tensor:
    """``J8 = (1/2) sum_ij a_ij sin^2(theta_j - theta_i)`` per batch row, the paper's Eq. (38): each
    undirected edge once. ``half=False`` drops the 1/2, as the paper's code does (twice the value)."""
    i, j = graph.edges.T.to(theta.device)
    per_edge = graph.weights.to(theta) * torch.sin(theta[..., j] - theta[..., i]) ** 2
    return per_edge.sum(-1) * (1.0 if half else 2.0)


def two_phase_loss(theta: torch.Tensor, upper: torch.Tensor, *, target: float = math.pi / 4,
                   convention: str = "paper") -> torch.Tensor:
    """The two-target loss of Fig. 12 (b, e), per batch row.

    ``"paper"``: ``J9 = (1/2) sum_i (|theta_i| - target)^2``, the paper's Eq. (41): either sign will do.
    ``"reference_code"``: ``mean over upper of (theta - target)^2 + mean over the rest of (theta + target)^2``,
    the loss the paper's code trains on: it prescribes which half goes where. ``upper`` is a boolean
    mask ``(n,)`` of the nodes sent to ``+target``.
    """
    if convention not in ("paper", "reference_code"):
        raise ValueError(f"convention must be 'paper' or 'reference_code', got {convention!r}")
    upper = torch.as_tensor(upper, dtype=torch.bool, device=theta.device)
    if upper.shape != theta.shape[-1:]:
        raise ValueError(f"upper must have shape ({theta.shape[-1]},), got {tuple(upper.shape)}")
    if convention == "paper":
        return 0.5 * ((theta.abs() - target) ** 2).sum(-1)
    return ((theta[..., upper] - target) ** 2).mean(-1) + ((theta[..., ~upper] + target) ** 2).mean(-1)


class TerminalPhaseLoss:
    """The ``loss_fn(model, epoch)`` and the ``stop`` hook of :func:`neuralcontrol.train` for a controller of the
    phases trained on a terminal loss by backpropagating through the solver:

        loss = sum over the batch of J(theta(T)),   theta the solution on [0, T] from theta0 under the controller

    (``J`` default ``J8``, :func:`sync_loss`). Training runs ``epochs`` gradient steps and then one more epoch that
    only measures: train with ``epochs=loss.epochs + 1`` and ``stop=loss.stop``. The measuring epoch's solve
    records no graph (a control grown by the steps makes that solve the longest). ``stop`` also ends training,
    before a step, as soon as a solve reaches ``r(T) >= target_order``.

    Args:
        system: the :class:`Kuramoto` model.
        theta0: initial phases ``(batch, n)``; ``r(T)`` is recorded for the first row.
        T: the horizon.
        epochs: gradient steps (>= 0).
        loss: ``J(theta(T)) -> (batch,)``; default ``J8``.
        target_order: stop once ``r(T) >= target_order``; ``None``: run every step.
        method: the solver, ``"dopri5"`` (torchdiffeq's default tolerances) or ``"rk4"`` with ``steps`` equal steps.

    After training, ``orders`` holds ``r(T)`` of every solve (``orders[-1]``: the returned model's) and
    ``evaluations`` the vector-field evaluations of all forward solves.
    """

    def __init__(self, system: Kuramoto, theta0: torch.Tensor, T: float, *, epochs: int,
                 loss: Optional[Callable[[torch.Tensor], torch.Tensor]] = None, target_order: Optional[float] = None,
                 method: str = "dopri5", steps: int = 200):
        if not isinstance(system, Kuramoto):
            raise ValueError(f"system must be a Kuramoto model, got {type(system).__name__}")
        self.theta0 = check_state(theta0, system.n_states, "theta0")
        T = check_positive(T, "T")
        self.epochs = check_nonnegative_int(epochs, "epochs")
        if target_order is not None and not 0 < target_order <= 1:
            raise ValueError(f"target_order must be in (0, 1], got {target_order!r}")
        if method not in ("dopri5", "rk4"):
            raise ValueError(f"method must be 'dopri5' or 'rk4', got {method!r}")
        steps = check_positive_int(steps, "steps")
        self.system, self.target_order, self.method = system, target_order, method
        self.loss = loss or (lambda theta: sync_loss(system.graph, theta))
        self.t = torch.tensor([0.0, T], dtype=self.theta0.dtype, device=self.theta0.device)
        self.options = {"step_size": T / steps} if method == "rk4" else None
        self.orders: list[float] = []
        self.evaluations = 0

    def __call__(self, model, epoch: int) -> torch.Tensor:
        with torch.set_grad_enabled(torch.is_grad_enabled() and epoch < self.epochs):
            s = solve(self.system, model, self.theta0, self.t, method=self.method, options=self.options)
        self.evaluations += s.evaluations
        theta_T = s.x[-1]
        self.orders.append(float(order_parameter(theta_T.detach())[0]))
        return self.loss(theta_T).sum()

    def stop(self, model, epoch: int, value: float) -> bool:
        """After the measuring epoch, or once the last solve reached the target order."""
        return epoch == self.epochs or (self.target_order is not None and self.orders[-1] >= self.target_order)


@dataclass
class PhaseEvaluation:
    """A control evaluated on a grid: the phases ``theta`` ``(len(t), n)`` on ``t``, the control ``u`` on ``t_u``,
    ``r(T)``, ``J8`` at ``T`` and the energy ``E = int_0^T u^2 dt`` (NumPy arrays and floats)."""

    t: np.ndarray
    theta: np.ndarray
    t_u: np.ndarray
    u: np.ndarray
    order: float
    J8: float
    energy: float


def evaluate_phases(system: Kuramoto, controller, theta0: torch.Tensor, t: torch.Tensor, *, method: str = "dopri5",
                    options: Optional[dict] = None, t_u: Optional[torch.Tensor] = None) -> PhaseEvaluation:
    """Solve the phases from ``theta0`` ``(1, n)`` under ``controller`` on the grid ``t``
    (:func:`neuralcontrol.solve` with ``method`` and ``options``, without a graph) and measure ``r(T)``, ``J8(T)`` and
    the energy ``int u^2 dt`` of a global control by the trapezoidal rule: on ``t``, with the control the
    solution records there, or, given ``t_u``, on that grid, the control sampled there by one call
    ``controller(t_u, None)`` (an open-loop controller such as a NODEC: a finer grid than ``t``)."""
    if not isinstance(system, Kuramoto) or system.control != "global":
        raise ValueError("system must be a Kuramoto model with a global control")
    theta0 = check_state(theta0, system.n_states, "theta0")
    if theta0.shape[0] != 1:
        raise ValueError(f"theta0 must hold one initial condition, shape (1, {system.n_states}), got {tuple(theta0.shape)}")
    if t_u is not None:
        check_time_grid(t_u, "t_u")
    with torch.no_grad():
        s = solve(system, controller, theta0, t, method=method, options=options)
        theta = s.x[:, 0]
        if t_u is None:
            t_u, u = t, s.u[:, 0, 0]
        else:
            u = controller(t_u, None)[:, 0]
        theta_T = theta[-1:]
        return PhaseEvaluation(t=t.cpu().numpy(), theta=theta.cpu().numpy(), t_u=t_u.cpu().numpy(), u=u.cpu().numpy(),
                               order=float(order_parameter(theta_T)[0]), J8=float(sync_loss(system.graph, theta_T)[0]),
                               energy=float(control_energy(u, t_u)))


@dataclass(frozen=True)
class LatticeInstance:
    """A random instance on a ``rows x cols`` square lattice (:meth:`Graph.lattice`), reproducible from ``seed``:
    one generator draws first the initial phases ``theta0 ~ N(0, theta_std)`` (with ``bimodal``, the first half of
    the nodes, the lattice's lower rows, around ``+pi/4`` and the rest around ``-pi/4``), then the frequencies
    ``omega ~ N(0, omega_std)``. The coupling is ``K = K_factor * K*``, ``K*`` in the given ``convention``
    (:func:`critical_coupling`; it has no default, as there). ``T``: the horizon of the control problem."""

    rows: int
    cols: int
    T: float
    K_factor: float
    seed: int
    convention: str
    periodic: bool = False
    theta_std: float = 0.2
    omega_std: float = 0.2
    bimodal: bool = False

    def __post_init__(self):
        check_positive_int(self.rows, "rows"), check_positive_int(self.cols, "cols")
        check_positive(self.T, "T"), check_nonnegative(self.K_factor, "K_factor")
        check_nonnegative(self.theta_std, "theta_std"), check_nonnegative(self.omega_std, "omega_std")
        if self.convention not in K_STAR_CONVENTIONS:
            raise ValueError(f"convention must be one of {K_STAR_CONVENTIONS}, got {self.convention!r}")

    @property
    def n(self) -> int:
        return self.rows * self.cols

    def upper(self) -> torch.Tensor:
        """The nodes a two-target loss sends to ``+pi/4`` (:func:`two_phase_loss`): the first half."""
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
        """``points`` times from 0 to ``T``."""
        return torch.linspace(0.0, self.T, check_positive_int(points, "points"), dtype=dtype, device=device)
