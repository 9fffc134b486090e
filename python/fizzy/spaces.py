"""Observation and action spaces: gymnasium.spaces.Box when gymnasium is importable,
otherwise a small Box with the same attributes and methods the toolkit and common
learners use (shape, dtype, low, high, sample(), contains(), seed())."""

import numpy as np

try:  # pragma: no cover - depends on the machine
    import gymnasium as _gymnasium
    from gymnasium.spaces import Box as Box

    HAVE_GYMNASIUM = True
except ImportError:
    _gymnasium = None
    HAVE_GYMNASIUM = False

    class Box:
        """A box in R^n: every component x[i] in [low[i], high[i]] (bounds may be infinite).

        A stand-in for gymnasium.spaces.Box with its constructor and its main attributes:
        ``Box(low, high, shape=None, dtype=np.float32, seed=None)``.
        """

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            self.dtype = np.dtype(dtype)
            if shape is None:
                shape = np.broadcast(np.asarray(low), np.asarray(high)).shape
            self.shape = tuple(int(s) for s in shape)
            self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
            self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
            if np.any(self.low > self.high):
                raise ValueError("Box: low must be <= high")
            self._rng = np.random.default_rng(seed)

        def seed(self, seed=None):
            """Reseeds sample(); returns [seed] as gymnasium does."""
            self._rng = np.random.default_rng(seed)
            return [seed]

        @property
        def np_random(self):
            return self._rng

        def sample(self):
            """A random point: uniform on bounded components, normal on unbounded ones,
            shifted exponential on half-bounded ones (gymnasium's rule)."""
            low = self.low.astype(np.float64)
            high = self.high.astype(np.float64)
            out = np.empty(self.shape)
            lo_f, hi_f = np.isfinite(low), np.isfinite(high)
            both = lo_f & hi_f
            out[both] = self._rng.uniform(low[both], high[both])
            none = ~lo_f & ~hi_f
            out[none] = self._rng.normal(size=int(none.sum()))
            lo_only = lo_f & ~hi_f
            out[lo_only] = low[lo_only] + self._rng.exponential(size=int(lo_only.sum()))
            hi_only = ~lo_f & hi_f
            out[hi_only] = high[hi_only] - self._rng.exponential(size=int(hi_only.sum()))
            return out.astype(self.dtype)

        def contains(self, x):
            """True if x has this shape, a dtype that casts to this one, and lies inside."""
            if not isinstance(x, np.ndarray):
                try:
                    x = np.asarray(x, dtype=self.dtype)
                except (ValueError, TypeError):
                    return False
            if x.shape != self.shape or not np.can_cast(x.dtype, self.dtype):
                return False
            return bool(np.all(x >= self.low) and np.all(x <= self.high))

        def __contains__(self, x):
            return self.contains(x)

        def __eq__(self, other):
            return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                    and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"
