"""Piecewise-linear mesh with backlash, stepped by ``mj_step`` with an ``mjcb_passive`` force.

With ``d = delta + e`` (``delta = J . x``, drive flank loaded for ``d > 0``, see
:mod:`gearmj.sim.loaded`) and gap ``B >= 0`` each mesh's force along its line of action is::

    F = k(t) d + c_t (delta' + e')           d > 0        (drive flank)
    F = 0                                    -B <= d <= 0 (inside the gap)
    F = k(t) (d + B) + c_t (delta' + e')     d < -B       (back flank)

and the generalised force is ``-F J``.  This is not affine in ``delta``, so MuJoCo's actuator
cannot carry it.  The model copy used here has every mesh tendon's stiffness and damping set
to zero, and :class:`BacklashMeshes` adds each mesh's ``-F J`` to ``qfrc_passive`` from the global
``mjcb_passive`` callback.  MuJoCo's RK4 calls ``mj_passive`` once per stage with that stage's
``qpos``/``qvel`` in the MjData, so the contact state is re-evaluated four times per step,
exactly like the built-in springs.  ``k``, ``e`` and ``e'`` are held over the step at its
midpoint value, as in the linear path; with ``B`` irrelevant (no contact loss) the two paths
give the same trajectory to round-off.

Speed: a Python ``mj_step`` loop plus four Python callbacks per step, one rollout at a
time; measured 13-22 thousand steps/s against 45-95 thousand for the single-thread linear
rollout, i.e. 3-7x slower (median 4x; docs/loaded.md).  ``mjcb_passive`` is process
global: :func:`passive_callback` installs it for one run and restores the previous one;
other MjData are forwarded to the previous callback.  Do not simulate in other threads
while it is installed.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["BacklashMeshes", "passive_callback", "step_chunk"]

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


class BacklashMeshes:
    """The piecewise force of several meshes for one MjData (a callable for ``mjcb_passive``).

    Each mesh ``m`` takes the piecewise force of the module notes with its own direction,
    gap and damping (the damping acts only in contact); a mesh without a gap (``None``)
    keeps its linear force ``k d + c (delta' + d_e)`` on both sides of contact.

    Parameters
    ----------
    data : MjData
        The data this force belongs to; other data go to ``previous``.
    J_mj : ndarray, shape (nmesh, nv)
        Each mesh's direction in MuJoCo's dof order.
    backlash : sequence of (float or None)
        Each mesh's gap ``B`` [m].
    c : sequence of float
        Each mesh's damping [N s/m].
    previous : callable or None
        The callback that was installed before.

    The per-step inputs ``k`` [N/m], ``e`` [m], ``ed`` [m/s] are sequences (one value per
    mesh) set before each ``mj_step``.
    """

    def __init__(self, data: mujoco.MjData, J_mj: NDArray, backlash, c,
                 previous: Callable | None = None) -> None:
        self.data, self.J = data, np.atleast_2d(np.asarray(J_mj, float))
        self.rows = list(self.J)  # each mesh's direction, (nv,)
        self.B = [None if b is None else float(b) for b in backlash]
        self.c = [float(x) for x in c]
        self.previous = previous
        n = len(self.B)
        self.k, self.e, self.ed = [0.0] * n, [0.0] * n, [0.0] * n

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d is not self.data:
            if callable(self.previous):
                self.previous(m, d)
            return
        passive = d.qfrc_passive
        delta, rate = (self.J @ d.qpos).tolist(), None  # the rates only once a mesh touches
        for i, B in enumerate(self.B):
            s = delta[i] + self.e[i]
            if B is None or s > 0.0:
                f = self.k[i] * s
            elif s < -B:
                f = self.k[i] * (s + B)
            else:
                continue
            if rate is None:
                rate = (self.J @ d.qvel).tolist()
            f += self.c[i] * (rate[i] + self.ed[i])
            passive -= f * self.rows[i]


@contextlib.contextmanager
def passive_callback(make: Callable[[Callable | None], Callable]) -> Iterator[Callable]:
    """Install ``make(previous)`` as ``mjcb_passive`` for the ``with`` block, then restore."""
    prev = mujoco.get_mjcb_passive()
    cb = make(prev)
    mujoco.set_mjcb_passive(cb)
    try:
        yield cb
    finally:
        mujoco.set_mjcb_passive(prev)


def step_chunk(m: mujoco.MjModel, d: mujoco.MjData, mesh, state: NDArray,
               k_mid: NDArray, e: NDArray, ed: NDArray) -> NDArray:
    """Advance each rollout ``k_mid.shape[0]`` steps from ``state`` (R, nstate).

    ``k_mid`` (n, nmesh) and ``e``, ``ed`` (R, >= n, nmesh) are the step-midpoint inputs of
    a :class:`BacklashMeshes`.  Returns the FULLPHYSICS states after each step,
    (R, n, nstate), as ``mujoco.rollout`` does.
    """
    R, n = state.shape[0], k_mid.shape[0]
    out = np.empty((R, n, state.shape[1]))
    ks = k_mid.tolist()
    for r in range(R):
        mujoco.mj_setState(m, d, state[r], _STATE)
        es, eds = e[r].tolist(), ed[r].tolist()
        row = out[r]
        for j in range(n):
            mesh.k, mesh.e, mesh.ed = ks[j], es[j], eds[j]
            mujoco.mj_step(m, d)
            mujoco.mj_getState(m, d, row[j], _STATE)
    return out
