"""The random part of a loaded run exactly as the run computes it: its step maps, its grid.

A loaded run advances ``z = [x, v]`` by the one-step maps of the periodic orbit
(:mod:`gearmj.sim.periodicorbit`): step ``j`` holds every mesh at its step-mean stiffness
``kbar_j`` and holds the error force ``-(kbar_j e + c e') J`` at its value at the step's
midpoint.  For one error line ``e = exp(i w t)`` on mesh ``m`` the discrete steady state is
``z_j = exp(i w j h) zeta_j`` with ``zeta`` periodic over the orbit's ``p`` steps::

    zeta_{j+1} = exp(-i w h) [(I + D_j) zeta_j - Q_j J_m (kbar_{m,j} + i w c_m) exp(i w h / 2)],

closed by ``zeta_0 = (I - exp(-i w p h) P)^{-1} g``, with ``P`` the product of the maps and
``g`` the orbit from ``zeta = 0``.  Every output of state ``j`` (at ``(j + 1) h``) follows its
mesh's force law there, ``k(t_j) (delta + e) + c (delta' + e')``, with the run's own side of
a switch.  The mean of ``|y_j|^2`` over the run's kept samples, integrated over the error
spectrum, is the random variance that the run estimates.  It includes the integrator's error
on every line that the stiffness modulation puts on each mode, and the grid's sampling of a
jumping force.  No harmonic is truncated and nothing is linearised about the mean
stiffness.

Against the continuous LPTV random variance (its cycle mean) this gives the random part's
bias of every DOF and force (:func:`discrete_random_variance`).  The frequency integral uses
the Gauss-Kronrod panels of :mod:`gearmj.analytic.lptv.exactrandom`, halved until ``|K15 -
G7|`` is below ``rtol`` of every output.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.exactrandom import panel_quadrature
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem
from gearmj.model.template import Integrator
from gearmj.sim.periodicorbit import elastic_quotient, step_increments

__all__ = ["discrete_random_variance", "RANDOM_RTOL"]

#: accuracy asked of the frequency quadrature (relative, per output)
RANDOM_RTOL = 1e-6
#: complex entries of the states held at once (frequencies x state size)
CHUNK_NODES = 256


def _maps(system, kbar, integrator, h, implicit_damping, lift, proj):
    """``(I + D_j, Q_j J)`` of each step in the elastic coordinates, one per distinct row."""
    increments, inverse = step_increments(system, kbar, integrator, h,
                                          implicit_damping=implicit_damping)
    eye = np.eye(lift.shape[1])
    return [(eye + proj @ D @ lift, proj @ Q @ system.mesh_J.T) for D, Q in increments], inverse


def discrete_random_variance(system: LinearSystem, kbar: NDArray, spectra: Sequence[ErrorSpectrum],
                             integrator: Integrator, h: float, *,
                             implicit_damping: NDArray | None, samples: Sequence[tuple],
                             outputs: OutputMap | None, strip_rad_s: float,
                             rtol: float = RANDOM_RTOL) -> NDArray:
    """Mean over a run's kept samples of the random variance of every DOF and output.

    Parameters
    ----------
    system : LinearSystem
        The model at the cycle-mean stiffness.
    kbar : ndarray, shape (p, nmesh)
        Each step's mean stiffness over the orbit [N/m].
    spectra : sequence of ErrorSpectrum
        Each mesh's error PSD (two-sided per rad/s), independent errors.
    integrator : Integrator
        The run's integrator.
    h : float
        Step [s].
    implicit_damping : ndarray or None
        As :func:`gearmj.sim.bias.map_increment`.
    samples : sequence of (int, ndarray, float)
        ``(i, k, w)``: orbit state ``i`` (time ``(i + 1) h`` modulo the orbit), the mesh
        stiffnesses ``k`` the run's force law reads there [N/m] and the share ``w`` of the
        kept samples in that group (the shares sum to 1).
    outputs : OutputMap or None
        Force outputs after the DOFs.
    strip_rad_s : float
        Slowest decay rate of the model [1/s]: the first panels are ``4`` of it long.
    rtol : float
        Accuracy of the frequency quadrature, relative to each output's variance.

    Returns
    -------
    ndarray, shape (n + nout,)
        The sampled random variance [m^2, rad^2, N^2].
    """
    lift, proj, Te = elastic_quotient(system)
    p, ns = kbar.shape[0], lift.shape[1]
    maps, inverse = _maps(system, kbar, integrator, h, implicit_damping, lift, proj)
    P = np.eye(ns)
    for j in inverse:
        P = maps[j][0] @ P
    idx = np.array([s[0] for s in samples], int)
    ks = np.array([s[1] for s in samples], float).reshape(len(samples), -1)
    wt = np.array([s[2] for s in samples], float)
    order = np.argsort(idx, kind="stable")
    idx, ks, wt = idx[order], ks[order], wt[order]
    n = system.n
    nout = n + (len(outputs.names) if outputs is not None else 0)
    J, c, km = system.mesh_J, system.mesh_c, system.mesh_k
    kb = kbar

    def power(mesh: NDArray, w: NDArray) -> NDArray:
        """Sampled mean of |y|^2 for a unit line at each ``(mesh, w)``: (K, nout)."""
        K = w.size
        iw = 1j * w
        rot = np.exp(-iw * h)[:, None]
        half = np.exp(iw * h / 2)
        kin = kb[:, mesh]  # (p, K)
        cin = c[mesh]
        z = np.zeros((K, ns), complex)
        for j, r in enumerate(inverse):  # the orbit from zeta = 0
            A, QJ = maps[r]
            z = rot * (z @ A.T - (QJ[:, mesh].T * ((kin[j] + iw * cin) * half)[:, None]))
        lhs = np.eye(ns)[None] - np.exp(-iw * p * h)[:, None, None] * P[None]
        z = np.linalg.solve(lhs, z[:, :, None])[:, :, 0]
        out = np.zeros((K, nout))
        e = np.zeros((K, system.n_mesh), complex)
        e[np.arange(K), mesh] = 1.0
        ed = e * iw[:, None]
        s = 0
        for j, r in enumerate(inverse):
            A, QJ = maps[r]
            z = rot * (z @ A.T - (QJ[:, mesh].T * ((kin[j] + iw * cin) * half)[:, None]))
            while s < idx.size and idx[s] == j:
                x = z[:, : ns // 2] @ Te.T
                y = x
                if outputs is not None:
                    v = z[:, ns // 2:] @ Te.T
                    delta = x @ J.T + e
                    g = outputs.De / km[None, :]
                    f = (x @ outputs.Dx.T + v @ outputs.Dv.T + e @ outputs.De.T
                         + ed @ outputs.Ded.T + ((ks[s] - km)[None, :] * delta) @ g.T)
                    y = np.hstack([x, f])
                out += wt[s] * (y.real ** 2 + y.imag ** 2)
                s += 1
        return out

    sp = tuple(spectra)
    if not any(s.variance_m2 > 0.0 for s in sp):
        return np.zeros(nout)

    def evaluate(mesh: NDArray, w: NDArray) -> tuple[NDArray, None]:
        pw = np.empty((w.size, nout))
        for i in range(0, w.size, CHUNK_NODES):
            sl = slice(i, i + CHUNK_NODES)
            for m in np.unique(mesh[sl]):
                on = np.flatnonzero(mesh[sl] == m) + i
                pw[on] = power(m, w[on])
        return pw, None

    done, _, _, _ = panel_quadrature(
        sp, strip_rad_s, evaluate, rtol=rtol, nout=nout,
        too_slow=f"the random orbit's frequency quadrature did not reach {rtol:g}")
    return done
