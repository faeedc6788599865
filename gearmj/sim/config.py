"""The configurations of a Monte Carlo run: the ensemble's and the loaded operating point's.

:class:`MonteCarloConfig` says how an ensemble is run (rollouts, duration, step, integrator,
threads, seed, chunking, start); :class:`LoadedConfig` the operating point of a loaded run of
the one-mesh model (stiffness model, speed, torques, backlash, mesh damping).  Both are frozen
and check their own values (a bad one is an :class:`gearmj.analytic.errors.InputError`).
:func:`window` turns a resolved configuration into the kept window and the Welch block.

Nothing here simulates; the plans (:mod:`gearmj.sim.plan`) and everything above build on it.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from collections.abc import Callable

import numpy as np

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.meshstiffness import MeshStiffness

from gearmj.model.template import Integrator
from gearmj.sim.bias import DEFAULT_BIAS_BOUND
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S

__all__ = ["Start", "MonteCarloConfig", "LoadedConfig", "Progress", "window",
           "mesh_damping_for_ratio"]

#: ``progress(done_steps, total_steps)``, called as the work advances
Progress = Callable[[int, int], None]


class Start(enum.Enum):
    """Initial state of each rollout."""

    STATIONARY = "stationary"  #: steady state of the rollout's own realisation
    REST = "rest"              #: at rest in the static equilibrium


@dataclasses.dataclass(frozen=True)
class MonteCarloConfig:
    """How the ensemble is run (all times in seconds).

    Parameters
    ----------
    rollouts : int
        Number of independent rollouts (>= 1).
    duration_s : float
        Simulated time of each rollout, transient included [s].
    transient_s : float or None
        Discarded start [s]; ``None``: 0 for a stationary start, else derived from the
        slowest mode's decay.
    timestep_s : float
        Integrator step [s] (default 10 us).
    integrator : Integrator
        MuJoCo integrator (default RK4, see docs/integrator.md).
    threads : int or None
        MjData / threads for ``rollout`` (default: CPU count).
    seed : int
        Root seed (>= 0); rollout ``i`` uses ``SeedSequence(seed).spawn(R)[i]``.
    chunk_steps : int
        Steps per ``rollout`` call.
    group : int or None
        Rollouts simulated at once (default ``2 * threads``); does not change results.
    signal_period_s : float or None
        Error signal period [s]; default ``min(duration, 4 s)`` (line spacing 1/period).
    welch_block_s : float
        Welch hop [s]; segments are twice as long (rounded to a power of two in steps).
    trace_s : float
        Length of the time trace kept from rollout 0 after the transient [s].
    start : Start or None
        Initial state of each rollout; ``None``: stationary for RK4 and Euler, at rest for
        the implicit integrators (which would let a stationary start drift, see
        :mod:`gearmj.sim.integrator`).
    check_stability : bool
        Refuse a timestep beyond the computed stability limit (turn off only to study
        divergence detection).
    bias_bound : float or None
        Refuse a timestep whose predicted integrator bias (:func:`gearmj.sim.bias.predict_bias`)
        exceeds this fraction of any DOF's mean square (default 1e-3); the message names the
        step that would do.  ``None`` predicts the bias but never refuses.
    """

    rollouts: int
    duration_s: float
    transient_s: float | None = None
    timestep_s: float = DEFAULT_TIMESTEP_S
    integrator: Integrator = Integrator.RK4
    threads: int | None = None
    seed: int = 0
    chunk_steps: int = 5000
    group: int | None = None
    signal_period_s: float | None = None
    welch_block_s: float = 0.125
    trace_s: float = 0.0
    start: Start | None = None
    check_stability: bool = True
    bias_bound: float | None = DEFAULT_BIAS_BOUND

    def __post_init__(self) -> None:
        if isinstance(self.rollouts, bool) or int(self.rollouts) != self.rollouts or self.rollouts < 1:
            raise InputError(f"--rollouts {self.rollouts!r}: must be a whole number >= 1")
        if not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputError(f"--duration {self.duration_s!r}: must be > 0 s")
        if self.transient_s is not None and not (0 <= self.transient_s < self.duration_s):
            raise InputError(f"--transient {self.transient_s!r}: must be >= 0 and below "
                             f"the duration {self.duration_s:g} s")
        if not (np.isfinite(self.timestep_s) and self.timestep_s > 0):
            raise InputError(f"--timestep {self.timestep_s!r}: must be > 0 s")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise InputError(f"--seed {self.seed!r}: must be a whole number >= 0")
        if self.threads is not None and self.threads < 1:
            raise InputError(f"--threads {self.threads!r}: must be >= 1")
        if self.chunk_steps < 1 or (self.group is not None and self.group < 1):
            raise InputError("chunk and group sizes must be >= 1")
        if self.bias_bound is not None and not (np.isfinite(self.bias_bound)
                                                and self.bias_bound > 0):
            raise InputError(f"--bias-bound {self.bias_bound!r}: must be > 0")

    @property
    def n_threads(self) -> int:
        """Threads actually used."""
        return self.threads or os.cpu_count() or 1

    @property
    def start_mode(self) -> Start:
        """The start actually used."""
        if self.start is not None:
            return self.start
        implicit = self.integrator in (Integrator.IMPLICIT, Integrator.IMPLICITFAST)
        return Start.REST if implicit else Start.STATIONARY

    @property
    def period_s(self) -> float:
        """Error signal period [s]."""
        return self.signal_period_s or min(self.duration_s, 4.0)


def window(config: MonteCarloConfig, n_steps: int) -> tuple[int, int]:
    """First kept state index and Welch block length for a resolved ``config``.

    State ``j`` of a rollout holds time ``(j + 1) dt``; the block is a power of two near
    ``welch_block_s`` (at least 8 and at most half the kept window).
    """
    dt = config.timestep_s
    first_kept = max(int(np.ceil(config.transient_s / dt - 1e-9)) - 1, 0)
    block = 1 << int(round(np.log2(max(config.welch_block_s / dt, 8))))
    return first_kept, min(block, max(8, (n_steps - first_kept) // 2))


def _finite(name: str, v: float | None, *, lo: float | None = None) -> None:
    if v is None:
        return
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{name} {v!r}: must be a finite number")
    if lo is not None and v < lo:
        raise InputError(f"{name} {v!r}: must be >= {lo:g}")


@dataclasses.dataclass(frozen=True)
class LoadedConfig:
    """Operating point of the loaded simulation (SI units).

    Parameters
    ----------
    stiffness : MeshStiffness
        Mesh stiffness over one cycle; its cycle mean replaces ``k_t`` of the model.
    speed_rpm : float
        Input speed [rpm] (>= 0); sets the mesh frequency.
    input_torque_nm : float
        ``M1`` on ``theta_m`` [N m] (>= 0, see the loaded-flank convention).
    load_torque_nm : float or None
        ``M2`` on ``theta_b`` [N m]; ``None`` balances it, ``M2 = M1 R_b2 / R_b1``.
    backlash_m : float or None
        Gap ``B`` along the line of action [m] (>= 0); ``None`` keeps the linear mesh.
    mesh_damping_ratio : float or None
        If set, ``c_t = ratio * 2 sqrt(k_mean m_e)`` with ``m_e = 1 / (R_b1^2/I1 + R_b2^2/I2)``
        (the two gear inertias seen along the line of action).
    """

    stiffness: MeshStiffness
    speed_rpm: float = 1800.0
    input_torque_nm: float = 0.0
    load_torque_nm: float | None = None
    backlash_m: float | None = None
    mesh_damping_ratio: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.stiffness, MeshStiffness):
            raise InputError("stiffness must be a MeshStiffness")
        _finite("--speed-rpm", self.speed_rpm, lo=0.0)
        _finite("--input-torque", self.input_torque_nm, lo=0.0)
        _finite("--load-torque", self.load_torque_nm)
        _finite("--backlash", self.backlash_m, lo=0.0)
        _finite("mesh damping ratio", self.mesh_damping_ratio, lo=0.0)


def mesh_damping_for_ratio(params: GearParams, k_mean: float, ratio: float) -> float:
    """``c_t = ratio * 2 sqrt(k_mean m_e)`` [N s/m], ``m_e = 1/(R_b1^2/I1 + R_b2^2/I2)``."""
    m_e = 1.0 / (params.R_b1 ** 2 / params.I1 + params.R_b2 ** 2 / params.I2)
    return float(ratio * 2.0 * math.sqrt(k_mean * m_e))
