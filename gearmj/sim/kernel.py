"""The one Monte Carlo kernel: a pure function that simulates a block of rollouts of a plan.

:func:`simulate_group` runs the rollouts ``ids`` of an :class:`gearmj.sim.plan.EnsemblePlan`
(built by a front-end: :func:`gearmj.sim.ensemble.plan_ensemble`,
:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`, ...) and
returns a :class:`gearmj.sim.plan.GroupResult`.  It depends on nothing but its arguments:
rollout ``i`` draws each mesh's error from its own stream, with one mesh
``SeedSequence(seed).spawn(R)[i]`` (:func:`gearmj.sim.streams.mesh_signals`) and the statistics of a rollout do not depend on
which other rollouts share its group (:mod:`gearmj.sim.stats`).  So any executor
(:mod:`gearmj.sim.runner`), with any number of workers and any task size, gives the same
numbers once the groups are joined in rollout order (:func:`gearmj.sim.runs.assemble`).

A worker compiles the model from the plan's description (the pair's parameters or a train)
itself, once per process (:func:`gearmj.sim.strategies.compiled_linear`,
:func:`gearmj.sim.strategies.compiled_loaded`).  The force model is a strategy
(:class:`gearmj.sim.plan.ForceModel`, the classes in :mod:`gearmj.sim.strategies`):

* ``LINEAR_ERROR``: ``-(k_m e_m + c_m e_m') J_m`` of every mesh, summed, in ``qfrc_applied``,
  ``mujoco.rollout`` (:func:`gearmj.sim.ensemble.plan_ensemble`, any model);
* ``TIME_VARYING``: the loaded model, each mesh's ``k(t) - k_mean`` through its mesh
  actuator plus torques and error forces in ``qfrc_applied`` (:mod:`gearmj.sim.loadedmeshes`,
  the pair's and a train's alike), ``mujoco.rollout``;
* ``BACKLASH``: the piecewise mesh through ``mjcb_passive`` and ``mj_step``
  (:mod:`gearmj.sim.backlash`).  The callback is global to the process, so such groups take a
  process-wide lock: threads of one process run them one after another, and only separate
  processes (Dask workers) run them in parallel.

A plan's ``outputs`` (bearing and mesh forces) stream beside the DOFs into their own
statistics (:class:`gearmj.sim.streams.OutputStream`).

Divergence detection lives here once: MuJoCo's bad-qacc/qvel/qpos warnings, a reset of the
simulated time, or a non-finite state raise :class:`gearmj.sim.guards.SimulationDiverged`.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator

import mujoco
import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.system import LinearSystem

from gearmj.sim.config import Start
from gearmj.sim.control_variate import window_control
from gearmj.sim.guards import LINEAR_HINT, MujocoWarnings, SimulationDiverged, check_warnings
from gearmj.sim.plan import EnsemblePlan, GroupResult
from gearmj.sim.stats import StreamStats
from gearmj.sim.streams import (LoadedOutputStream, OutputStream, mesh_signals, sample_errors,
                                stationary_state)
from gearmj.sim.strategies import STRATEGIES

__all__ = ["simulate_group", "check_divergence"]


def check_divergence(datas: list[mujoco.MjData], out: NDArray, t_end_s: float,
                     timestep_s: float, seen: MujocoWarnings | None = None, *,
                     hint: str = LINEAR_HINT) -> None:
    """Raise :class:`SimulationDiverged` if a chunk ending at ``t_end_s`` went wrong.

    Raises
    ------
    SimulationDiverged
        On a MuJoCo bad-qacc/qvel/qpos warning, a non-finite final state, or a final time
        that is not ``t_end_s`` (MuJoCo resets a diverged state silently).
    """
    check_warnings(datas, seen, hint=hint)  # one line, with MuJoCo's own words and a cause
    if not (np.all(np.isfinite(out[:, -1])) and
            np.allclose(out[:, -1, 0], t_end_s, rtol=1e-9, atol=0.5 * timestep_s)):
        raise SimulationDiverged(
            f"rollout state became non-finite or was reset before t = {t_end_s:.6g} s")


@contextlib.contextmanager
def _collecting() -> Iterator[MujocoWarnings]:
    """MuJoCo's warning texts of one group (for a one-line divergence message)."""
    seen = MujocoWarnings().start()
    try:
        yield seen
    finally:
        seen.stop()


def _divergence_hint(plan: EnsemblePlan) -> str:
    """The likely cause named when a group of ``plan`` diverges."""
    if plan.loaded is None:
        return LINEAR_HINT
    sd_m = math.sqrt(max(s.variance_m2 for s in plan.spectra))
    torque = (plan.loaded.config.input_torque_nm if plan.loaded.config is not None
              else float(np.abs(plan.loaded.static_force).max()))
    return (f"a loaded run is not linear in its inputs and cannot be rescaled; an error SD of "
            f"{sd_m:.3g} m with {torque:g} N.m is too large for it "
            "(MuJoCo's limit is 1e10 on any acceleration), or --timestep is too large")


