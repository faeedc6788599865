"""Cycle power of a piecewise-constant mesh for one error frequency: every harmonic kept.

For an error ``e_m(t) = exp(i w t)`` on mesh ``m`` the steady state is ``z(t) = exp(i w t)
zeta(t)`` with ``zeta`` periodic over the common period ``T``.  On a level ``s`` of constant
stiffnesses (start ``t_s``, length ``h_s``, state matrix ``A_c = V_c diag(lam_c) V_c^-1`` of
its stiffness combination ``c``) the rotating state obeys ``zeta' = (A_c - i w) zeta + B_m
d_c`` with ``d_c = -(k_{m,c} + i w c_m)``, so in the modal coordinates of ``A_c``

    x(tau) = g_c + exp((lam_c - i w) tau) a_s,      g_c = V_c^-1 B_m d_c / (i w - lam_c),

and the level hands ``x`` on to the next one through ``V_{c'}^-1 V_c``.  Going once round the
period from ``x = 0`` gives the forced part ``f(w)`` of ``x(T) = exp(-i w T) M x(0) + f``
(``M`` the monodromy in the modal coordinates of level 0); ``(I - exp(-i w T) M) x(0) = f``
closes it, and the free motion ``P_s x(0)`` from the start of the period (the products
``P_s`` of the level maps, once per speed) added to the forced part gives every level's
start state.

Each output is ``y = U_c x + d_c f_d`` on level ``s`` (``U_c = output_rows(k_c) V_c``; the
mesh-force part ``f_d = feed[d, m]``), so its cycle mean square is a sum of closed forms::

    (1/T) sum_c [ H_c |r_cd|^2 + 2 Re conj(r_cd) U_cd . (E_c / (lam_c - i w))
                  + sum_jl conj(U_cdj) U_cdl X_c,jl / (conj(lam_j) + lam_l) ],

with ``r_cd = U_cd . g_c + d_c f_d``, ``H_c`` the time spent in combination ``c``, ``E_c =
sum_s (a~_s - a_s)`` and ``X_c = sum_s (conj(a~_s) a~_s^T - conj(a_s) a_s^T)`` over its levels
(``a~_s = exp((lam - i w) h_s) a_s``, the amplitude at the level's end).  By Parseval this is
``sum_n |G_n(w)|^2`` of the harmonic transfer functions with every harmonic kept, and at a
phase ``t`` the value ``|y(t)|^2`` itself: both exact, the mesh forces with their jumps
included.  :mod:`gearmj.analytic.lptv.exactrandom` integrates it over the error spectra.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.lptv.model import LptvModel
from gearmj.analytic.lptv.threads import single_blas_thread

__all__ = ["SegmentForm", "segment_form", "cycle_power"]

#: eigenvector conditioning above which a level's decomposition is not trusted
MAX_CONDITION = 1e8


@dataclasses.dataclass(frozen=True, eq=False)
class SegmentForm:
    """What every frequency of :func:`cycle_power` needs, computed once per model and speed.

    The levels are grouped by *transition*, the pair (combination of the level before,
    combination of the level); :attr:`order` sorts them so, and :attr:`slices` cuts the
    sorted levels into the transitions :attr:`pairs`.

    Attributes
    ----------
    period_s : float
        Common period ``T`` [s].
    combo : ndarray of int, shape (S,)
        Stiffness combination of each level, in time order.
    k : ndarray, shape (C, nmesh)
        Mesh stiffnesses of each combination [N/m].
    lam : ndarray of complex, shape (C, 2m)
        Eigenvalues of each combination's state matrix [1/s].
    inputs : ndarray of complex, shape (C, nmesh, 2m)
        ``V_c^-1 B_m``.
    rows : ndarray of complex, shape (C, nout, 2m)
        Output rows in modal coordinates, ``U_c = output_rows(k_c) V_c``.
    hand_t : ndarray of complex, shape (S, 2m, 2m)
        Transpose of ``V_{c(s+1)}^-1 V_{c(s)}``, level ``s`` to the next (the last to level
        0); the states are rows.
    reach_t : ndarray of complex, shape (S, 2m, 2m)
        Transposes of ``P_s``, the free motion from the start of the period to the start of
        level ``s`` in its modal coordinates (without ``exp(-i w t_s)``), levels sorted by
        transition.
    decay : ndarray of complex, shape (S, 2m)
        ``exp(lam_c h_s)``.
    width_s, start_s : ndarray, shape (S,)
        Level lengths ``h_s`` and starts ``t_s`` [s].
    monodromy : ndarray of complex, shape (2m, 2m)
        ``M`` in the modal coordinates of level 0 (without the ``exp(-i w T)``).
    gram : ndarray, shape (C, 2 * 2m * 2m, nout)
        ``Q_c[(j, l), d] = conj(U_dj) U_dl / (conj(lam_j) + lam_l)``, its real and minus its
        imaginary part interleaved (so that a complex ``X`` seen as floats gives ``Re(X .
        Q)`` in one real product).
    weight : ndarray, shape (R, 2 * 2m * 2m, nout)
        ``back^H Q_p back - Q_c`` of each transition ``(p, c)`` in the same form: what the
        Gram matrix of the start states of its levels contributes to the cycle integral.
    back : ndarray of complex, shape (R, 2m, 2m)
        ``V_p^-1 V_c``: a level's start state in the modal coordinates of the level before.
    pairs : ndarray of int, shape (R, 2)
        The transitions ``(p, c)``.
    order, pos : ndarray of int, shape (S,)
        Levels sorted by transition, and each level's place in that order.
    slices : tuple of slice
        The sorted levels of each transition.
    time_in : ndarray, shape (C,)
        ``H_c``, the time spent in each combination per period [s].
    feed : ndarray, shape (nout, nmesh)
        Mesh-force parts of the outputs.
    mesh_c : ndarray, shape (nmesh,)
        Mesh dampings [N s/m].
    """

    period_s: float
    combo: NDArray[np.int64]
    k: NDArray[np.float64]
    lam: NDArray[np.complex128]
    inputs: NDArray[np.complex128]
    rows: NDArray[np.complex128]
    hand_t: NDArray[np.complex128]
    reach_t: NDArray[np.complex128]
    decay: NDArray[np.complex128]
    width_s: NDArray[np.float64]
    start_s: NDArray[np.float64]
    monodromy: NDArray[np.complex128]
    gram: NDArray[np.complex128]
    weight: NDArray[np.complex128]
    back: NDArray[np.complex128]
    pairs: NDArray[np.int64]
    order: NDArray[np.int64]
    pos: NDArray[np.int64]
    slices: tuple[slice, ...]
    time_in: NDArray[np.float64]
    feed: NDArray[np.float64]
    mesh_c: NDArray[np.float64]


def segment_form(model: LptvModel) -> SegmentForm | None:
    """The levels of ``model`` in modal form; None where a combination's state matrix is
    nearly defective (its eigenvectors' condition above :data:`MAX_CONDITION`).

    Raises
    ------
    InputError
        For a table stiffness (not piecewise constant).
    """
    start, width, kk = model.segments()
    T = model.period_s
    uniq, combo = np.unique(np.asarray(kk), axis=0, return_inverse=True)
    combo = np.ravel(combo)
    lam, V, Vi = [], [], []
    for k in uniq:
        l, v = np.linalg.eig(model.state_matrix(k))
        if not np.isfinite(np.linalg.cond(v)) or np.linalg.cond(v) > MAX_CONDITION:
            return None
        lam.append(l)
        V.append(v)
        Vi.append(np.linalg.inv(v))
    lam, V, Vi = np.array(lam), np.array(V), np.array(Vi)
    C, n = lam.shape
    h, t0 = width * T, start * T
    hand = Vi[np.roll(combo, -1)] @ V[combo]
    decay = np.exp(lam[combo] * h[:, None])
    reach = np.empty((combo.size + 1, n, n), complex)
    reach[0] = np.eye(n)
    for s in range(combo.size):
        reach[s + 1] = hand[s] @ (decay[s][:, None] * reach[s])
    rows = np.array([model.output_rows(k) for k in uniq]) @ V
    inputs = np.einsum("cij,mj->cmi", Vi, model.B)
    den = np.conj(lam)[:, :, None] + lam[:, None, :]  # (C, j, l)
    Q = np.conj(rows)[:, :, :, None] * rows[:, :, None, :] / den[:, None]  # (C, d, j, l)
    code = np.roll(combo, 1) * C + combo  # transition into each level
    pcode, tr = np.unique(code, return_inverse=True)
    tr = np.ravel(tr)
    pairs = np.stack([pcode // C, pcode % C], axis=1)
    back = Vi[pairs[:, 0]] @ V[pairs[:, 1]]
    bh = np.conj(back).transpose(0, 2, 1)[:, None]  # (R, 1, a, j)
    weight = bh @ Q[pairs[:, 0]] @ back[:, None] - Q[pairs[:, 1]]  # (R, d, a, b)
    order = np.argsort(tr, kind="stable")
    pos = np.empty_like(order)
    pos[order] = np.arange(order.size)
    cuts = np.r_[0, np.cumsum(np.bincount(tr, minlength=len(pcode)))]
    slices = tuple(slice(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:]))

    def flat(g: NDArray) -> NDArray:
        """(.., d, j, l) complex -> (.., 2 j l, d) real: ``Re(X . g) = view(X) . flat(g)``
        for the float view of a complex ``X`` (real and imaginary parts interleaved)."""
        g = np.moveaxis(g.reshape(*g.shape[:2], -1), 1, 2)  # (.., j l, d)
        return np.ascontiguousarray(np.stack([g.real, -g.imag], axis=-2).reshape(
            g.shape[0], -1, g.shape[-1]))

    return SegmentForm(T, combo, uniq, lam, inputs, rows,
                       np.ascontiguousarray(hand.transpose(0, 2, 1)),
                       np.ascontiguousarray(reach[:-1][order].transpose(0, 2, 1)),
                       decay, h, t0, reach[-1], flat(Q), flat(weight), back, pairs, order, pos,
                       slices, np.bincount(combo, weights=h, minlength=C),
                       np.asarray(model.feed, float), np.asarray(model.mesh_c, float))


def cycle_power(form: SegmentForm, mesh: ArrayLike, omega_rad_s: ArrayLike, *,
                phases: ArrayLike = (), levels: ArrayLike | None = None
                ) -> tuple[NDArray, NDArray]:
    """Cycle mean of ``|y|^2`` and ``|y(t)|^2`` at base phases for a unit ``exp(i w t)`` error.

    With ``x_s`` the modal state at the start of level ``s`` and ``x~_s`` at its end (``x~_s
    = back x_{s+1}``), ``X_c`` of the module docstring is ``sum (conj(x~) x~^T - conj(x)
    x^T) - conj(E_c) g_c^T - conj(g_c) E_c^T``, so one Gram matrix of the start states per
    transition gives it (:attr:`SegmentForm.weight`).

    Parameters
    ----------
    form : SegmentForm
        From :func:`segment_form`.
    mesh : array_like of int, shape (K,) or scalar
        The mesh that carries the error at each frequency.
    omega_rad_s : array_like, shape (K,)
        Error frequencies ``w`` [rad/s].
    phases : array_like, shape (k,)
        Base phases ``t / T`` in ``[0, 1)``; a mesh force at a switch takes its value just
        after the switch unless ``levels`` says otherwise.
    levels : array_like of int, shape (k,), optional
        The level of each phase (an index into the levels in time order): at a switch, the
        level before it (``tau`` its whole width) or after it (``tau = 0``), as a sampled
        run's stiffness law resolves the switch.  Default: the level that starts at or
        before the phase.

    Returns
    -------
    mean : ndarray, shape (K, nout)
        ``(1/T) int_0^T |y|^2 dt`` [unit^2 per m^2 of error].
    at_phase : ndarray, shape (K, k, nout)
        ``|y(t)|^2`` at each phase.
    """
    with single_blas_thread():  # small products: threads only cost on a busy machine
        return _cycle_power(form, mesh, omega_rad_s, phases, levels)


def _cycle_power(form: SegmentForm, mesh: ArrayLike, omega_rad_s: ArrayLike,
                 phases: ArrayLike, levels: ArrayLike | None = None) -> tuple[NDArray, NDArray]:
    w = np.atleast_1d(np.asarray(omega_rad_s, float))
    K = w.size
    m = np.broadcast_to(np.asarray(mesh, int), w.shape)
    ph = np.atleast_1d(np.asarray(phases, float))
    S, n = form.combo.size, form.lam.shape[1]
    iw = 1j * w
    d = -(form.k[:, m] + iw[None, :] * form.mesh_c[m][None, :])  # (C, K)
    g = form.inputs[:, m, :] * (d[:, :, None] / (iw[None, :, None] - form.lam[:, None, :]))
    # g: (C, K, n).  States are rows (K, n); a level hands on through hand^T from the right.
    # The start states x_s are stored with the levels sorted by transition (form.pos).
    rot = np.exp(-iw[:, None] * form.width_s[None, :])  # (K, S)
    x = np.zeros((K, n), complex)
    xs = np.empty((S, K, n), complex)
    for s, (c, p) in enumerate(zip(form.combo, form.pos)):  # the forced part, from x = 0
        xs[p] = x
        t = x - g[c]
        t *= form.decay[s][None, :] * rot[:, s, None]
        t += g[c]
        x = t @ form.hand_t[s]
    lhs = np.eye(n)[None] - np.exp(-iw * form.period_s)[:, None, None] * form.monodromy[None]
    x0 = np.linalg.solve(lhs, x[:, :, None])[:, :, 0]  # (K, n)
    hom = x0[None] @ form.reach_t  # (S, K, n)
    hom *= np.exp(-iw[None, :] * form.start_s[form.order][:, None])[:, :, None]
    xs += hom
    nout = form.rows.shape[1]
    mean = np.zeros((K, nout))
    E = np.zeros((form.k.shape[0], K, n), complex)  # sum over each combination of x~ - x
    for r, ((p, c), sl) in enumerate(zip(form.pairs, form.slices)):
        xr = np.ascontiguousarray(xs[sl].transpose(1, 2, 0))  # (K, n, S_r)
        X = np.conj(xr) @ xr.transpose(0, 2, 1)  # (K, n, n)
        mean += X.reshape(K, -1).view(float) @ form.weight[r]
        total = xr.sum(axis=2)
        E[p] += total @ form.back[r].T
        E[c] -= total
    f = form.feed[:, m].T  # (K, nout)
    for c in range(form.k.shape[0]):
        rc = g[c] @ form.rows[c].T + d[c][:, None] * f  # (K, nout)
        # the level integrals: |r|^2 h, the cross term with the transients, and the
        # correction of the Gram part for the shift by g (2 Re conj(E) g^T)
        Eg = (np.conj(E[c])[:, :, None] * g[c][:, None, :]).reshape(K, -1)
        mean -= 2.0 * (Eg.view(float) @ form.gram[c])
        mean += form.time_in[c] * (rc.real ** 2 + rc.imag ** 2) + 2.0 * np.real(
            np.conj(rc) * ((E[c] / (form.lam[c][None, :] - iw[:, None])) @ form.rows[c].T))
    mean /= form.period_s
    at = np.zeros((K, ph.size, nout))
    if ph.size:
        t = np.mod(ph, 1.0) * form.period_s
        if levels is None:
            seg = np.searchsorted(form.start_s, t, side="right") - 1
        else:  # the last level, asked at the period's start, is taken at its end
            seg = np.asarray(levels, int)
            t = np.where(t < form.start_s[seg], t + form.period_s, t)
        for s in np.unique(seg):  # every phase on level s at once
            i = np.flatnonzero(seg == s)
            c = form.combo[s]
            tau = t[i] - form.start_s[s]  # (k_s,)
            grow = np.exp(tau[:, None, None] * (form.lam[c][None, None, :]
                                                - iw[None, :, None]))  # (k_s, K, n)
            z = g[c][None] + grow * (xs[form.pos[s]] - g[c])[None]
            y = z @ form.rows[c].T + (d[c][:, None] * f)[None]  # (k_s, K, nout)
            at[:, i] = np.moveaxis(y.real ** 2 + y.imag ** 2, 0, 1)
    return mean, at
