"""The Laplace transform of a generalised chi-square, ``L(s) = prod (1 + 2 lam s)^(-nu / 2)``.

Both inversions of :mod:`.gchisq` (the Talbot contour and the Gil-Pelaez rule of
:mod:`.gilpelaez`) and its ``E sqrt`` integral evaluate ``log L`` on many nodes for forms of
hundreds of weights; this is where their time goes.

A form of a production batch has a few large weights and a long tail of small ones.  On a
set of nodes with ``|s| <= s_max``, every weight with ``2 lam s_max <= 1/2`` has a factor
whose logarithm is a convergent series, and all of them together give

    sum_j nu_j log(1 + 2 lam_j s) = sum_{p >= 1} (-1)^(p + 1) (2 s)^p M_p / p,
    M_p = sum_j nu_j lam_j^p,

one polynomial in ``s`` per form instead of one factor per weight and node.  With ``x_j =
2 lam_j s_max <= rho = 1/2`` the terms after the ``P``-th sum to at most ``sum_j nu_j x_j
rho^P / ((P + 1) (1 - rho))``; ``P`` is the least that makes this (half of it is the error
of ``log L``) below 1e-16, so the series is exact to round-off, like the products it
replaces.  Each weight's powers stop where ``x_j^p`` falls below ``tau = 1e-17 / W`` for
every form: the terms so left out of weight ``j`` sum to at most ``nu_j tau / ((p_j + 1)
(1 - rho)) <= nu_j tau``, so at most ``W tau = 1e-17`` in ``log L`` in all (a weight of 1e-3
needs 7 powers, one of 0.2 needs 27, instead of the ``P`` ~ 50 of the largest).
:func:`log_laplace` uses it where the weights come in the sorted runs that
:mod:`.population` produces and enough of them are small; otherwise it multiplies every
factor (:func:`log_laplace_direct`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["log_laplace", "log_laplace_direct"]

_RHO = 0.5            # weights with 2 lam |s| <= _RHO on every node go into the series
_SERIES_TOL = 1e-16   # bound on the series' truncation error in log L
_MIN_SERIES = 24      # fewer small weights than this: multiply them directly
_MAX_GROUPS = 512     # complex nodes: at most this many groups of eight in one product
_LN2 = float(np.log(2.0))
_POWER_TOL = 1e-17    # bound on the powers left out of M_p, in log L (all weights together)


def log_laplace_direct(lam: NDArray, nu: NDArray, s: NDArray) -> NDArray:
    """``log L(s)`` for ``lam (..., W)`` and nodes ``s (..., n)``: shape (..., n).

    Only ``exp`` of the result is ever used, so its imaginary part may be off by multiples of
    ``2 pi``.  When ``nu`` is a run of 2s followed by a run of 1s (the layout
    :mod:`.population` produces), the factors ``(1 + 2 lam s)^(nu / 2)`` are multiplied in
    groups of eight (a pairwise tree, each run padded with factors of 1): on the nodes used
    every factor has a modulus between about 1e-3 and 1e28, so a group can neither overflow
    nor underflow.  At complex nodes the groups are scaled by powers of 2 (exactly) to
    moduli in [0.35, 1) and multiplied together, so each node takes one complex logarithm
    (and the scales' exponents); at real nodes ``s >= 0`` every factor is real and at least
    1, so the 1-dof run needs no square root: half the logarithm of its groups.  Where a
    factor exceeds 1e37 (a contour for a point deep in the left tail) each factor gets its
    own logarithm, so ``L`` underflows to 0 instead of overflowing.
    """
    k = int(np.count_nonzero(nu == 2))
    # far into the left tail (a contour designed for a tiny x) a factor can exceed 1e37,
    # and a product of eight could overflow: take one logarithm per factor there
    # (tested on the bound 1 + 2 max(lam) max|s| >= max|z|, which costs no pass over z)
    huge = lam.size > 0 and s.size > 0 and (
        1.0 + 2.0 * float(np.max(lam)) * float(np.max(np.abs(s))) > 1e37)
    if huge or not (np.all(nu[:k] == 2) and np.all(nu[k:] == 1)):
        z = 1.0 + 2.0 * lam[..., None, :] * s[..., :, None]
        return -0.5 * np.einsum("...nw,w->...n", np.log(z), nu)
    real = not np.iscomplexobj(s) and (s.size == 0 or float(np.min(s)) >= 0.0)
    shape = np.broadcast_shapes(lam.shape[:-1], s.shape[:-1]) + s.shape[-1:]
    out = np.zeros(shape, float if real else complex)
    groups = []
    for part, half in ((lam[..., :k], False), (lam[..., k:], True)):
        if part.shape[-1] == 0:
            continue
        pad = -part.shape[-1] % 8
        if pad:
            part = np.concatenate([part, np.zeros(part.shape[:-1] + (pad,))], axis=-1)
        z = 1.0 + 2.0 * part[..., None, :] * s[..., :, None]
        if half and not real:
            z = np.sqrt(z)
        for _ in range(3):                  # products of 2, 4, 8 neighbours
            z = z[..., 0::2] * z[..., 1::2]
        if real:
            logs = np.sum(np.log(z), axis=-1)
            out -= 0.5 * logs if half else logs
        else:
            groups.append(z)
    if groups:
        z = np.concatenate(groups, axis=-1) if len(groups) > 1 else groups[0]
        if z.shape[-1] > _MAX_GROUPS:
            return out - np.sum(np.log(z), axis=-1)
        # one complex logarithm per node: each group scaled by a power of 2 (exact) to a
        # modulus in [0.35, 1), their product, and the scales' exponents added back
        e = np.frexp(np.abs(z.real) + np.abs(z.imag))[1]
        out -= np.log(np.prod(z * np.ldexp(1.0, -e), axis=-1)) + _LN2 * np.sum(e, axis=-1)
    return out


def log_laplace(lam: NDArray, nu: NDArray, s: NDArray) -> NDArray:
    """``log L(s)`` for forms ``lam (C, W)`` at nodes ``s (C, n)``, the small weights summed
    as one power series (see the module notes); any other shape or layout goes to
    :func:`log_laplace_direct`."""
    if lam.ndim != 2 or s.ndim != 2 or lam.shape[0] != s.shape[0] or lam.shape[1] < _MIN_SERIES:
        return log_laplace_direct(lam, nu, s)
    W = lam.shape[1]
    k = int(np.count_nonzero(nu == 2))
    if not (np.all(nu[:k] == 2) and np.all(nu[k:] == 1)):
        return log_laplace_direct(lam, nu, s)
    s_max = np.max(np.abs(s), axis=1)
    cut = _RHO / (2.0 * np.maximum(s_max, 1e-300))
    ends = []
    for lo, hi in ((0, k), (k, W)):
        part = lam[:, lo:hi]
        if hi - lo > 1 and np.any(part[:, 1:] > part[:, :-1]):   # runs must descend
            return log_laplace_direct(lam, nu, s)
        big = np.count_nonzero(part > cut[:, None], axis=1)
        ends.append(lo + (int(big.max()) if big.size else 0))
    e2, e1 = ends
    if (k - e2) + (W - e1) < _MIN_SERIES:
        return log_laplace_direct(lam, nu, s)
    explicit = np.r_[0:e2, k:e1]
    out = (log_laplace_direct(lam[:, explicit], nu[explicit], s) if explicit.size
           else np.zeros(s.shape, complex if np.iscomplexobj(s) else float))
    runs = [(2.0, lam[:, e2:k]), (1.0, lam[:, e1:])]
    return out - 0.5 * _series(runs, s, s_max)


def _series(runs: list[tuple[float, NDArray]], s: NDArray, s_max: NDArray) -> NDArray:
    """``sum_j nu_j log(1 + 2 lam_j s)`` of descending runs ``(nu, lam (C, w))`` whose
    weights all have ``2 lam s_max <= _RHO``, by the power series in ``s / s_max``."""
    scaled = [(nu, 2.0 * lam * s_max[:, None]) for nu, lam in runs if lam.shape[1]]
    rho = max(float(x[:, 0].max()) for _, x in scaled)
    first = sum(nu * x.sum(axis=1) for nu, x in scaled)                # sum nu x, per form
    if rho <= 0.0:
        return np.zeros(s.shape, s.dtype)
    bound = float(np.max(first)) / (1.0 - rho)
    P = 1
    while bound * rho ** P / (P + 1) > 2.0 * _SERIES_TOL and P < 400:
        P += 1
    M = np.zeros((s.shape[0], P))       # M[:, p - 1] = sum nu x^p
    floor = _POWER_TOL / sum(x.shape[1] for _, x in scaled)
    for nu, x in scaled:
        # the largest useful power of each column: x^p >= floor for some form (the columns'
        # maxima descend with the runs, so the useful columns of each power lead)
        with np.errstate(divide="ignore"):
            top = np.log(floor) / np.log(np.minimum(x.max(axis=0), _RHO))
        useful = np.where(x.max(axis=0) > 0, np.floor(top), 0)
        pw = x.copy()
        for p in range(1, P + 1):
            n = int(np.count_nonzero(useful >= p))
            if n == 0:
                break
            if p > 1:
                pw = pw[:, :n] * x[:, :n]
                pw[pw < 1e-200] = 0.0       # no subnormal products further on
            M[:, p - 1] += nu * pw[:, :n].sum(axis=1)
    a = M * ((-1.0) ** np.arange(P) / np.arange(1, P + 1))[None, :]  # log(1+x) coefficients
    z = s / s_max[:, None]
    acc = np.broadcast_to(a[:, -1:], s.shape).astype(s.dtype)
    for p in range(P - 2, -1, -1):      # Horner: sum_p a_p z^p
        acc = acc * z + a[:, p:p + 1]
    return acc * z
