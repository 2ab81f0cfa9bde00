"""Per-environment random streams, buffered so that batched kernels can draw from them.

Every environment ``b`` owns one :class:`numpy.random.Generator` made with ``np.random.default_rng(seed)``
from its reset seed. Calling B generators once per step would be a Python loop over the batch, so each
generator fills a block of ``block`` uniform doubles in ``[0, 1)`` at a time; the numba kernels take the
next value of row ``b`` with :func:`next_uniform`. Before a kernel that may draw up to ``need`` values per
environment runs, :meth:`BatchRng.ensure` refills the rows that have fewer than ``need`` values left (the
remaining values of such a row are discarded). Whether and when a row is refilled depends only on that
environment's own draws, so an environment's stream, and therefore its trajectory, is the same whatever
the batch size and whatever the other environments in the batch do.

``reset`` without a seed keeps the row and its generator: the stream continues where it was.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


class BatchRng:
    """B buffered generators (one per environment).

    Attributes:
        buf: ``float64[B, block]`` uniforms of each environment's stream.
        pos: ``int64[B]`` index of the next unused value of each row (``block`` when empty).
    """

    def __init__(self, batch_size: int, block: int = 4096) -> None:
        self.block = int(block)
        self.gens: list[np.random.Generator | None] = [None] * batch_size
        self.buf = np.zeros((batch_size, self.block), dtype=np.float64)
        self.pos = np.full(batch_size, self.block, dtype=np.int64)

    def seed(self, b: int, seed: int | None) -> None:
        """Give environment ``b`` a fresh generator ``default_rng(seed)``; ``None`` keeps the stream."""
        if seed is None:
            if self.gens[b] is None:
                self.gens[b] = np.random.default_rng()
            return
        self.gens[b] = np.random.default_rng(seed)
        self.pos[b] = self.block

    def perturb(self, seed: int) -> None:
        """Replace every value not yet drawn and reseed every generator (the causality test's counterfactual:
        the same past, another future)."""
        gen = np.random.default_rng(seed)
        for b in range(self.buf.shape[0]):
            p = int(self.pos[b])
            self.buf[b, p:] = gen.random(self.block - p)
            self.gens[b] = np.random.default_rng(gen.integers(2**63))

    def ensure(self, ids: NDArray[np.int64] | None, need: int) -> None:
        """Refill the rows of ``ids`` (all when None) that have fewer than ``need`` values left."""
        if need > self.block:
            raise ValueError(f"a kernel needs {need} random values, more than the block of {self.block}")
        if ids is None:
            low = np.flatnonzero(self.pos > self.block - need)
        else:
            low = ids[self.pos[ids] > self.block - need]
        for b in low.tolist():
            gen = self.gens[b]
            if gen is None:
                gen = self.gens[b] = np.random.default_rng()
            self.buf[b] = gen.random(self.block)
            self.pos[b] = 0


@numba.njit(cache=True)
def next_uniform(buf: NDArray[np.float64], pos: NDArray[np.int64], b: int) -> float:
    """The next uniform of environment ``b``'s stream."""
    u = buf[b, pos[b]]
    pos[b] += 1
    return u


@numba.njit(cache=True)
def next_normal_pair(buf: NDArray[np.float64], pos: NDArray[np.int64], b: int) -> tuple[float, float]:
    """Two independent standard normals from two uniforms (Box–Muller)."""
    u1 = 1.0 - next_uniform(buf, pos, b)  # in (0, 1], keeps log finite
    u2 = next_uniform(buf, pos, b)
    rad = math.sqrt(-2.0 * math.log(u1))
    return rad * math.cos(2.0 * math.pi * u2), rad * math.sin(2.0 * math.pi * u2)


@numba.njit(cache=True)
def poisson_from_uniform(u: float, mean: float, cap: int) -> int:
    """Poisson(``mean``) by inversion of one uniform, at most ``cap`` (normal approximation above 500)."""
    if mean <= 0.0:
        return 0
    if mean > 500.0:
        # inverse normal CDF is not in numba; a quantile from the logistic approximation is close enough
        # for the cloud counts of very large fields, where only the mean matters
        z = math.log(u / (1.0 - u + 1e-300) + 1e-300) / 1.702
        n = int(mean + z * math.sqrt(mean) + 0.5)
        return max(0, min(cap, n))
    p = math.exp(-mean)
    cdf = p
    n = 0
    while u > cdf and n < cap:
        n += 1
        p *= mean / n
        cdf += p
        if p < 1e-300 and n > mean:
            break
    return n
