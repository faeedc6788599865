"""Stability limits of MuJoCo's integrators for the linear gear pair, and the default transient.

The limit is computed from the model, not guessed: for a timestep ``h`` the integrator is a
linear one-step map ``z_{n+1} = P(h) z_n`` on the elastic state (rigid-body mode removed),
and the limit is the largest ``h`` with spectral radius ``rho(P(h)) <= 1``, found by
bisection.  It is set by the highest natural frequency (32.7 kHz for Table 1) and its
damping.

* ``RK4``: ``P = sum_{k<=4} (h A)^k / k!``.
* ``Euler`` (MuJoCo's semi-implicit Euler): joint damping is implicit, everything else
  (stiffness, tendon damping) explicit: ``(M + h C_joint) (v' - v) = h (-K x - C v)``,
  ``x' = x + h v'``.
* ``implicit`` / ``implicitfast``: as Euler with all damping implicit.  This model predicts
  19.46 us for Table 1 where MuJoCo measured 19.06 us, so a factor 0.95 is applied to stay on
  the safe side.

Measured for Table 1 (bisection on real MuJoCo runs, see docs/integrator.md): Euler 4.868 us,
RK4 13.365 us, implicitfast 19.06 us; the predicted RK4 and Euler limits agree to 4 digits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from analytic.errors import InputError
from analytic.frf import reduce_batch
from analytic.modes import modes
from analytic.system import LinearSystem

from .model import GearModel, Integrator

__all__ = ["stability_limit_s", "default_transient_s", "DEFAULT_TIMESTEP_S"]

#: default timestep [s]: RK4 at 10 us (see docs/integrator.md for the convergence study)
DEFAULT_TIMESTEP_S = 1.0e-5
_IMPLICIT_SAFETY = 0.95


def _one_step(h: float, integrator: Integrator, M, C, K, Cimp) -> NDArray:
    m = M.shape[0]
    if integrator is Integrator.RK4:
        A = np.block([[np.zeros((m, m)), np.eye(m)],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        Z, term, P = h * A, np.eye(2 * m), np.eye(2 * m)
        for k in range(1, 5):
            term = term @ Z / k
            P = P + term
        return P
    G = h * np.linalg.solve(M + h * Cimp, np.hstack([-K, -C]))
    V = np.hstack([np.zeros((m, m)), np.eye(m)]) + G
    X = np.hstack([np.eye(m), np.zeros((m, m))]) + h * V
    return np.vstack([X, V])


def stability_limit_s(gm: GearModel, system: LinearSystem, integrator: Integrator) -> float:
    """Largest stable timestep [s] of ``integrator`` for the model.

    Parameters
    ----------
    gm : GearModel
        The compiled model (its joint damping is what MuJoCo treats implicitly in Euler).
    system : LinearSystem
        M, C, K extracted from ``gm``.
    integrator : Integrator
        Which integrator.
    """
    _, T = reduce_batch(system.M[None], system.C[None], system.K[None])
    T = T[0]
    M, C, K = (T.T @ A @ T for A in (system.M, system.C, system.K))
    if integrator is Integrator.EULER:
        cj = np.diag(gm.model.dof_damping[gm.qvel_index])
        Cimp = T.T @ cj @ T
    else:
        Cimp = C
    w_max = 2 * np.pi * modes(system).natural_frequencies_hz[-1]
    lo, hi = 1e-3 / w_max, 10.0 / w_max

    def stable(h: float) -> bool:
        return max(abs(np.linalg.eigvals(_one_step(h, integrator, M, C, K, Cimp)))) <= 1 + 1e-12

    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    if integrator in (Integrator.IMPLICIT, Integrator.IMPLICITFAST):
        lo *= _IMPLICIT_SAFETY
    return float(lo)


def default_transient_s(system: LinearSystem, *, decay: float = 1e-3) -> float:
    """Time for the slowest elastic mode's free response to decay by ``decay`` [s].

    ``t = ln(1 / decay) / min_j (zeta_j omega_j)``; 0.137 s for Table 1 (80.7 Hz mode,
    zeta 0.0995).  The transient's share of a kept mean square is then ``<~ decay^2``.
    """
    r = modes(system)
    sigma = r.damping_ratios[1:] * 2 * np.pi * r.natural_frequencies_hz[1:]
    if np.any(sigma <= 0):
        raise InputError("a mode is undamped: the response has no stationary state to sample")
    return float(np.log(1.0 / decay) / sigma.min())
