"""The exported FMUs' noise generator in Python, bit for bit (fmus/common/prng.h).

xoshiro256** (Blackman & Vigna, 2018) seeded by four splitmix64 outputs of the seed, uniform
deviates ``((next >> 11) + 0.5) / 2^53`` on the open interval (0, 1), and standard normal
deviates by the Box-Muller transform, ``sqrt(-2 ln u1) cos(2 pi u2)`` first and the
``sin`` twin on the next call.  The FMU draws ``p`` deviates per sample in output order and
forms ``nu(t) = L e(t)`` with ``R = L L'`` (Cholesky).  ``math.log``/``sin``/``cos`` are the
platform's libm, the one the FMU is linked with, so the stream is identical on one machine and
equal to rounding elsewhere.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Xoshiro256", "innovation_sequence"]

_M64 = (1 << 64) - 1


def _splitmix64(state: int) -> tuple[int, int]:
    state = (state + 0x9E3779B97F4A7C15) & _M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return state, z ^ (z >> 31)


def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (64 - k))) & _M64


class Xoshiro256:
    """xoshiro256** with Box-Muller normals, the generator of ``fmus/common/prng.h``.

    Parameters
    ----------
    seed : int
        The FMU's Integer ``seed`` (a 32-bit signed value; negative seeds are taken modulo
        2^64, as C's ``(uint64_t)(int64_t)seed``).
    """

    def __init__(self, seed: int) -> None:
        x = int(seed) & _M64
        s = []
        for _ in range(4):
            x, z = _splitmix64(x)
            s.append(z)
        self._s = s
        self._spare: float | None = None

    def next_u64(self) -> int:
        """The next 64-bit output."""
        s = self._s
        result = (_rotl((s[1] * 5) & _M64, 7) * 9) & _M64
        t = (s[1] << 17) & _M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self) -> float:
        """A deviate on the open interval (0, 1) from the top 53 bits."""
        return ((self.next_u64() >> 11) + 0.5) * (1.0 / 9007199254740992.0)

    def normal(self) -> float:
        """A standard normal deviate (Box-Muller, the spare kept for the next call)."""
        if self._spare is not None:
            v, self._spare = self._spare, None
            return v
        u1 = self.uniform()
        u2 = self.uniform()
        r = math.sqrt(-2.0 * math.log(u1))
        th = 6.283185307179586 * u2
        self._spare = r * math.sin(th)
        return r * math.cos(th)


def innovation_sequence(R: np.ndarray, n_samples: int, *, seed: int) -> np.ndarray:
    """The innovations ``nu(0..n_samples-1)`` an exported model FMU draws with ``seed``.

    Parameters
    ----------
    R : (p, p) array_like
        Innovation covariance (the model's ``R``).
    n_samples : int
    seed : int
        The FMU's ``seed`` parameter.

    Returns
    -------
    (n_samples, p) ndarray
        ``nu(t) = L e(t)`` with ``L`` the lower Cholesky factor of ``R`` and ``e(t)`` the next
        ``p`` normal deviates of :class:`Xoshiro256`.
    """
    R = np.atleast_2d(np.asarray(R, dtype=float))
    p = R.shape[0]
    L = np.linalg.cholesky(R)
    gen = Xoshiro256(seed)
    e = np.array([[gen.normal() for _ in range(p)] for _ in range(int(n_samples))]).reshape(-1, p)
    # row by row, summing l = 0..i in order as the C loop does
    nu = np.zeros_like(e)
    for i in range(p):
        acc = np.zeros(e.shape[0])
        for l in range(i + 1):
            acc = acc + L[i, l] * e[:, l]
        nu[:, i] = acc
    return nu
