"""Chebyshev-Lobatto collocation tools used by the spectral blend-arc integrator.

Nodes are ordered *ascending* on [a, b], s_j = -cos(pi j / N), j = 0..N, mapped affinely.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@lru_cache(maxsize=32)
def _reference(n: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Nodes s (ascending on [-1, 1]), differentiation matrix d/ds, barycentric weights and the
    values-to-coefficients matrix for degree n (Trefethen, Spectral Methods in MATLAB, cheb.m).
    """
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)  # descending
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))
    # s = -x: d/ds = -d/dx, same index order (ascending in s)
    s = -x
    ds = -d
    bary = (-1.0) ** j * np.where((j == 0) | (j == n), 0.5, 1.0)
    # coefficients a_k of sum a_k T_k(x) from values at x_j (DCT-I)
    k = j[:, None]
    to_coef = (2.0 / n) * np.cos(np.pi * k * j[None, :] / n)
    to_coef[:, [0, n]] *= 0.5
    to_coef[[0, n], :] *= 0.5
    out = tuple(np.asarray(arr, dtype=np.float64) for arr in (s, ds, bary, to_coef))
    for arr in out:
        arr.setflags(write=False)
    return out[0], out[1], out[2], out[3]


def nodes(a: float, b: float, n: int) -> FloatArray:
    """N + 1 Chebyshev-Lobatto nodes on [a, b], ascending, with nodes[0] = a and nodes[n] = b."""
    s = _reference(n)[0]
    out = a + (s + 1.0) * (0.5 * (b - a))
    out[0], out[-1] = a, b
    return out


@lru_cache(maxsize=32)
def _integration_reference(n: int) -> FloatArray:
    """Spectral integration on [-1, 1]: S @ f = F at the nodes, F' = f collocated at nodes 1..n
    and F(-1) = 0 (the inverse of the differentiation matrix with its first row replaced).
    """
    a = _reference(n)[1].copy()
    a[0, :] = 0.0
    a[0, 0] = 1.0
    s = np.asarray(np.linalg.inv(a), dtype=np.float64)
    s[:, 0] = 0.0
    s.setflags(write=False)
    return s


def integration_matrix(a: float, b: float, n: int) -> FloatArray:
    """S on [a, b]: ``S @ f`` are the values at the nodes of the antiderivative of ``f`` that is
    zero at ``a`` (spectrally accurate for smooth f).
    """
    return _integration_reference(n) * (0.5 * (b - a))


def tail(values: FloatArray, n: int) -> float:
    """Size of the two highest Chebyshev coefficients relative to the largest (resolution check)."""
    coef = _reference(n)[3] @ values
    scale = float(np.max(np.abs(coef))) or 1.0
    return float(np.max(np.abs(coef[-2:]))) / scale


def interpolate(a: float, b: float, n: int, values: FloatArray, u: FloatArray) -> FloatArray:
    """Barycentric interpolation of nodal ``values`` (shape (n+1,) or (n+1, m)) at points ``u``."""
    s_nodes = _reference(n)[0]
    w = _reference(n)[2]
    s = (2.0 * np.asarray(u, float) - (a + b)) / (b - a)
    diff = s[..., None] - s_nodes
    exact = diff == 0.0
    diff = np.where(exact, 1.0, diff)
    k = w / diff
    vals = np.asarray(values, float)
    if vals.ndim == 1:
        out = (k @ vals) / k.sum(axis=-1)
    else:
        out = (k @ vals) / k.sum(axis=-1)[..., None]
    hit = exact.any(axis=-1)
    if np.any(hit):
        idx = np.argmax(exact, axis=-1)
        out = np.where(hit if vals.ndim == 1 else hit[..., None], vals[idx], out)
    return out
