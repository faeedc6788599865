"""Exact random response of a piecewise-constant mesh stiffness: no harmonic truncation.

:func:`~gearmj.analytic.lptv.levelpower.cycle_power` gives, for one error frequency, the cycle
mean of ``|y|^2`` of every output with every harmonic kept (level by level, in closed form).

The frequency integral ``2 int S_m(w) P(w) dw`` over the positive band is adaptive
Gauss-Kronrod (7 and 15 points).  The integrand is analytic in a strip whose half-width is
the smallest decay rate ``g = -log|mu|_max / T`` of the Floquet multipliers (its poles are
``Im(eta) + k w0 - i Re(eta)`` for every ``k``), so the band starts cut into panels of length
``4 g`` (the 7-point rule then sees every pole) and a panel is halved until its
``|K15 - G7|``, relative to each output's total, is below its share of the tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.htf import RandomResponse
from gearmj.analytic.lptv.levelpower import SegmentForm, cycle_power, segment_form

__all__ = ["kronrod_rule", "initial_panels", "panel_quadrature", "SegmentForm", "segment_form",
           "cycle_power", "exact_random_response", "KRONROD_NODES", "KRONROD_WEIGHTS",
           "GAUSS_WEIGHTS"]

#: Kronrod nodes on [0, 1] of the 15-point rule (the 7-point Gauss nodes are 1, 3, 5, 7)
KRONROD_NODES = np.array([
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.0])
#: their weights
KRONROD_WEIGHTS = np.array([
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714])
#: weights of the 7-point Gauss rule at the nodes 1, 3, 5, 7 of :data:`KRONROD_NODES`
GAUSS_WEIGHTS = np.array([
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327])
#: initial panel length in units of the strip half-width ``g``
PANEL_WIDTHS = 4.0
#: most panels before the quadrature gives up
MAX_PANELS = 20000
#: most frequency nodes evaluated at once
CHUNK_NODES = 600
#: complex entries of the level start states held at once (``levels x states x nodes``, about
#: 64 MiB): fewer nodes per chunk for a long common period
CHUNK_ENTRIES = 1 << 22


def kronrod_rule() -> tuple[NDArray, NDArray, NDArray]:
    """Nodes on [-1, 1], Kronrod and Gauss weights (zero off the Gauss nodes) of G7-K15."""
    x = np.concatenate([-KRONROD_NODES[:-1], KRONROD_NODES[::-1]])
    wk = np.concatenate([KRONROD_WEIGHTS[:-1], KRONROD_WEIGHTS[::-1]])
    wg = np.zeros(15)
    g = np.concatenate([GAUSS_WEIGHTS[:-1], GAUSS_WEIGHTS[::-1]])
    wg[1::2] = g
    return x, wk, wg


def initial_panels(spectra: Sequence[ErrorSpectrum],
                   strip: float) -> list[tuple[int, float, float]]:
    """``(mesh, lo, hi)`` panels of at most ``PANEL_WIDTHS * strip`` over each positive band,
    cut at the spectrum's own nodes."""
    out = []
    for m, s in enumerate(spectra):
        if s.variance_m2 == 0.0:
            continue
        lo, hi = s.band_rad_s
        edges = np.unique(np.clip(np.r_[lo, hi, np.asarray(getattr(s, "omega_rad_s", ()),
                                                               float)], lo, hi))
        for a, b in zip(edges[:-1], edges[1:]):
            k = max(1, int(np.ceil((b - a) / (PANEL_WIDTHS * strip))))
            e = np.linspace(a, b, k + 1)
            out.extend((m, float(x), float(y)) for x, y in zip(e[:-1], e[1:]))
    return out


def panel_quadrature(spectra: Sequence[ErrorSpectrum], strip: float, evaluate, *, rtol: float,
                     nout: int, extra_shape: tuple[int, ...] = (),
                     too_slow: str) -> tuple[NDArray, NDArray, NDArray | None, int]:
    """Adaptive G7-K15 integral of ``2 S_m(w) f(m, w)`` over every mesh's positive band.

    The bands start as :func:`initial_panels` of width ``min(strip, total width)``; a panel is
    halved until its ``|K15 - G7|``, relative to each output's running total, is below its
    share ``rtol (b - a) / total width`` for every output.

    Parameters
    ----------
    spectra : sequence of ErrorSpectrum
        Two-sided error PSD of each mesh; at least one with a non-zero variance.
    strip : float
        Half-width of the integrand's analytic strip [rad/s] (``inf``: none).
    evaluate : callable
        ``evaluate(mesh, w) -> (f, extra)`` at the nodes (mesh indices and frequencies
        [rad/s]): ``f`` of shape (N, nout), and ``extra`` of shape (N, *extra_shape) that is
        integrated alongside with the 15-point rule (``None`` without ``extra_shape``).
    rtol : float
        Relative accuracy of every output.
    nout : int
        Outputs of ``f``.
    extra_shape : tuple of int
        Shape of each node's ``extra`` (empty: none).
    too_slow : str
        The message of the :class:`InputError` raised past :data:`MAX_PANELS` panels.

    Returns
    -------
    integral, error : ndarray, shape (nout,)
        The K15 integral and the sum of the accepted panels' ``|K15 - G7|``.
    extra : ndarray, shape extra_shape, or None
        The K15 integral of ``2 S extra``.
    nodes : int
        Frequency nodes evaluated.
    """
    sp = tuple(spectra)
    width = sum(b - a for a, b in (s.band_rad_s for s in sp if s.variance_m2 > 0.0))
    pending = initial_panels(sp, min(strip, width))
    x, wk, wg = kronrod_rule()
    done_k, done_e = np.zeros(nout), np.zeros(nout)
    done_x = np.zeros(extra_shape) if extra_shape else None
    ones = (1,) * len(extra_shape)
    nodes = 0
    while pending:
        if nodes > 15 * MAX_PANELS:
            raise InputError(too_slow)
        P = len(pending)
        mesh = np.repeat([q[0] for q in pending], 15)
        a = np.array([q[1] for q in pending])[:, None]
        b = np.array([q[2] for q in pending])[:, None]
        w = (0.5 * (a + b) + 0.5 * (b - a) * x).ravel()
        half = (0.5 * (b - a)).ravel()
        dens = np.empty(w.size)
        for m in np.unique(mesh):
            on = mesh == m
            dens[on] = 2.0 * sp[m].S(w[on])  # both signs of w
        power, extra = evaluate(mesh, w)
        f = (dens[:, None] * power).reshape(P, 15, nout)
        ik = half[:, None] * np.einsum("pqd,q->pd", f, wk)
        ig = half[:, None] * np.einsum("pqd,q->pd", f, wg)
        nodes += w.size
        total = done_k + ik.sum(axis=0)
        scale = np.where(total > 0, total, np.inf)
        ok = (np.abs(ik - ig) / scale).max(axis=1) <= rtol * (b - a).ravel() / width
        done_k += ik[ok].sum(axis=0)
        done_e += np.abs(ik - ig)[ok].sum(axis=0)
        if done_x is not None:
            g = (dens.reshape((-1,) + ones) * extra).reshape((P, 15) + tuple(extra_shape))
            done_x += (half.reshape((-1,) + ones)
                       * np.einsum("pq...,q->p...", g, wk))[ok].sum(axis=0)
        nxt = []
        for q, good, lo, hi in zip(pending, ok, a.ravel(), b.ravel()):
            if not good:
                mid = 0.5 * (lo + hi)
                nxt.extend([(q[0], float(lo), float(mid)), (q[0], float(mid), float(hi))])
        pending = nxt
    return done_k, done_e, done_x, nodes


