"""Box spaces shaped as gymnasium.spaces.Box, without needing Gymnasium.

``gymnasium.spaces.Box(space.low, space.high, space.shape, space.dtype)`` accepts every
space itorl hands out; ``to_gymnasium(space)`` does that when Gymnasium is installed.
"""

import numpy as np


class Box:
    """A box in R^n: ``low`` and ``high`` per dimension (may be infinite), ``shape`` and ``dtype``."""

    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        self.dtype = np.dtype(dtype)
        low = np.asarray(low, dtype=np.float64)
        high = np.asarray(high, dtype=np.float64)
        self.shape = tuple(shape) if shape is not None else low.shape
        self.low = np.broadcast_to(low, self.shape).astype(self.dtype)
        self.high = np.broadcast_to(high, self.shape).astype(self.dtype)
        if np.any(self.low > self.high):
            raise ValueError("a Box needs low <= high in every dimension")
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        """Uniform inside bounded dimensions, normal where a bound is infinite (Gymnasium's rule)."""
        low, high = self.low.astype(np.float64), self.high.astype(np.float64)
        bounded = np.isfinite(low) & np.isfinite(high)
        out = self._rng.normal(size=self.shape)
        u = self._rng.uniform(size=self.shape)
        out = np.where(bounded, low + u * (high - low), out)
        out = np.where(np.isfinite(low) & ~np.isfinite(high), low + self._rng.exponential(size=self.shape), out)
        out = np.where(~np.isfinite(low) & np.isfinite(high), high - self._rng.exponential(size=self.shape), out)
        return out.astype(self.dtype)

    def contains(self, x):
        """As gymnasium's: a list is taken in this dtype, an array only if it casts safely."""
        x = x if isinstance(x, np.ndarray) else np.asarray(x, dtype=self.dtype)
        return (
            x.shape == self.shape
            and np.can_cast(x.dtype, self.dtype)
            and bool(np.all(x >= self.low))
            and bool(np.all(x <= self.high))
        )

    __contains__ = contains

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (
            isinstance(other, Box)
            and self.shape == other.shape
            and self.dtype == other.dtype
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )


def batch(space, n):
    """The space of ``n`` stacked samples of ``space`` (gymnasium.vector.utils.batch_space)."""
    return Box(
        np.broadcast_to(space.low, (n,) + space.shape),
        np.broadcast_to(space.high, (n,) + space.shape),
        (n,) + space.shape,
        space.dtype,
    )


def to_gymnasium(space):
    """The same space as a gymnasium.spaces.Box (needs Gymnasium)."""
    import gymnasium

    return gymnasium.spaces.Box(space.low, space.high, space.shape, space.dtype)
