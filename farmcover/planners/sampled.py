"""Sampled-futures rollout: choose the first move by its mean cost over futures the planner samples.

After D. P. Bertsekas, *Rollout, Policy Iteration, and Distributed Reinforcement Learning* (Athena
Scientific, 2020), ch. 2 (rollout with Monte Carlo simulation of the disturbances), with the play-outs of
:mod:`farmcover.planners.frontier_rollout` as the base heuristic: for the ``grid`` model the planner does not
see where the obstacles will go, so it draws futures of their random walk itself, from the obstacles' cells
*now* and the walk's public rules (``clouds.move_every``, the four directions, moves into non-free cells
dropped), with its own generator seeded from the state. Every candidate is played against each sampled
future (a move into a cell an obstacle enters is refused, as in the core) and the greedy frontier play-out
finishes the episode on the same future; the candidate of lowest mean cost is taken. Cost: the makespan
plus ``cover_weight`` times the mean cover step (the sum of the cells' cover steps over the free cells),
which prefers, between equal makespans in expectation, the move that covers sooner.

Beyond a plain rollout over a fixed set of futures:

- **Racing** (after the racing algorithms of O. Maron and A. W. Moore, "Hoeffding races", NIPS 1993):
  futures are drawn in rounds of ``n_samples``; after each round a candidate whose mean cost exceeds the
  leader's by more than ``z`` standard errors of their paired difference leaves, and the race stops once
  the candidates left share one first move, or at ``max_samples``. Clear choices cost one round, close
  ones get up to ``max_samples`` futures (docs/planners.md measures what more futures are worth).
- **Common futures:** every candidate sees the same futures, so their difference is not noise in the
  walk.
- **Pairs before a quiet step:** when the obstacles cannot move before the next move (``t + 1`` is not a
  multiple of ``move_every``), the next decision will know nothing this one does not, so a pair of moves
  is as honest as one: each first move is scored by its best second move, both played against the
  futures unseen. (A play-out sees its future; the pairs push that clairvoyance one obstacle move later.)

The planner reads no forecast and no random draw of the simulator: its actions are the same under
``forecast: none`` and ``forecast: model``. Candidates: every joint first move when there are at most
``max_joint`` of them (5 per drone), else one sweep over the drones, each trying its five moves with the
others' moves fixed (starting from the frontier-rollout's moves); pairs only where they are at most
``max_joint`` (one drone). For cloud models other than ``grid`` it is ``frontier-rollout`` (whose forecast
the scenario's ``forecast`` section sets).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, cast

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.planners.frontier_rollout import FrontierRolloutPlanner, playout
from farmcover.sim.actions import DELTAS, STAY

if TYPE_CHECKING:
    from farmcover.sim.core import Sim


class _ObstacleCells(Protocol):
    """A cloud model with the ``obstacle_cells`` capability: ``cells int64[B, count, 2]`` holds them now."""

    cells: NDArray[np.int64]


@numba.njit(cache=True)
def sample_walks(
    cells: NDArray[np.int64], t: int, walk_free: NDArray[np.bool_], move_every: int, steps: int,
    n_samples: int, seed: int,
) -> NDArray[np.bool_]:  # fmt: skip
    """``bool[n, steps, H, W]``: sampled obstacle shadows at ``t + 1 … t + steps`` (the core's walk rules)."""
    H, W = walk_free.shape
    n_obs = cells.shape[0]
    out = np.zeros((n_samples, steps, H, W), dtype=np.bool_)
    np.random.seed(seed)  # noqa: NPY002 (numba's own generator inside njit, seeded per call)
    cur = np.empty((n_obs, 2), dtype=np.int64)
    for j in range(n_samples):
        cur[:, :] = cells
        for s in range(steps):
            if (t + s + 1) % move_every == 0:
                for i in range(n_obs):
                    d = min(int(np.random.random() * 4.0), 3)  # noqa: NPY002
                    r = cur[i, 0] + DELTAS[d, 0]
                    c = cur[i, 1] + DELTAS[d, 1]
                    if 0 <= r < H and 0 <= c < W and walk_free[r, c]:
                        cur[i, 0] = r
                        cur[i, 1] = c
            for i in range(n_obs):
                out[j, s, cur[i, 0], cur[i, 1]] = True
    return out


@numba.njit(cache=True)
def score_samples(
    free: NDArray[np.bool_], samples: NDArray[np.bool_], cov0: NDArray[np.bool_], pos0: NDArray[np.int64],
    seqs: NDArray[np.int64], max_steps: int, cover_weight: float,
) -> NDArray[np.float64]:  # fmt: skip
    """``float64[m, n]``: the cost of each candidate ``seqs[q]`` (``int64[L, k]``: L joint moves) per sample.

    The L moves are played, one a step, against the sample's first L steps by the core's rules (index
    order; refused into a wall, a shadowed cell or a cell another drone holds), whatever the sample
    does, since they are chosen before any of it is seen; then the greedy play-out finishes on the rest
    of the same sample. Cost: makespan + ``cover_weight`` × (sum of the cells' cover steps) / free
    cells, + 1e-6 × moves refused at the first step (a refused move costs a step like a wait, but counts
    as a collision in the core: it breaks ties).
    """
    H, W = free.shape
    m, L, k = seqs.shape
    n = samples.shape[0]
    out = np.zeros((m, n), dtype=np.float64)
    R = 2 * H * W + 8
    rec = np.zeros((k, R), dtype=np.int64)
    rec_len = np.zeros(k, dtype=np.int64)
    first = np.zeros(k, dtype=np.int64)
    plan = np.zeros((k, 1), dtype=np.int64)
    plan_len = np.zeros(k, dtype=np.int64)
    pos = np.empty_like(pos0)
    left0 = 0
    n_free = 0
    for r in range(H):
        for c in range(W):
            if free[r, c]:
                n_free += 1
                if not cov0[r, c]:
                    left0 += 1
    per_cell = cover_weight / max(n_free, 1) + 1e-12  # cover_weight 0: the sum of cover steps breaks ties
    for q in range(m):
        for j in range(n):
            cov = cov0.copy()
            pos[:, :] = pos0
            left = left0
            total = 0
            bumps = 0
            span = -1
            for s in range(L):
                sh = samples[j, s]
                for i in range(k):
                    a = seqs[q, s, i]
                    if a == 4:
                        continue
                    r = pos[i, 0] + DELTAS[a, 0]
                    c = pos[i, 1] + DELTAS[a, 1]
                    held = not (0 <= r < H and 0 <= c < W) or not free[r, c] or sh[r, c]
                    for o in range(k):
                        if o != i and pos[o, 0] == r and pos[o, 1] == c:
                            held = True
                    if held:
                        if s == 0:
                            bumps += 1
                    else:
                        pos[i, 0] = r
                        pos[i, 1] = c
                for i in range(k):
                    r, c = pos[i, 0], pos[i, 1]
                    if not cov[r, c] and not sh[r, c]:
                        cov[r, c] = True
                        left -= 1
                        total += s + 1
                if left == 0:
                    span = s + 1
                    break
            if span < 0:
                ps, pt = playout(
                    free, samples[j, L:], cov, pos, plan, plan_len, 0, 0.0, max_steps, rec, rec_len, first
                )
                span = L + ps
                total += pt + left * L  # the play-out counts steps from its own start
            out[q, j] = span + per_cell * total + 1e-6 * bumps
    return out


class SampledRolloutPlanner(FrontierRolloutPlanner):
    """``sampled-rollout``: the first move of lowest mean cost over sampled obstacle futures (grid).

    Args:
        n_samples: futures of the obstacles' walk drawn at a time (one round of the race).
        max_samples: the race stops at this many futures even when the leader is not clear.
        z: a candidate leaves the race once its mean cost exceeds the leader's by more than ``z`` standard
            errors of their paired difference.
        cover_weight: weight of the mean cover step (sum of the cells' cover steps / cells) in the cost,
            beside the makespan.
        pair_moves: before a step at which the obstacles cannot move, score pairs of moves (the second
            chosen with what is known now, which is all that will be known then) and give each first move
            its best second move's cost. Only when the pairs are at most ``max_joint``.
        max_work: the most play-out work a race spends, in play-outs × drones × free cells: by default the
            study task's widest race (25 pairs × 2048 futures, one drone, 36 cells), so a larger field or
            fleet gets proportionally fewer futures (never fewer than one round).
        sample_steps: length of each sampled future (the play-outs repeat its last step beyond it).
        max_joint: enumerate every joint first move up to this many, else sweep drone by drone.
        **kwargs: passed to :class:`~farmcover.planners.frontier_rollout.FrontierRolloutPlanner` (other
            cloud models, and the starting moves of the drone-by-drone sweep).
    """

    name = "sampled-rollout"

    def __init__(
        self,
        n_samples: int = 128,
        max_samples: int = 2048,
        z: float = 2.0,
        cover_weight: float = 1.0,
        pair_moves: bool = True,
        max_work: int = 25 * 2048 * 36,
        sample_steps: int = 96,
        max_joint: int = 25,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.n_samples = int(n_samples)
        self.max_samples = max(int(max_samples), self.n_samples)
        self.z = float(z)
        self.cover_weight = float(cover_weight)
        self.pair_moves = bool(pair_moves)
        self.max_work = int(max_work)
        self.sample_steps = int(sample_steps)
        self.max_joint = int(max_joint)

    def act(self, sim: Sim) -> NDArray[np.int64]:
        if not sim.clouds.obstacle_cells or int(sim.clouds_cfg.count) == 0:
            return super().act(sim)
        k = sim.k
        joint = 5**k <= self.max_joint
        base = None if joint else super().act(sim)
        out = np.full((sim.B, k), STAY, dtype=np.int64)
        free = np.ascontiguousarray(sim.passable)  # with settled() as covered: transit has nothing to image
        walk_free = np.ascontiguousarray(sim.clouds.free)
        obstacles = cast("_ObstacleCells", sim.clouds)  # obstacle_cells, checked above, promises cells
        me = int(sim.clouds_cfg.move_every)
        for b in range(sim.B):
            if sim.done[b]:
                continue
            t = int(sim.t[b])
            cells = np.ascontiguousarray(obstacles.cells[b], dtype=np.int64)
            pos = np.ascontiguousarray(sim.pos[b], dtype=np.int64)
            cov = np.ascontiguousarray(sim.settled(b))
            # the same state draws the same futures, whatever the batch and the episode's seed
            seed = (
                t * 1_000_003
                + int(sim.n_covered[b]) * 7919
                + int((pos * [31, 17]).sum())
                + int((cells * [131, 71]).sum()) * 613
            ) % (2**31)
            steps = max(3, min(self.sample_steps, int(sim.max_steps - t) + 1))
            race = _Race(self, free, cov, pos, cells, t, walk_free, me, steps, seed)
            if joint:
                firsts = _possible(_all_joint(k), pos, free)
                seqs = firsts[:, None, :]
                if self.pair_moves and (t + 1) % me != 0:  # the obstacles cannot move before the next move
                    pairs = _pairs(firsts, pos, free, cells, self.max_joint)
                    if pairs is not None:
                        seqs = pairs
                out[b] = seqs[race.best(seqs), 0]
                continue
            assert base is not None
            cur = base[b].copy()
            for i in range(k):
                cands = np.repeat(cur[None, :], 5, axis=0)
                cands[:, i] = np.arange(5)
                cur[i] = cands[race.best(cands[:, None, :]), i]
            out[b] = cur
        return out


class _Race:
    """Candidates raced over rounds of sampled futures (common to all of them) until one first move leads.

    Each round draws ``n_samples`` futures (round r seeded ``seed + 104729 r``) and scores the candidates
    still in the race on them; the leader is the lowest mean cost, and a candidate whose mean exceeds the
    leader's by more than ``z`` standard errors of their paired difference leaves. The race ends when the
    candidates left share one first move, at ``max_samples`` futures, or before a round that would take
    its play-outs past ``max_work``.
    """

    def __init__(
        self, planner: SampledRolloutPlanner, free: NDArray[np.bool_], cov: NDArray[np.bool_],
        pos: NDArray[np.int64], cells: NDArray[np.int64], t: int, walk_free: NDArray[np.bool_], me: int,
        steps: int, seed: int,
    ) -> None:  # fmt: skip
        self.p = planner
        self.free, self.cov, self.pos = free, cov, pos
        self.walk = (cells, t, walk_free, me, steps)
        self.seed = seed
        self.work = int(free.sum()) * len(pos)  # of one play-out
        self.rounds: list[NDArray[np.bool_]] = []

    def _samples(self, r: int) -> NDArray[np.bool_]:
        while len(self.rounds) <= r:  # drawn once, shared by every race of this decision
            s = (self.seed + 104729 * len(self.rounds)) % (2**31)
            self.rounds.append(sample_walks(*self.walk, self.p.n_samples, s))
        return self.rounds[r]

    def best(self, seqs: NDArray[np.int64]) -> int:
        """Index of the winning candidate of ``seqs`` (``int64[m, L, k]``)."""
        m = len(seqs)
        if m == 1:
            return 0
        _, group = np.unique(seqs[:, 0, :], axis=0, return_inverse=True)
        group = group.reshape(-1)
        alive = np.ones(m, dtype=np.bool_)
        cost = np.zeros((m, 0))
        max_rounds = max(1, -(-self.p.max_samples // self.p.n_samples))
        lead = 0
        spent = 0
        for r in range(max_rounds):
            idx = np.flatnonzero(alive)
            work = len(idx) * self.p.n_samples * self.work
            if r > 0 and spent + work > self.p.max_work:
                break
            spent += work
            part = np.full((m, self.p.n_samples), np.inf)
            part[idx] = score_samples(
                self.free,
                self._samples(r),
                self.cov,
                self.pos,
                np.ascontiguousarray(seqs[idx]),
                int(self.p.rollout_steps),
                self.p.cover_weight,
            )
            cost = np.concatenate([cost, part], axis=1)
            mean = np.where(alive, cost.mean(axis=1), np.inf)
            lead = int(np.argmin(mean))
            diff = cost[idx] - cost[lead]
            se = diff.std(axis=1) / np.sqrt(cost.shape[1])
            # out: clearly behind, or differing from the leader by the same amount on every future (more
            # futures cannot change the order)
            alive[idx[(mean[idx] - mean[lead] > self.p.z * se) | (se < 1e-12)]] = False
            alive[lead] = True
            if len(np.unique(group[alive])) == 1:
                break
        return lead


def _all_joint(k: int) -> NDArray[np.int64]:
    grids = np.meshgrid(*([np.arange(5, dtype=np.int64)] * k), indexing="ij")
    return np.stack([g.reshape(-1) for g in grids], axis=1)


def _possible(cands: NDArray[np.int64], pos: NDArray[np.int64], free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The joint moves in which no drone moves off the grid or into a cell that is never free."""
    H, W = free.shape
    r = pos[None, :, 0] + DELTAS[cands, 0]
    c = pos[None, :, 1] + DELTAS[cands, 1]
    inside = (r >= 0) & (r < H) & (c >= 0) & (c < W)
    ok = inside & free[np.clip(r, 0, H - 1), np.clip(c, 0, W - 1)]
    keep = ok.all(axis=1)
    return cands[keep] if keep.any() else cands[-1:]


def _pairs(
    firsts: NDArray[np.int64], pos: NDArray[np.int64], free: NDArray[np.bool_], cells: NDArray[np.int64],
    limit: int,
) -> NDArray[np.int64] | None:  # fmt: skip
    """``int64[m, 2, k]``: each joint first move followed by each joint move possible after it; None (and
    no more built) as soon as there are more than ``limit`` of them.

    Called before a step at which the obstacles cannot move, so where the first move takes the drones is
    known: a move into a cell shadowed now is refused (as is one into a cell an earlier drone holds).
    """
    H, W = free.shape
    shadow = np.zeros((H, W), dtype=np.bool_)
    shadow[cells[:, 0], cells[:, 1]] = True
    out = []
    m = 0
    for first in firsts:
        after = pos.copy()
        for i, a in enumerate(first):
            r, c = after[i] + DELTAS[a]
            if a != STAY and not shadow[r, c] and not ((after[:, 0] == r) & (after[:, 1] == c)).any():
                after[i] = (r, c)
        seconds = _possible(_all_joint(len(first)), after, free)
        m += len(seconds)
        if m > limit:
            return None
        out.append(np.stack([np.repeat(first[None, :], len(seconds), axis=0), seconds], axis=1))
    return np.concatenate(out, axis=0)