def exact_random_response(form: SegmentForm, spectra: Sequence[ErrorSpectrum],
                          floquet_multipliers: ArrayLike, *, rtol: float,
                          n_phases: int = 32, phases: ArrayLike | None = None,
                          levels: ArrayLike | None = None) -> RandomResponse:
    """Cycle-averaged and phase-resolved variance of every output, with no truncation.

    Parameters
    ----------
    form : SegmentForm
        From :func:`segment_form`.
    spectra : sequence of ErrorSpectrum
        Two-sided error PSD of each mesh (independent errors).
    floquet_multipliers : array_like
        Of the model (their largest modulus fixes the analytic strip of the integrand).
    rtol : float
        Relative accuracy asked of the frequency quadrature: the panels are halved until
        the sum of their ``|K15 - G7|`` is below ``rtol`` of every output's variance.
    n_phases : int
        Uniform base phases ``k / n_phases`` where the variance is reported (0: none).
    phases : array_like, optional
        Base phases ``t / T`` where the variance is reported instead (e.g. a run's sample
        grid); ``n_phases`` is then ignored.
    levels : array_like of int, optional
        With ``phases``: the level of each phase (:func:`cycle_power`), e.g. the side of a
        switch that a sampled run takes.

    Returns
    -------
    RandomResponse
        Cycle-averaged variance and the variance at each phase of every output; its
        ``quadrature_error`` is the largest relative ``sum |K15 - G7|`` over the outputs (a
        bound on the 7-point rule, so well above the error of the 15-point answer).

    Raises
    ------
    InputError
        For a wrong number of spectra, or if :data:`MAX_PANELS` panels do not reach ``rtol``.
    """
    sp = tuple(spectra)
    nm = form.inputs.shape[1]
    if len(sp) != nm:
        raise InputError(f"{len(sp)} error spectra given for {nm} mesh(es)")
    nout, n_state = form.rows.shape[1], form.lam.shape[1]
    if phases is None:
        phases = np.arange(n_phases) / n_phases if n_phases else np.zeros(0)
    phases = np.atleast_1d(np.asarray(phases, float))
    n_phases = phases.size
    mu = float(np.max(np.abs(np.asarray(floquet_multipliers, complex))))
    strip = -np.log(mu) / form.period_s if 0.0 < mu < 1.0 else np.inf
    bands = [s.band_rad_s for s in sp if s.variance_m2 > 0.0]
    if not bands:
        return RandomResponse(np.zeros(nout), phases, np.zeros((n_phases, nout)), 0.0, 0)

    def evaluate(mesh: NDArray, w: NDArray) -> tuple[NDArray, NDArray]:
        power = np.empty((w.size, nout))
        at = np.empty((w.size, n_phases, nout))
        step = int(np.clip(CHUNK_ENTRIES // (form.combo.size * form.lam.shape[1]), 15,
                           CHUNK_NODES))
        # and few enough that the phase-resolved values (nodes x phases x outputs) fit too
        step = max(1, min(step, CHUNK_ENTRIES // max(n_phases * max(nout, n_state), 1)))
        for i in range(0, w.size, step):
            sl = slice(i, i + step)
            power[sl], at[sl] = cycle_power(form, mesh[sl], w[sl], phases=phases,
                                            levels=levels)
        return power, at

    done_k, done_e, done_at, nodes = panel_quadrature(
        sp, strip, evaluate, rtol=rtol, nout=nout, extra_shape=(n_phases, nout),
        too_slow=(f"the frequency quadrature did not reach {rtol:g} with {MAX_PANELS} "
                  "panels; raise --rtol"))
    scale = np.where(done_k > 0, done_k, np.inf)
    return RandomResponse(done_k, phases, done_at, float(np.max(done_e / scale, initial=0.0)),
                          nodes)
