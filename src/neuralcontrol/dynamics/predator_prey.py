"""A batched, tensorised three-species predator–prey agent-based model (paper §2.2).

The rules are those of NetLogo's *Wolf Sheep Predation* (sheep-wolves-grass version), which the paper
cites for details and whose defaults its parameters are: nutrient cells on an ``L x L`` torus are rich
(green) or poor; prey (sheep) and predators (wolves) carry an energy. One step, in NetLogo's order:

1. every prey moves, loses one unit of energy, eats the nutrients of its own cell if they are rich
   (the cell turns poor; the prey gains ``kappa_1``), dies if its energy is below 0, and reproduces
   with probability ``alpha_1`` percent (energy split in half with one offspring, which turns by a
   uniform angle and steps forward once);
2. every predator moves, loses one unit, eats one prey of its cell if there is one (gain
   ``kappa_2``), dies below 0, reproduces with probability ``alpha_2`` percent;
3. poor cells regrow: a cell eaten at step ``t`` is poor through step ``t + tau`` and rich again from
   step ``t + tau + 1`` (NetLogo's countdown semantics).

NetLogo asks agents one at a time in random order. Here all agents of a species act at once; the
order survives where it matters: among several prey on one rich cell a uniformly random one eats,
and the predators on a cell eat distinct, uniformly drawn prey of that cell, one each, in rounds.

Movement (``walk``): ``"heading"`` is NetLogo's ``rt random 50 lt random 50 fd 1`` (a heading walk
with continuous positions); ``"lattice"`` a von Neumann lattice walk. ``drift`` is the paper's
unspecified "bias toward +x" as a mean displacement per step along +x (0 in NetLogo).

Exact arithmetic: positions are fixed-point numbers, whole multiples of ``1 / position_scale`` of a cell
(``2^-15`` on the paper's 255 x 255 grid), headings whole degrees, and a step forward adds a tabulated,
rounded ``(sin, cos)`` of the heading. NetLogo's positions are floating point, and so were this model's
at first: a sine from another CPU's vector kernels then moved an animal across a cell border now and
then, and a few hundred steps later the realisation was another one. Now positions and headings are
integers below 2^24, exact in float32, and nothing else touches them but additions, comparisons and
remainders, so the same seed gives the same counts on every CPU. The one difference from NetLogo this
needs: an offspring turns by a whole number of degrees, ``random 360``, where NetLogo draws
``random-float 360``.

Layout: the animals of all replicas of a batch live in one flat pool per species, a ``(5, N)`` float32
tensor of rows x, y (in units of ``1 / position_scale`` cell), heading, energy, replica, so a batch of
replicas is one tensor program; the nutrient grid is an int tensor ``(replicas * L * L,)`` holding the
step from which each cell is rich.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import torch

from .._checks import check_device, check_nonnegative, check_nonnegative_int, check_positive_int

__all__ = ["PredatorPreyABM", "ABMState", "reached_means", "j2_loss"]

X, Y, HEADING, ENERGY, REPLICA = range(5)
EXACT_FLOAT32 = 2**24  # every integer below this is exact in float32
_NONE = torch.iinfo(torch.int32).max  # an empty cell in the priority scratch
_INT32_MIN = torch.iinfo(torch.int32).min
_TURN_OFFSET = 49  # the most a move turns left, so that heading + turn + _TURN_OFFSET >= 0


def _check_rate(value, name: str) -> float:
    value = check_nonnegative(value, name)
    if value > 100:
        raise ValueError(f"{name} is a percentage and must lie in [0, 100], got {value!r}")
    return value


@dataclass
class ABMState:
    """The state of ``replicas`` independent realisations at step ``t``.

    ``prey`` and ``predators`` are ``(5, N)`` pools (rows ``X``, ``Y``, ``HEADING``,
    ``ENERGY``, ``REPLICA``); ``rich_from`` holds, per cell, the first step at which it is
    rich; ``regrow`` counts, per replica, the cells that turn rich at each step modulo ``tau + 2``
    (so the number of rich cells is kept without scanning the grid); ``generator`` drives every
    random draw of this batch.
    """

    t: int
    replicas: int
    prey: torch.Tensor
    predators: torch.Tensor
    rich_from: torch.Tensor
    rich: torch.Tensor
    regrow: torch.Tensor
    generator: torch.Generator = field(repr=False)
    # (prey, predators, (replicas, 2) sizes): the per-replica pool sizes, valid while those very pools are
    # the state's; the step keeps them up to date from its few deaths, births and meals
    _sizes: Optional[tuple] = field(default=None, repr=False, compare=False)

    def sizes(self) -> torch.Tensor:
        """``(replicas, 2)`` int64: the prey and predators of each replica."""
        cached = self._sizes
        if cached is None or cached[0] is not self.prey or cached[1] is not self.predators:
            b = torch.bincount(self.prey[REPLICA].long(), minlength=self.replicas)
            c = torch.bincount(self.predators[REPLICA].long(), minlength=self.replicas)
            self._sizes = cached = (self.prey, self.predators, torch.stack([b, c], dim=1))
        return cached[2]

    def counts(self) -> torch.Tensor:
        """``(replicas, 3)`` int64: prey, predators and rich cells at step ``t`` (before its moves)."""
        if self.replicas == 1:  # the common single-realisation case, without two bincounts
            b = torch.tensor([self.prey.shape[1]], device=self.rich.device)
            c = torch.tensor([self.predators.shape[1]], device=self.rich.device)
            return torch.stack([b, c, self.rich], dim=1)
        return torch.cat([self.sizes(), self.rich[:, None]], dim=1)

    def tile(self, times: int, seed: int) -> "ABMState":
        """A new batch of ``replicas * times`` realisations: replica ``r`` of this batch becomes
        replicas ``r * times, ..., r * times + times - 1``, identical copies that then diverge under
        a fresh generator seeded with ``seed`` (used to fork one state at the control onset)."""
        times = check_positive_int(times, "times")
        cells = self.rich_from.numel() // self.replicas

        def tile_pool(pool: torch.Tensor) -> torch.Tensor:
            r = pool[REPLICA].long()
            out = pool.repeat_interleave(times, dim=1)
            copy = torch.arange(times, device=pool.device).repeat(pool.shape[1])
            out[REPLICA] = (r.repeat_interleave(times) * times + copy).to(pool.dtype)
            return out

        generator = torch.Generator(device=self.prey.device)
        generator.manual_seed(seed)
        return ABMState(
            t=self.t, replicas=self.replicas * times, prey=tile_pool(self.prey),
            predators=tile_pool(self.predators),
            rich_from=self.rich_from.view(self.replicas, 1, cells).expand(-1, times, -1).reshape(-1).clone(),
            rich=self.rich.repeat_interleave(times), regrow=self.regrow.repeat_interleave(times, dim=0),
            generator=generator)

    def select(self, replicas, seed: int) -> "ABMState":
        """A new batch holding copies of the listed replicas (renumbered ``0, 1, ...``) under a fresh
        generator seeded with ``seed``."""
        keep = torch.as_tensor(list(replicas), dtype=torch.long, device=self.prey.device)
        if keep.numel() == 0 or bool((keep < 0).any()) or bool((keep >= self.replicas).any()):
            raise ValueError(f"replicas must be indices in [0, {self.replicas}), got {keep.tolist()}")
        new_id = torch.full((self.replicas,), -1, dtype=torch.long, device=keep.device)
        new_id[keep] = torch.arange(keep.numel(), device=keep.device)

        def select_pool(pool: torch.Tensor) -> torch.Tensor:
            ids = new_id[pool[REPLICA].long()]
            out = pool[:, ids >= 0].clone()
            out[REPLICA] = ids[ids >= 0].to(pool.dtype)
            return out

        generator = torch.Generator(device=self.prey.device)
        generator.manual_seed(seed)
        cells = self.rich_from.numel() // self.replicas
        return ABMState(t=self.t, replicas=keep.numel(), prey=select_pool(self.prey),
                        predators=select_pool(self.predators),
                        rich_from=self.rich_from.view(self.replicas, cells)[keep].reshape(-1).clone(),
                        rich=self.rich[keep].clone(), regrow=self.regrow[keep].clone(), generator=generator)


class _CellScratch:
    """Per-cell work tensors of one grid size, kept between steps and never cleared between uses.

    ``priority`` (int32) takes the smallest random priority per cell. Each use offsets its
    priorities below those of every earlier use, so a value left from an earlier use never wins and
    the grid needs no reset; only when the offsets run out of int32 is it refilled. ``mark`` (uint8)
    marks cells with a stamp that is new at each use, for the same reason.
    """

    def __init__(self, cells: int, device: torch.device):
        self.nowhere = cells  # one more cell, after the grid's, that no predator is ever on
        self.priority = torch.full((cells + 1,), _NONE, dtype=torch.int32, device=device)
        self.floor = _NONE  # every value in priority is at least floor
        self.mark = torch.zeros(cells + 1, dtype=torch.uint8, device=device)
        self.stamp = 0

    def offset(self, n: int) -> int:
        """The offset of the next ``n`` priorities ``0..n-1``: they all lie below the earlier ones."""
        floor = self.floor - n
        if floor < _INT32_MIN:
            self.priority.fill_(_NONE)
            floor = _NONE - n
        self.floor = floor
        return floor

    def next_stamp(self) -> int:
        if self.stamp == 255:
            self.mark.zero_()
            self.stamp = 0
        self.stamp += 1
        return self.stamp


@dataclass
class _Generation:
    """A pool's deaths and births: ``alive``, a mask over the pool (None where nobody died); the
    indices of the parents; their offspring, already turned and stepped (None where nobody was born)."""

    alive: Optional[torch.Tensor]
    parents: torch.Tensor
    young: Optional[torch.Tensor]


class PredatorPreyABM:
    """NetLogo's Wolf Sheep Predation, batched over replicas (see the module docstring for the rules).

    Args:
        L: side of the periodic grid (the paper: 255).
        initial_prey, initial_predators: ``b_0`` and ``c_0`` (the paper: 2500 and 1250).
        prey_gain, predator_gain: energy per eaten cell / prey, ``kappa_1`` and ``kappa_2`` (4, 20).
        prey_reproduce, predator_reproduce: reproduction probability per step in percent. NetLogo:
            4 for prey (sheep) and 5 for predators (wolves); the paper's text assigns alpha_1 = 4 to
            predators and alpha_2 = 5 to prey, the other way round (see the section).
        regrowth_time: ``tau`` (30).
        rich_fraction: probability that a cell starts rich (NetLogo: ``one-of [green brown]``, 0.5).
        walk: ``"heading"`` (NetLogo) or ``"lattice"``.
        drift: mean displacement along +x per step, in ``[0, 1)`` for the heading walk and
            ``[0, 0.5]`` for the lattice walk.
        device: where the tensors live (default: the CPU).
    """

    def __init__(
        self,
        L: int = 255,
        *,
        initial_prey: int = 2500,
        initial_predators: int = 1250,
        prey_gain: float = 4.0,
        predator_gain: float = 20.0,
        prey_reproduce: float = 4.0,
        predator_reproduce: float = 5.0,
        regrowth_time: int = 30,
        rich_fraction: float = 0.5,
        walk: str = "heading",
        drift: float = 0.0,
        device: Optional[torch.device | str] = None,
    ):
        self.L = check_positive_int(L, "L")
        self.initial_prey = check_nonnegative_int(initial_prey, "initial_prey")
        self.initial_predators = check_nonnegative_int(initial_predators, "initial_predators")
        self.prey_gain = check_nonnegative(prey_gain, "prey_gain")
        self.predator_gain = check_nonnegative(predator_gain, "predator_gain")
        self.prey_reproduce = _check_rate(prey_reproduce, "prey_reproduce")
        self.predator_reproduce = _check_rate(predator_reproduce, "predator_reproduce")
        self.regrowth_time = check_nonnegative_int(regrowth_time, "regrowth_time")
        self.rich_fraction = check_nonnegative(rich_fraction, "rich_fraction")
        if self.rich_fraction > 1:
            raise ValueError(f"rich_fraction must lie in [0, 1], got {rich_fraction!r}")
        if walk not in ("heading", "lattice"):
            raise ValueError(f"walk must be 'heading' or 'lattice', got {walk!r}")
        self.walk = walk
        self.drift = check_nonnegative(drift, "drift")
        if self.drift >= (1.0 if walk == "heading" else 0.5 + 1e-12):
            raise ValueError(f"drift must be below 1 (heading walk) or at most 0.5 (lattice walk), got {drift!r}")
        self.device = check_device(device) or torch.device("cpu")
        # NetLogo's turn: random 50 - random 50 degrees, drawn as one integer in 0..2499.
        self._turns = torch.arange(2500, device=self.device)
        self._turns = (self._turns // 50 - self._turns % 50).to(torch.float32)
        # The finest power-of-two grid on which a position, plus a step and the drift, stays an exact float32.
        self.position_scale = 2 ** min(16, int(math.log2(EXACT_FLOAT32 / (self.L + 2))))
        if self.position_scale < 16:
            raise ValueError(f"L must be below {EXACT_FLOAT32 // 16 - 2} for exact float32 positions, got {L!r}")
        # One step forward at each whole heading (0 is +y, 90 is +x), rounded to the position grid: the
        # table is exact integers, whatever libm computed the sines.
        scale = self.position_scale
        self._step = torch.tensor([[round(math.sin(math.radians(h)) * scale), round(math.cos(math.radians(h)) * scale)]
                                   for h in range(360)], dtype=torch.float32, device=self.device)
        self._drift = float(round(self.drift * scale))  # the drift, on the same grid
        self._extent = float(self.L * scale)
        # A turn by d degrees (d in -49..359: a move's turn or an offspring's random 360) as one index
        # k = heading + d + 49 into tables of the new heading and its step, so that turning, wrapping the
        # heading and looking up the step are gathers from small tables instead of float remainders.
        k = torch.arange(360 + 359 + _TURN_OFFSET, device=self.device)
        wrapped = (k - _TURN_OFFSET) % 360
        self._heading_at = wrapped.to(torch.float32)
        self._step_at = self._step[wrapped].T.contiguous()  # (2, k): rows dx, dy
        self._turn_index = (self._turns + _TURN_OFFSET).long()
        self._inverse_extent = self._wrap_multiplier()
        self._prey_gain = torch.tensor(self.prey_gain, device=self.device)
        self._predator_gain = torch.tensor(self.predator_gain, device=self.device)
        self._scratch: Optional[_CellScratch] = None

    def _wrap_multiplier(self) -> Optional[float]:
        """A float32 ``m`` with ``floor(a * m) = floor(a / extent)`` for every integer position ``a`` that a
        step can reach (``-scale <= a < extent + 2 scale``), so that wrapping is a multiply, a floor and a
        subtraction instead of a float remainder; None where no such ``m`` is found. A correctly rounded
        product is monotone in ``a``, so checking the ends of each range of equal quotient checks them all."""
        E, scale = int(self._extent), self.position_scale
        lo, hi = -scale, E + 2 * scale - 1
        ends = [end for q in range(lo // E, hi // E + 1) for end in (max(q * E, lo), min((q + 1) * E - 1, hi))]
        ends_t = torch.tensor(ends, dtype=torch.float32, device=self.device)
        want = torch.tensor([float(a // E) for a in ends], device=self.device)
        m = torch.tensor(1.0 / E, dtype=torch.float32, device=self.device)
        for _ in range(4):
            if torch.equal(torch.floor(ends_t * m), want):
                return float(m)
            m = torch.nextafter(m, torch.tensor(math.inf, device=self.device))
        return None

    def _wrap(self, xy: torch.Tensor) -> None:
        """Positions back onto the torus, in place: ``a - extent floor(a / extent)``, exact on integers."""
        if self._inverse_extent is None:
            xy.remainder_(self._extent)
        else:
            xy.sub_((xy * self._inverse_extent).floor_(), alpha=self._extent)

    # ----------------------------------------------------------------- set-up
    def init(self, replicas: int, seed: int) -> ABMState:
        """Step 0 of ``replicas`` independent realisations, NetLogo's ``setup``: cells rich with
        probability ``rich_fraction`` (poor ones get a countdown uniform in ``0..tau-1``), animals at
        uniform positions with integer headings, prey energy ``U{0..2 kappa_1 - 1}``, predator
        energy ``U{0..2 kappa_2 - 1}``."""
        replicas = check_positive_int(replicas, "replicas")
        seed = check_nonnegative_int(seed, "seed")
        g = torch.Generator(device=self.device)
        g.manual_seed(seed)
        L, tau, dev = self.L, self.regrowth_time, self.device
        cells = replicas * L * L
        rich = torch.rand(cells, generator=g, device=dev) < self.rich_fraction
        countdown = torch.randint(0, max(tau, 1), (cells,), generator=g, device=dev) if tau > 0 else torch.zeros(cells, dtype=torch.long, device=dev)
        # A poor cell with countdown c turns rich in the regrowth phase of step c: rich from step c + 1.
        rich_from = torch.where(rich, 0, countdown + 1).to(torch.int32)
        regrow = torch.zeros(replicas, tau + 2, dtype=torch.long, device=dev)
        replica_of_cell = torch.arange(replicas, device=dev).repeat_interleave(L * L)
        poor = ~rich
        regrow.index_put_((replica_of_cell[poor], (countdown[poor] + 1) % (tau + 2)),
                          torch.ones(int(poor.sum()), dtype=torch.long, device=dev), accumulate=True)
        n_rich = rich.view(replicas, -1).sum(1)

        def animals(n: int, gain: float) -> torch.Tensor:
            total = n * replicas
            pool = torch.empty(5, total, device=dev)
            pool[X:Y + 1] = torch.randint(0, L * self.position_scale, (2, total), generator=g, device=dev)
            pool[HEADING] = torch.randint(0, 360, (total,), generator=g, device=dev)
            pool[ENERGY] = torch.randint(0, max(int(2 * gain), 1), (total,), generator=g, device=dev)
            pool[REPLICA] = torch.arange(replicas, device=dev).repeat_interleave(n)
            return pool

        return ABMState(t=0, replicas=replicas, prey=animals(self.initial_prey, self.prey_gain),
                        predators=animals(self.initial_predators, self.predator_gain),
                        rich_from=rich_from, rich=n_rich, regrow=regrow, generator=g)

    # ----------------------------------------------------------------- one step
    def step(self, state: ABMState, remove_prey: Optional[torch.Tensor] = None,
             remove_predators: Optional[torch.Tensor] = None) -> ABMState:
        """Advance ``state`` by one step, in place, and return it.

        ``remove_prey`` / ``remove_predators``: ``(replicas,)`` non-negative integer counts removed
        before the step from uniformly chosen individuals of each replica (the control of
        the paper's Eq. (11)); a count above the population removes everyone.
        """
        R = state.replicas
        # per-replica pool sizes, updated from the step's events instead of counted afresh (batches only)
        sizes = state.sizes().clone() if R > 1 else None
        if remove_prey is not None:
            k = self._check_removal(remove_prey, state, "remove_prey")
            state.prey = self._remove(state.prey, k, state, None if sizes is None else sizes[:, 0])
            if sizes is not None:
                sizes[:, 0] -= torch.minimum(k, sizes[:, 0])
        if remove_predators is not None:
            k = self._check_removal(remove_predators, state, "remove_predators")
            state.predators = self._remove(state.predators, k, state, None if sizes is None else sizes[:, 1])
            if sizes is not None:
                sizes[:, 1] -= torch.minimum(k, sizes[:, 1])
        t, g = state.t, state.generator
        tau = self.regrowth_time
        scratch = self._scratch_for(state)

        # 1. prey: move, metabolism, graze, die, reproduce
        prey = state.prey
        self._move(prey, g)
        prey[ENERGY].sub_(1.0)
        cell = self._cell(prey, state.replicas)
        grazing = (state.rich_from.index_select(0, cell) <= t).nonzero().squeeze(1)
        if grazing.numel():
            grazing_cells = cell.index_select(0, grazing)
            winners = self._first_per_cell(grazing_cells, g, scratch)
            eaters = grazing.masked_select(winners)
            prey[ENERGY].index_put_((eaters,), self._prey_gain, accumulate=True)  # eaters are distinct
            state.rich_from.index_fill_(0, grazing_cells.masked_select(winners), t + tau + 1)
            # a single realisation's count needs no bincount
            grazed = eaters.numel() if R == 1 else self._tally(prey, eaters, R)
            state.rich.sub_(grazed)
            state.regrow[:, (t + tau + 1) % (tau + 2)].add_(grazed)
        # The prey pool is gathered once, after the predators ate. Until then the hunt sees the old
        # pool, its dead moved to a cell no predator visits, followed by the offspring.
        generation = self._next_generation(prey, self.prey_reproduce, g, sizes, 0)
        if generation is not None:
            if generation.alive is not None:
                cell = cell.masked_fill_(~generation.alive, scratch.nowhere)
            if generation.young is not None:
                cell = torch.cat([cell, self._cell(generation.young, state.replicas)])

        # 2. predators: move, metabolism, hunt, die, reproduce
        predators = state.predators
        self._move(predators, g)
        predators[ENERGY].sub_(1.0)
        eaten, hunters = self._hunt(cell, self._cell(predators, state.replicas), g, scratch)
        if eaten.numel():
            predators[ENERGY].index_put_((hunters,), self._predator_gain, accumulate=True)
            if sizes is not None:
                replica = prey[REPLICA]
                if generation is not None and generation.young is not None:
                    replica = torch.cat([replica, generation.young[REPLICA]])
                sizes[:, 0] -= torch.bincount(replica.index_select(0, eaten).long(), minlength=R)
        prey = self._assemble(prey, generation, eaten if eaten.numel() else None)
        predators = self._assemble(predators, self._next_generation(predators, self.predator_reproduce, g, sizes, 1))

        # 3. regrowth: cells scheduled for step t + 1 turn rich
        slot = (t + 1) % (tau + 2)
        due = state.regrow[:, slot]
        state.rich.add_(due)
        due.zero_()
        state.prey, state.predators, state.t = prey, predators, t + 1
        if sizes is not None:
            state._sizes = (prey, predators, sizes)
        return state

    def free_run(self, steps: int, replicas: int, seed: int) -> tuple[ABMState, torch.Tensor]:
        """``replicas`` fresh realisations (:meth:`init` with ``seed``) run free for ``steps`` steps: their state
        after them and the counts ``(steps + 1, replicas, 3)``."""
        state = self.init(replicas, seed)
        return state, self.run(state, steps)

    def run(self, state: ABMState, steps: int, progress: bool = False) -> torch.Tensor:
        """Run ``steps`` free steps; returns the counts ``(steps + 1, replicas, 3)`` (prey, predators,
        rich cells) at steps ``t, ..., t + steps``."""
        steps = check_nonnegative_int(steps, "steps")
        iterator = range(steps)
        if progress:
            from tqdm import tqdm
            iterator = tqdm(iterator, desc="ABM", leave=False)
        if state.replicas > 1:
            history = [state.counts()]
            for _ in iterator:
                self.step(state)
                history.append(state.counts())
            return torch.stack(history)
        # one realisation: its counts are the pool sizes and one number, kept as Python ints
        history = [(state.prey.shape[1], state.predators.shape[1], int(state.rich))]
        for _ in iterator:
            self.step(state)
            history.append((state.prey.shape[1], state.predators.shape[1], int(state.rich)))
        return torch.tensor(history, dtype=torch.long, device=state.rich.device).view(-1, 1, 3)

    # ----------------------------------------------------------------- pieces
    def _move(self, pool: torch.Tensor, g: torch.Generator) -> None:
        n, L = pool.shape[1], self.L
        if n == 0:
            return
        if self.walk == "heading":
            turn = self._turn_index.index_select(0, torch.randint(0, 2500, (n,), generator=g, device=pool.device))
            self._turn_and_forward(pool, turn.add_(pool[HEADING].long()))
        else:
            # von Neumann lattice walk: +x with probability 1/4 + drift/2, -x with 1/4 - drift/2.
            r = torch.rand(n, generator=g, device=pool.device)
            p_plus, p_minus = 0.25 + self.drift / 2, 0.25 - self.drift / 2
            dx = (r < p_plus).float() - ((r >= p_plus) & (r < p_plus + p_minus)).float()
            up = (r >= p_plus + p_minus) & (r < p_plus + p_minus + 0.25)
            down = r >= p_plus + p_minus + 0.25
            pool[X].add_(dx, alpha=self.position_scale)
            pool[Y].add_(up.float() - down.float(), alpha=self.position_scale)
            pool[X:Y + 1].remainder_(self._extent)

    def _turn_and_forward(self, pool: torch.Tensor, k: torch.Tensor) -> None:
        """Turn every animal of ``pool`` to heading ``(k - 49) mod 360`` (``k`` = heading + turn + 49),
        then NetLogo's ``fd 1`` (heading 0 is +y, 90 is +x), plus the drift, on the torus; exact."""
        torch.index_select(self._heading_at, 0, k, out=pool[HEADING])
        xy = pool[X:Y + 1]
        xy.add_(self._step_at.index_select(1, k))
        if self._drift:
            pool[X].add_(self._drift)
        self._wrap(xy)

    def positions(self, pool: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The ``x`` and ``y`` of every animal of ``pool`` in cells, in ``[0, L)``."""
        return pool[X] / self.position_scale, pool[Y] / self.position_scale

    def _cell(self, pool: torch.Tensor, replicas: int) -> torch.Tensor:
        L = self.L
        cxy = (pool[X:Y + 1] * (1.0 / self.position_scale)).floor_()  # exact: a power of two
        if replicas * L * L >= EXACT_FLOAT32:  # float32 rounds here: keep the historical order of operations
            return ((pool[REPLICA] * L + cxy[1]) * L + cxy[0]).long()
        cell = torch.add(cxy[0], cxy[1], alpha=L)  # every partial sum is an exact integer
        if replicas > 1:
            cell.add_(pool[REPLICA], alpha=L * L)
        return cell.long()

    def _scratch_for(self, state: ABMState) -> _CellScratch:
        cells = state.rich_from.numel()
        if self._scratch is None or self._scratch.nowhere != cells:
            self._scratch = _CellScratch(cells, self.device)
        return self._scratch

    def _first_per_cell(self, cells: torch.Tensor, g: torch.Generator, scratch: _CellScratch) -> torch.Tensor:
        """A mask over ``cells``: True for one uniformly chosen entry of every distinct cell (the
        smallest of distinct random priorities, so the choice is exact and deterministic on any device)."""
        key = torch.randperm(cells.numel(), generator=g, dtype=torch.int32, device=self.device)
        key.add_(scratch.offset(cells.numel()))
        scratch.priority.scatter_reduce_(0, cells, key, "amin")
        return scratch.priority.index_select(0, cells) == key

    def _hunt(self, prey_cells: torch.Tensor, predator_cells: torch.Tensor, g: torch.Generator,
              scratch: _CellScratch) -> tuple[torch.Tensor, torch.Tensor]:
        """Each predator eats at most one prey of its cell; the predators on a cell eat distinct prey.

        Returns ``(eaten prey indices, indices of the predators that ate)``. In each round, every
        cell that holds both a hungry predator and a prey pairs one random predator with one random
        prey, as NetLogo's one-at-a-time ``eat-sheep`` (``one-of sheep-here``) does.
        """
        empty = torch.empty(0, dtype=torch.long, device=self.device)
        if prey_cells.numel() == 0 or predator_cells.numel() == 0:
            return empty, empty
        # the first meeting looks at every animal, so it skips the index lists
        prey_idx = self._on_marked(prey_cells, predator_cells, scratch)
        pc = prey_cells.index_select(0, prey_idx)
        hunter_idx = self._on_marked(predator_cells, pc, scratch)
        hc = predator_cells.index_select(0, hunter_idx)
        eaten, fed = [], []
        while prey_idx.numel():
            # every remaining cell holds both: its first prey and its first predator form a pair
            meal = self._first_per_cell(pc, g, scratch)
            fed_now = self._first_per_cell(hc, g, scratch)
            eaten.append(prey_idx.masked_select(meal))
            fed.append(hunter_idx.masked_select(fed_now))
            if eaten[-1].numel() == prey_idx.numel() or fed[-1].numel() == hunter_idx.numel():
                break  # no prey or no hungry predator is left
            # the uneaten prey on a cell with a hungry predator, then the hungry predators on a cell
            # with one of those prey
            hungry = fed_now.logical_not_()
            stamp = scratch.next_stamp()
            scratch.mark.index_fill_(0, hc.masked_select(hungry), stamp)
            left = meal.logical_not_().logical_and_(scratch.mark.index_select(0, pc) == stamp).nonzero().squeeze(1)
            if left.numel() == 0:
                break
            prey_idx, pc = prey_idx.index_select(0, left), pc.index_select(0, left)
            stamp = scratch.next_stamp()
            scratch.mark.index_fill_(0, pc, stamp)
            hungry = hungry.logical_and_(scratch.mark.index_select(0, hc) == stamp).nonzero().squeeze(1)
            hunter_idx, hc = hunter_idx.index_select(0, hungry), hc.index_select(0, hungry)
        if not eaten:
            return empty, empty
        return torch.cat(eaten), torch.cat(fed)

    def _on_marked(self, cells: torch.Tensor, marked: torch.Tensor, scratch: _CellScratch) -> torch.Tensor:
        """The indices of the entries of ``cells`` that are among the cells ``marked``."""
        stamp = scratch.next_stamp()
        scratch.mark.index_fill_(0, marked, stamp)
        return (scratch.mark.index_select(0, cells) == stamp).nonzero().squeeze(1)

    @staticmethod
    def _tally(pool: torch.Tensor, idx: torch.Tensor, replicas: int) -> torch.Tensor:
        """How many of the animals ``idx`` of ``pool`` each replica holds."""
        return torch.bincount(pool[REPLICA].index_select(0, idx).long(), minlength=replicas)

    def _next_generation(self, pool: torch.Tensor, rate: float, g: torch.Generator,
                         sizes: Optional[torch.Tensor] = None, column: int = 0) -> Optional[_Generation]:
        """Those with energy below 0 die; each survivor reproduces with probability ``rate`` percent:
        its energy is halved and shared with one offspring, which turns by ``random 360`` degrees and
        steps once. Halves the parents' energy in ``pool`` and returns who survives and the offspring
        (see :meth:`_assemble`), or None where nobody died or was born. ``sizes[:, column]``, where
        given, is updated by the deaths and births of each replica."""
        energy = pool[ENERGY]
        alive = energy >= 0
        births = torch.rand(pool.shape[1], generator=g, device=pool.device) < rate / 100
        births &= alive
        dead, parents = (~alive).nonzero().squeeze(1), births.nonzero().squeeze(1)
        if sizes is not None:
            if dead.numel():
                sizes[:, column] -= self._tally(pool, dead, sizes.shape[0])
            if parents.numel():
                sizes[:, column] += self._tally(pool, parents, sizes.shape[0])
        if dead.numel() == 0 and parents.numel() == 0:
            return None
        young = None
        if parents.numel():
            energy.index_copy_(0, parents, energy.index_select(0, parents).mul_(0.5))
            young = pool.index_select(1, parents)
            turn = torch.randint(0, 360, (parents.numel(),), generator=g, device=pool.device)
            self._turn_and_forward(young, turn.add_(_TURN_OFFSET).add_(young[HEADING].long()))
        return _Generation(alive if dead.numel() else None, parents, young)

    @staticmethod
    def _assemble(pool: torch.Tensor, generation: Optional[_Generation],
                  eaten: Optional[torch.Tensor] = None) -> torch.Tensor:
        """The next pool: the survivors of ``pool`` in order, then the offspring, less the entries
        ``eaten`` of that sequence (numbered as the old pool, the offspring after it). One gather
        from ``pool``, with the offspring written over the copies of their parents."""
        n = pool.shape[1]
        if generation is None and eaten is None:
            return pool
        if eaten is None:  # fewer operations: the survivors, then the parents' copies
            alive, young = generation.alive, generation.young
            survivors = torch.arange(n, device=pool.device) if alive is None else alive.nonzero().squeeze(1)
            if young is None:
                return pool.index_select(1, survivors)
            out = pool.index_select(1, torch.cat([survivors, generation.parents]))
            out[:, survivors.numel():] = young
            return out
        if generation is None or generation.alive is None:
            keep = torch.ones(n, dtype=torch.bool, device=pool.device)
        else:
            keep = generation.alive
        young = None if generation is None else generation.young
        if young is not None:
            keep = torch.cat([keep, torch.ones(young.shape[1], dtype=torch.bool, device=pool.device)])
        if eaten is not None:
            keep.index_fill_(0, eaten, False)
        kept = keep.nonzero().squeeze(1)
        if young is None:
            return pool.index_select(1, kept)
        first_young = int(torch.searchsorted(kept, n))
        offspring = kept[first_young:] - n
        kept[first_young:] = generation.parents.index_select(0, offspring)
        out = pool.index_select(1, kept)
        out[:, first_young:] = young.index_select(1, offspring)
        return out

    def _check_removal(self, k: torch.Tensor, state: ABMState, name: str) -> torch.Tensor:
        if not torch.is_tensor(k) or k.shape != (state.replicas,):
            shape = tuple(k.shape) if torch.is_tensor(k) else type(k).__name__
            raise ValueError(f"{name} must be a tensor of shape ({state.replicas},), got {shape}")
        if k.is_floating_point():
            if not torch.isfinite(k).all() or not torch.equal(k, torch.floor(k)):
                raise ValueError(f"{name} must hold integers")
        if bool((k < 0).any()):
            raise ValueError(f"{name} must be non-negative, got a minimum of {int(k.min())}")
        return k.long().to(self.device)

    def _remove(self, pool: torch.Tensor, k: torch.Tensor, state: ABMState,
                n: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Remove ``k[r]`` uniformly chosen animals of each replica ``r`` (all of them if fewer);
        ``n``: the animals of each replica, where known."""
        if pool.shape[1] == 0 or int(k.sum()) == 0:
            return pool
        g = state.generator
        rep = pool[REPLICA].long()
        if n is None:
            n = torch.bincount(rep, minlength=state.replicas)
        k = torch.minimum(k, n)
        u = torch.rand(pool.shape[1], generator=g, device=pool.device, dtype=torch.float64)
        # The k smallest of n uniforms are a uniform k-subset. Sort only a superset of candidates:
        # those below a threshold that holds k of them with overwhelming probability.
        p = (2.0 * k + 10.0) / n.clamp(min=1)
        cand = (u < p[rep]).nonzero().squeeze(1)
        if bool((torch.bincount(rep[cand], minlength=state.replicas) < k).any()):
            cand = torch.arange(pool.shape[1], device=pool.device)  # rare: fall back to all
        order = torch.argsort(rep[cand].double() + u[cand])
        cand = cand[order]
        rc = rep[cand]
        per_replica = torch.bincount(rc, minlength=state.replicas)
        start = torch.cumsum(per_replica, 0) - per_replica
        rank = torch.arange(cand.numel(), device=pool.device) - start[rc]
        keep = torch.ones(pool.shape[1], dtype=torch.bool, device=pool.device)
        keep[cand[rank < k[rc]]] = False
        return pool.index_select(1, keep.nonzero().squeeze(1))


# ----------------------------------------------------------------------------- the paper's cost J2
def reached_means(x: torch.Tensor, last: int = 100) -> torch.Tensor:
    """The paper's Eqs. (9) and (10): the mean of each replica's ``x`` over its last
    ``last`` steps (``T'``); ``x`` is ``(steps+1, replicas, 2)``, the result ``(replicas, 2)``."""
    last = check_positive_int(last, "last")
    if x.shape[0] - 1 < last:
        raise ValueError(f"last={last} exceeds the {x.shape[0] - 1} steps of x")
    return x[-last:].mean(0)


def j2_loss(means: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The paper's Eq. (8), ``J_2 = (b - b*)^2 + (c - c*)^2``, on the replica average of ``means``
    ``(..., replicas, 2)``: the loss of the expected reached state, one value per leading index."""
    if not torch.is_tensor(means) or means.dim() < 2 or means.shape[-1] != 2:
        raise ValueError(f"means must have shape (..., replicas, 2), got {tuple(getattr(means, 'shape', ()))}")
    targets = torch.as_tensor(targets, dtype=means.dtype, device=means.device)
    return ((means.mean(-2) - targets) ** 2).sum(-1)
