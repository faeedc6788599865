"""The discrete periodic orbit of a loaded run: the fixed point of its one-step maps.

Step ``j`` of a loaded run holds every mesh stiffness at its mean over the step, so it is the
linear map ``z_{j+1} = z_j + D_j z_j + Q_j f_j`` of the state ``z = [x, v]``
(:func:`gearmj.sim.bias.map_increment` of the system at that stiffness), ``f_j`` the step's
load: the static load plus, with periodic mesh errors, their forces at the step's midpoint.
Over ``p`` steps that last whole common periods the maps repeat, and the orbit starts at
the fixed point of their product.  :func:`orbit_variance` gives the variance of every DOF and
output over it; :mod:`gearmj.sim.periodicbias` compares that with the exact continuous
periodic response.  The free rotation is split off (coordinates along the M-orthogonal
complement of the rigid mode).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import Integrator
from gearmj.sim.bias import map_increment
from gearmj.sim.periodicerror import periodic_error_samples

__all__ = ["orbit_variance", "elastic_quotient", "step_increments"]


def step_increments(system: LinearSystem, kbar: NDArray, integrator: Integrator, h: float, *,
                    implicit_damping: bool) -> tuple[list[tuple[NDArray, NDArray]], NDArray]:
    """The one-step increments ``(D, Q)`` of :func:`gearmj.sim.bias.map_increment` for each
    distinct row of the steps' stiffnesses ``kbar`` (p, nmesh) [N/m], and each step's row.

    Rows equal to 6 decimals of N/m share one map (the levels of a piecewise-constant law).
    """
    keys, inverse = np.unique(np.round(kbar, 6), axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    out = []
    for row in range(keys.shape[0]):
        kk = kbar[np.flatnonzero(inverse == row)[0]]
        K = system.K + np.einsum("m,mi,mj->ij", kk - system.mesh_k, system.mesh_J,
                                 system.mesh_J)
        sj = LinearSystem(system.dofs, system.M, system.C, K, system.mesh_J, kk,
                          system.mesh_c, system.mesh_names)
        out.append(map_increment(sj, integrator, h, implicit_damping=implicit_damping))
    return out, inverse


def elastic_quotient(system: LinearSystem) -> tuple[NDArray, NDArray, NDArray]:
    """Elastic coordinates: lift ``(2n, 2n-2)``, projection ``(2n-2, 2n)``, ``Te`` ``(n, n-1)``."""
    phi = system.rigid_mode()
    mphi = system.M @ phi
    U, _, _ = np.linalg.svd(mphi[:, None])
    Te = U[:, 1:]  # orthonormal basis of {x : phi^T M x = 0}
    Pi = np.eye(system.n) - np.outer(phi, mphi) / (phi @ mphi)
    L1 = Te.T @ Pi
    z = np.zeros_like(Te)
    lift = np.block([[Te, z], [z, Te]])
    proj = np.block([[L1, np.zeros_like(L1)], [np.zeros_like(L1), L1]])
    return lift, proj, Te


def orbit_variance(system: LinearSystem, stiffness: Sequence[MeshStiffness], kbar: NDArray,
                   f_mesh_hz: float, force: NDArray, integrator: Integrator, h: float,
                   implicit_damping: NDArray | None, orders: Sequence[int],
                   kept: tuple[int, int] | None = None, outputs: OutputMap | None = None,
                   errors: tuple = ()) -> NDArray | tuple[NDArray, NDArray]:
    """Variance of every DOF (then every output) over the discrete periodic orbit.

    ``kbar`` (p, nmesh) holds each step's mean stiffness of every mesh over the orbit's
    ``p`` steps (:func:`gearmj.sim.periodicbias.step_average` of step ``j`` from ``j h``);
    mesh ``m`` turns at ``orders[m] f_mesh_hz``.  ``errors`` (one periodic mesh error or None
    per mesh, or empty) add their force ``-(kbar e + c e') J`` at each step's midpoint to the
    load, and their ``e, e'`` at the state's time to the outputs' force laws.

    Over its ``p`` states; with ``kept = (first, stop)``, over the states ``first .. stop - 1``
    of a run on that orbit (state ``j`` at ``(j + 1) h``, the orbit's state ``j mod p``),
    each about its own mean as a run's window is.  An output follows its mesh's force law
    at the state's time (:class:`gearmj.sim.streams.LoadedOutputStream`).  Over the whole
    orbit that time is the exact phase ``((i + 1) q mod p) / p``; over a run's window it is
    the sample's own ``(j + 1) h``, as the run evaluates it.  The two differ where a sample
    falls on a switch of a piecewise-constant stiffness: the rounding of ``(j + 1) h f``
    then picks the side, and since ``delta`` is continuous while ``k`` jumps, a sample on the
    other side is far from the mean (the README's pair, 115 steps per mesh period, 0.3 s:
    7 of the 142 kept samples at phase 0 read the low stiffness, which moves F_mesh's
    variance by -0.74 %).
    """
    lift, proj, Te = elastic_quotient(system)
    p = kbar.shape[0]
    start = np.arange(p) * h
    increments, inverse = step_increments(system, kbar, integrator, h,
                                          implicit_damping=implicit_damping)
    maps = [(proj @ D @ lift, proj @ Q) for D, Q in increments]
    f_mesh = [f_mesh_hz * o for o in orders]
    if errors:  # each step's load: the static one plus the errors' forces at its midpoint
        e, ed = periodic_error_samples(errors, stiffness, f_mesh, start + 0.5 * h)
        loads = force[None, :] - (kbar * e + system.mesh_c[None, :] * ed) @ system.mesh_J
        b_step = np.empty((p, lift.shape[1]))
        for row, (_, PQ) in enumerate(maps):
            sel = inverse == row
            b_step[sel] = loads[sel] @ PQ.T
    else:
        b_row = [PQ @ force for _, PQ in maps]
        b_step = None
    m = lift.shape[1]
    Phi, g = np.eye(m), np.zeros(m)
    for i, j in enumerate(inverse):
        D = maps[j][0]
        g = g + D @ g + (b_row[j] if b_step is None else b_step[i])
        Phi = Phi + D @ Phi
    z = np.linalg.solve(np.eye(m) - Phi, g)
    states = np.empty((p, m))
    for i, j in enumerate(inverse):
        D = maps[j][0]
        z = z + D @ z + (b_row[j] if b_step is None else b_step[i])
        states[i] = z
    x, v = states[:, : m // 2] @ Te.T, states[:, m // 2:] @ Te.T
    if outputs is None:
        if kept is not None:
            return x.var(axis=0), x[np.arange(kept[0], kept[1]) % p].var(axis=0)
        return x.var(axis=0)
    f_mesh = [f_mesh_hz * o for o in orders]
    # the whole orbit: state i at the exact phase (i + 1) q / p of the common period
    q = int(round(p * h * f_mesh_hz))
    cls = (np.arange(p) + 1) * q
    kt = np.stack([s.k_of_phase((cls * o % p) / p) for s, o in zip(stiffness, orders)], axis=1)
    whole = np.hstack([x, _outputs(system, outputs, stiffness, f_mesh, errors, x, v, kt,
                                   (np.arange(p) + 1) * h)]).var(axis=0)
    if kept is None:
        return whole
    # the run's window: its samples' own times, so a sample on a switch takes the side the
    # run's stiffness law takes there (the rounding of (j + 1) h f decides it)
    j = np.arange(int(kept[0]), int(kept[1]))
    t = (j + 1) * h
    kt = np.stack([s.k_of_time(t, f) for s, f in zip(stiffness, f_mesh)], axis=1)
    key, first, count = np.unique(np.column_stack([j % p, kt]), axis=0, return_index=True,
                                  return_counts=True)
    i = key[:, 0].astype(int)
    y = np.hstack([x[i], _outputs(system, outputs, stiffness, f_mesh, errors, x[i], v[i],
                                  key[:, 1:], t[first])])
    w = count / count.sum()
    mean = w @ y
    return whole, w @ (y - mean) ** 2


def _outputs(system: LinearSystem, outputs: OutputMap, stiffness, f_mesh, errors,
             x: NDArray, v: NDArray, kt: NDArray, t: NDArray) -> NDArray:
    """The outputs (rows) of states ``x, v`` (rows) whose meshes have the stiffnesses ``kt``
    (rows) at times ``t`` [s]: each mesh's force law
    (:class:`gearmj.sim.streams.LoadedOutputStream`)."""
    delta = x @ system.mesh_J.T
    g = outputs.De / system.mesh_k[None, :]
    if errors:  # the force laws at the state's time: k(t) (delta + e) + c (delta' + e')
        e, ed = periodic_error_samples(errors, stiffness, f_mesh, t)
        delta = delta + e
    y = outputs.Dx @ x.T + outputs.Dv @ v.T + g @ ((kt - system.mesh_k) * delta).T
    if errors:
        y = y + outputs.De @ e.T + outputs.Ded @ ed.T
    return y.T
