"""The random part of a loaded run's variance on its own sample grid, not over the cycle.

A loaded run estimates each output's variance from its states at ``t_j = (j + 1) h``, the
kept steps ``j = first .. stop - 1``.  The LPTV reference gives the random part's variance
``s^2(t)`` as its mean over the cycle, ``(1/T) int_0^T s^2``.  The run sees the mean of
``s^2(t_j)`` over its samples instead.  For a DOF the profile is smooth and the two agree
to far below any interval.  A mesh force ``k(t) (delta + e) + c (delta' + e')`` jumps where
a piecewise-constant stiffness switches.  On a grid of ``p`` steps per ``q`` common periods
the share of samples on each level then differs from the level's share of the cycle by up to
``1/p``, and a sample that falls on a switch takes the stiffness law's side of it.  In the
harmonic picture, the grid mean of ``|sum_n G_n exp(i n W t)|^2`` adds the products of the
harmonics ``n`` and ``n + l p`` for every ``l``, and the harmonics of a jumping output decay
slowly.

:func:`sampled_random_variance` computes the grid mean exactly for piecewise-constant
meshes.  It uses the level-by-level closed form of
:func:`gearmj.analytic.lptv.exactrandom.exact_random_response` at the grid's phases
``k / p``.  Each phase carries the number of kept samples on it, and sits on the level that
the run's own stiffness law (:meth:`MeshStiffness.k_of_time` at the sample's time) picks.
It returns both means.  Their difference relative to the reference's total variance is the
sampling part of the predicted bias (:func:`sampling_share`).

A table stiffness (piecewise linear, continuous) leaves the mesh force continuous.  Its
harmonic-ladder random part keeps ``N < p / 2`` harmonics, and a truncated profile's mean over
``p`` uniform phases equals its cycle mean exactly.  So the sampling part of a table is not
computed; it is reported as absent (None), not as 0.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.lptv.exactrandom import exact_random_response
from gearmj.analytic.lptv.floquet import floquet
from gearmj.analytic.lptv.levelpower import segment_form
from gearmj.analytic.lptv.response import build_model

__all__ = ["SampledRandom", "sampled_random_variance", "sample_phases", "sampling_share",
           "SAMPLING_RTOL", "MAX_GRID_PHASES"]

#: accuracy asked of the frequency quadrature of both means; they share the panels, so their
#: difference is far more accurate than either
SAMPLING_RTOL = 1e-7
#: most grid phases evaluated (the cost grows as phases x frequency nodes; two_stage.toml's
#: 10733 phases take about 8 s on one busy core)
MAX_GRID_PHASES = 40_000


@dataclasses.dataclass(frozen=True, eq=False)
class SampledRandom:
    """The random part's variance of every output, over the cycle and on a run's grid.

    Attributes
    ----------
    names : tuple of str
        The DOFs, then the force outputs.
    cycle : ndarray, shape (n,)
        ``(1/T) int_0^T s^2(t) dt`` [m^2, rad^2, N^2]: the LPTV reference's random variance.
    grid : ndarray, shape (n,)
        The mean of ``s^2(t_j)`` over the run's kept samples [same units].
    grid_phases : int
        ``p``: distinct phases of the sample grid in a common period.
    quadrature_error : float
        The quadrature's own estimate (relative, the larger of the two means').
    """

    names: tuple[str, ...]
    cycle: NDArray[np.float64]
    grid: NDArray[np.float64]
    grid_phases: int
    quadrature_error: float


def sample_phases(stiffness, f_mesh_hz: Sequence[float], timestep_s: float, p: int, q: int,
                  kept: tuple[int, int]) -> tuple[NDArray, NDArray, NDArray]:
    """The kept samples grouped by phase and by the stiffnesses the run reads there.

    Sample ``j`` is at ``t_j = (j + 1) h``, at phase ``((j + 1) q mod p) / p`` of the common
    period (``p h = q T``).  The stiffnesses are the run's own, ``k_m(t_j)``, so a sample on
    a switch lands on the side the run takes.

    Returns
    -------
    phase : ndarray, shape (g,)
        Phases ``t / T`` of the groups.
    k : ndarray, shape (g, nmesh)
        Each group's mesh stiffnesses [N/m].
    count : ndarray of int, shape (g,)
        Kept samples in each group.
    """
    j = np.arange(int(kept[0]), int(kept[1]))
    t = (j + 1) * float(timestep_s)
    cls = ((j + 1) * int(q)) % int(p)
    kt = np.stack([s.k_of_time(t, f) for s, f in zip(stiffness, f_mesh_hz)], axis=1)
    keys, inverse, count = np.unique(np.column_stack([cls, kt]), axis=0, return_inverse=True,
                                     return_counts=True)
    return keys[:, 0] / p, keys[:, 1:], count


def _levels(form, phase: NDArray, k: NDArray) -> NDArray | None:
    """The level of each phase whose stiffnesses are ``k``: the one containing the phase,
    or at a switch the one on the side that ``k`` names (the level before a switch is then
    evaluated at its end); None if none matches."""
    T, S = form.period_s, form.combo.size
    t = np.asarray(phase, float) * T
    tol = 1e-9 * T
    after = np.clip(np.searchsorted(form.start_s, t + tol, side="right") - 1, 0, S - 1)
    before = np.searchsorted(form.start_s, t - tol, side="right") - 1
    before = np.where(before < 0, S - 1, before)  # phase 0: the end of the last level

    def matches(seg):
        kk = form.k[form.combo[seg]]
        return np.all(np.abs(kk - k) <= 1e-12 * np.abs(k), axis=1)

    ok_after, ok_before = matches(after), matches(before)
    if not np.all(ok_after | ok_before):
        return None
    return np.where(ok_after, after, before)


def sampled_random_variance(system, stiffness, spectra, *, f_base_hz: float,
                            timestep_s: float, kept: tuple[int, int], p: int, q: int,
                            orders: Sequence[int] | None = None, outputs=None,
                            errors=None) -> SampledRandom | None:
    """The random part's cycle mean and grid mean of every DOF and force output.

    Parameters
    ----------
    system : LinearSystem
        The model at the cycle-mean stiffness (as for the LPTV reference).
    stiffness : sequence of MeshStiffness
        Each mesh's ``k_m(t)``.
    spectra : sequence of ErrorSpectrum
        Each mesh's error PSD (two-sided per rad/s).
    f_base_hz : float
        Fundamental of the common period [Hz].
    timestep_s : float
        The run's step ``h`` [s].
    kept : (int, int)
        The run's kept steps ``first, stop``.
    p, q : int
        ``p`` steps last ``q`` common periods exactly
        (:func:`gearmj.sim.periodicbias.orbit_period`).
    orders, outputs, errors
        As :func:`gearmj.analytic.lptv.response.lptv_response`.

    Returns
    -------
    SampledRandom or None
        None where the meshes are not all piecewise constant (a table or geometry cycle:
        module notes), where a level's eigenvectors are ill conditioned, where a sample's
        stiffnesses match no level, or where the grid has more than
        :data:`MAX_GRID_PHASES` phases.
    """
    if p > MAX_GRID_PHASES:
        return None
    model = build_model(system, stiffness, f_base_hz, None, orders=orders, outputs=outputs,
                        errors=errors)
    if model.time_invariant or not model.piecewise_constant:
        return None
    form = segment_form(model)
    if form is None:
        return None
    o = tuple(orders) if orders is not None else (1,) * len(stiffness)
    phase, k, count = sample_phases(stiffness, [f_base_hz * m for m in o], timestep_s, p, q,
                                    kept)
    levels = _levels(form, phase, k)
    if levels is None:
        return None
    res = exact_random_response(form, tuple(spectra), floquet(model).multipliers,
                                rtol=SAMPLING_RTOL, phases=phase, levels=levels)
    n, nm = system.n, len(system.mesh_names)
    keep = np.r_[np.arange(n), np.arange(n + nm, res.average.size)]  # drop the deflections
    grid = (count[:, None] * res.at_phase).sum(axis=0) / count.sum()
    names = tuple(model.dofs[i] for i in keep)
    return SampledRandom(names, res.average[keep], grid[keep], int(p),
                         float(res.quadrature_error))


def sampling_share(sampled: SampledRandom | None, total_variance: dict[str, float]
                   ) -> dict[str, float]:
    """Per output, the grid's shift of the random part relative to the reference's total
    variance: ``(grid - cycle) / total`` [-]; empty without a sampled part."""
    if sampled is None:
        return {}
    out = {}
    for name, c, g in zip(sampled.names, sampled.cycle, sampled.grid):
        v = total_variance.get(name)
        if v is not None and v > 0 and math.isfinite(v):
            out[name] = float((g - c) / v)
    return out