def simulate_group(plan: EnsemblePlan, ids: range, *, threads: int | None = None,
                   progress: Callable[[int], None] | None = None) -> GroupResult:
    """Simulate the consecutive rollouts ``ids`` of ``plan``.

    Parameters
    ----------
    plan : EnsemblePlan
        The ensemble.
    ids : range
        Consecutive rollout ids (step 1) within ``range(plan.rollouts)``.
    threads : int, optional
        MjData / threads for ``mujoco.rollout`` (default ``plan.config.n_threads``); does
        not change the numbers.
    progress : callable, optional
        Called as ``progress(steps)`` with this group's simulated steps after each chunk.

    Returns
    -------
    GroupResult
        Statistics (and loaded-run figures) of these rollouts.

    Raises
    ------
    SimulationDiverged
        When a rollout diverges (see :func:`check_divergence`).
    ValueError
        When ``ids`` is empty, not consecutive or outside the ensemble.
    """
    if len(ids) == 0 or ids.step != 1 or ids.start < 0 or ids.stop > plan.rollouts:
        raise ValueError(f"rollout ids {ids!r} are not a block of range({plan.rollouts})")
    t0 = time.perf_counter()
    cfg, R, dt, n_steps = plan.config, len(ids), plan.config.timestep_s, plan.n_steps
    strategy = STRATEGIES[plan.force](plan, threads or cfg.n_threads)
    gm, m = strategy.gm, strategy.gm.model
    meshes = mesh_signals(plan, ids)  # (R, nmesh) signals: one stream per mesh
    acc = StreamStats(R, len(plan.dofs), block=plan.block, timestep_s=dt)
    state = np.tile(strategy.base_state(), (R, 1))
    if cfg.start_mode is Start.STATIONARY and plan.loaded is None:
        for r, row in enumerate(meshes):
            x0, v0 = stationary_state(strategy.system, row)
            state[r, 1 + gm.qpos_index] = x0
            state[r, 1 + m.nq + gm.qvel_index] = v0
    qidx = 1 + gm.qpos_index  # FULLPHYSICS state = [time, qpos, qvel, ...]
    outs = None
    if plan.outputs is not None:
        outs = (OutputStream(plan, meshes, strategy.gm, R) if plan.loaded is None else
                LoadedOutputStream(plan, meshes, strategy.gm, R, strategy.system))
    n_trace = int(round(cfg.trace_s / dt)) if ids.start == 0 else 0
    trace = np.zeros((0, len(plan.dofs)))
    loaded = plan.loaded is not None
    if loaded:
        vidx = 1 + m.nq + gm.qvel_index
        # theta_m's rate of the rigid rotation from the rigid-body momentum phi^T M v: the
        # elastic modes are M-orthogonal to phi, so the vibration does not enter it
        sysm = strategy.system
        phi = sysm.rigid_mode()
        rigid_rate = sysm.M @ phi * (phi[plan.dofs.index(plan.loaded.input_dof)]
                                     / (phi @ sysm.M @ phi))
        n_lost = np.zeros((R, len(plan.loaded.stiffness)))
        v_first, t_first = None, 0.0
    hint = _divergence_hint(plan)
    with strategy.scope(), _collecting() as seen:
        for c0 in range(0, n_steps, cfg.chunk_steps):
            n = min(cfg.chunk_steps, n_steps - c0)
            e, ed = sample_errors(meshes, c0, n + 1)
            out = strategy.advance(state, c0, e, ed)
            check_divergence(strategy.datas, out, (c0 + n) * dt, dt, seen, hint=hint)
            state = out[:, -1, :].copy()
            lo = max(plan.first_kept - c0, 0)
            if lo < n:
                y = out[:, lo:, :][:, :, qidx]
                acc.push(y)
                if outs is not None:
                    outs.push(out[:, lo:, :], c0 + lo, n - lo)
                if trace.shape[0] < n_trace:
                    trace = np.concatenate([trace, y[0, :n_trace - trace.shape[0]]])
                if loaded:
                    e_state = 0.5 * (e[:, lo:n] + e[:, lo + 1:n + 1])  # e at (j+1) dt
                    if e.ndim == 2:  # one mesh
                        e_state = e_state[..., None]
                    n_lost += np.sum(y @ strategy.system.mesh_J.T + e_state <= 0.0, axis=1)
                    if v_first is None:
                        v_first, t_first = out[:, lo, vidx] @ rigid_rate, out[0, lo, 0]
                    v_last, t_last = out[:, -1, vidx] @ rigid_rate, out[0, -1, 0]
            if progress is not None:
                progress(R * (c0 + n))
    stats = acc.finish()
    lost = accel = cv_x = cv_m = None
    if loaded:
        lost = n_lost / stats.samples
        span = t_last - t_first
        accel = (v_last - v_first) / span if span > 0 else np.zeros(R)
        if plan.loaded.control_variate and all(isinstance(x, ErrorSpectrum)
                                               for x in plan.spectra):
            cv_x, cv_m = _controls(plan, strategy.system, meshes, stats.samples)
    return GroupResult(ids.start, R, stats, trace, lost, accel, time.perf_counter() - t0,
                       control_variance=cv_x, control_expected=cv_m,
                       output_stats=outs.acc.finish() if outs is not None else None)


def _controls(plan: EnsemblePlan, system: LinearSystem, meshes: list[tuple],
              samples: int) -> tuple[NDArray, NDArray]:
    """Each rollout's control and its exact mean over the kept samples (loaded runs);
    ``meshes`` holds each rollout's error signal of every mesh."""
    dt = plan.config.timestep_s
    t0 = (plan.first_kept + 1) * dt  # the state after step j is at (j + 1) dt
    pairs = [window_control(system, row, plan.spectra, t0, dt, samples) for row in meshes]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
