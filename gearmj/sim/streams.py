"""The error streams of the rollouts and the output streams beside them (what the kernel samples).

* :func:`realisation`: the error signal of one rollout of one excitation, drawn from the
  rollout's own stream ``SeedSequence(seed).spawn(R)[i]``; :func:`mesh_realisations`: one
  stream per mesh (:func:`gearmj.sim.meshforces.mesh_seed_sequences`), which with one mesh
  is the rollout's own, so the packaged pair and a one-mesh train draw exactly
  :func:`realisation`'s numbers; all meshes of a rollout share the first mesh's line shift
  (one line grid).
* :func:`mesh_signals` draws a block of rollouts of any plan, one stream per mesh (or one
  joint draw of a production gearbox of several meshes);
  :func:`sample_errors` samples them over a chunk of steps.
* :func:`stationary_state`: the steady state of the sum over meshes (a stationary start).
* :class:`OutputStream` and :class:`LoadedOutputStream` evaluate a plan's outputs (bearing and
  mesh forces, :mod:`gearmj.analytic.lti.outputs`) at every kept state from ``qpos``,
  ``qvel`` and the errors *at the state's time* (:func:`at_offset` re-samples a realisation on
  the step ends), and stream them into their own :class:`gearmj.sim.stats.StreamStats`.

These depend on the plan's data only (:mod:`gearmj.sim.plan`), never on where a group runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from functools import partial

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.system import LinearSystem

from gearmj.sim.config import MonteCarloConfig
from gearmj.sim.meshforces import mesh_seed_sequences
from gearmj.sim.periodicerror import PeriodicErrorSignal, WithPeriodicError
from gearmj.sim.signals import ErrorSignal, synthesise
from gearmj.sim.stats import StreamStats
from gearmj.sim.steady import steady_state

__all__ = ["realisation", "mesh_realisations", "at_offset", "stationary_state", "mesh_signals",
           "sample_errors", "OutputStream", "LoadedOutputStream"]


def realisation(spectrum: ErrorSpectrum, config: MonteCarloConfig, index: int) -> ErrorSignal:
    """The error signal of rollout ``index`` (its own ``SeedSequence.spawn`` stream).

    ``spectrum`` is a stationary error spectrum, or an excitation with a method
    ``error_signal(timestep_s=, period_s=, rng=)`` that draws the rollout's signal itself
    (e.g. :class:`gearmj.sim.linesignal.ProductionExcitation`: one gearbox a rollout).
    """
    seq = np.random.SeedSequence(config.seed).spawn(index + 1)[index]
    rng = np.random.default_rng(seq)
    draw = getattr(spectrum, "error_signal", None)
    if draw is not None:
        return draw(timestep_s=config.timestep_s, period_s=config.period_s, rng=rng)
    return synthesise(spectrum, timestep_s=config.timestep_s, period_s=config.period_s, rng=rng)


def mesh_realisations(spectra: Sequence[ErrorSpectrum], *, seed: int, index: int,
                      timestep_s: float, period_s: float) -> tuple[ErrorSignal, ...]:
    """The error signal of every mesh of rollout ``index``, all on one line grid.

    Mesh ``m`` draws its amplitudes from its own stream
    (:func:`gearmj.sim.meshforces.mesh_seed_sequences`); the line shift ``u`` is the first
    mesh's, drawn from its stream as :func:`gearmj.sim.signals.synthesise` draws it, and every
    other mesh takes it (``shift=``).  The lines of all meshes then sit at ``(k + u) dw``, so
    over whole signal periods a linear output's mean square is one chi-square with 2 dof per
    bin (:func:`gearmj.sim.intervals.stationary_forms`); the amplitudes of different meshes
    stay independent.  With one mesh this is :func:`realisation` exactly (the same stream;
    the first mesh's excitation may draw its own signal, ``error_signal``, as there).
    """
    seqs = mesh_seed_sequences(seed, index, len(spectra))
    draw = getattr(spectra[0], "error_signal", None)  # an excitation that draws itself
    first = (draw if draw is not None else partial(synthesise, spectra[0]))(
        timestep_s=timestep_s, period_s=period_s, rng=np.random.default_rng(seqs[0]))
    return (first,) + tuple(
        synthesise(s, timestep_s=timestep_s, period_s=period_s,
                   rng=np.random.default_rng(q), shift=first.shift)
        for s, q in zip(spectra[1:], seqs[1:]))


def at_offset(signal: ErrorSignal, offset: float) -> ErrorSignal:
    """The same realisation sampled at ``t_n = (n + offset) dt`` (same lines, exact).

    The kernel drives a step with the error at its midpoint (offset 1/2); an output at the
    state after step ``j``, time ``(j + 1) dt``, needs the error at offset 1.  A signal with
    a periodic error (:class:`gearmj.sim.periodicerror.WithPeriodicError`) moves both parts.
    """
    if isinstance(signal, WithPeriodicError):
        return WithPeriodicError(at_offset(signal.random, offset),
                                 signal.periodic.at_offset(offset))
    n = signal.period_e.size
    dw, dt = signal.dw_rad_s, signal.timestep_s
    k = np.rint(signal.line_omega_rad_s / dw - signal.shift).astype(int)
    base = signal.line_amplitude_m * np.exp(1j * k * dw * offset * dt)
    spec = np.zeros(n, complex)
    np.add.at(spec, k % n, base)
    spec_dot = np.zeros(n, complex)
    np.add.at(spec_dot, k % n, 1j * signal.line_omega_rad_s * base)
    return dataclasses.replace(signal, offset=float(offset), period_e=np.fft.ifft(spec) * n,
                               period_edot=np.fft.ifft(spec_dot) * n)


def stationary_state(system: LinearSystem,
                     signals: Sequence[ErrorSignal]) -> tuple[NDArray, NDArray]:
    """Steady displacement and velocity at ``t = 0`` for one signal per mesh (their sum)."""
    if len(signals) == 1:
        return steady_state(system, signals[0])
    x, v = np.zeros(system.n), np.zeros(system.n)
    for m, sig in enumerate(signals):
        xm, vm = steady_state(system.for_mesh(m), sig)
        x += xm
        v += vm
    return x, v


def mesh_signals(plan, ids: range) -> list[tuple]:
    """The error signal of every mesh of rollouts ``ids`` of an ``EnsemblePlan``.

    A plan that names each mesh's excitation (``plan.mesh_spectra``: every plan of one mesh,
    and every plan of several meshes driven by PSDs) draws one stream per mesh
    (:func:`mesh_realisations`; with one mesh the rollout's own stream, the numbers of
    :func:`realisation`); an excitation that draws all meshes at once (``mesh_error_signals``,
    a production gearbox of several meshes, ``plan.mesh_spectra`` empty) takes the rollout's
    own stream.  A loaded
    plan's periodic mesh errors (``plan.loaded.mesh_errors``) are added to their meshes'
    signals (:class:`gearmj.sim.periodicerror.WithPeriodicError`)."""
    cfg = plan.config
    if not plan.mesh_spectra:
        joint = plan.spectrum.mesh_error_signals  # one draw a rollout feeds every mesh
        return [joint(timestep_s=cfg.timestep_s,
                      rng=np.random.default_rng(mesh_seed_sequences(cfg.seed, i, 1)[0]))
                for i in ids]
    rows = [mesh_realisations(plan.spectra, seed=cfg.seed, index=i, timestep_s=cfg.timestep_s,
                              period_s=cfg.period_s) for i in ids]
    ls = plan.loaded
    if ls is None or not ls.mesh_errors:
        return rows
    periodic = [None if err is None else
                PeriodicErrorSignal(err, f, s.offset_cycles, cfg.timestep_s)
                for err, s, f in zip(ls.mesh_errors, ls.stiffness, ls.mesh_frequencies_hz)]
    return [tuple(sig if p is None else WithPeriodicError(sig, p)
                  for sig, p in zip(row, periodic)) for row in rows]


def sample_errors(meshes: list[tuple], start: int, count: int) -> tuple[NDArray, NDArray]:
    """Errors and rates (R, count) for one mesh, (R, count, nmesh) for several."""
    if len(meshes[0]) == 1:
        return tuple(np.array(a) for a in zip(*(row[0].sample(start, count) for row in meshes)))
    per = [[s.sample(start, count) for s in row] for row in meshes]
    return (np.array([[p[0] for p in row] for row in per]).transpose(0, 2, 1),
            np.array([[p[1] for p in row] for row in per]).transpose(0, 2, 1))


class OutputStream:
    """Outputs of the kept states, streamed into their own statistics.

    State ``j`` of a chunk from sample ``c`` holds time ``(c + j + 1) dt``; the errors there
    come from the same realisations re-sampled on the step ends (:func:`at_offset`), so
    each output is exact at the state's time.
    """

    def __init__(self, plan, meshes: list[tuple], gm, R: int) -> None:
        self.map = plan.outputs
        self.ends = [tuple(at_offset(s, 1.0) for s in row) for row in meshes]
        self.qidx = 1 + gm.qpos_index  # FULLPHYSICS state = [time, qpos, qvel, ...]
        self.vidx = 1 + gm.model.nq + gm.qvel_index
        self.acc = StreamStats(R, len(self.map.names), block=plan.block,
                               timestep_s=plan.config.timestep_s)

    def push(self, states: NDArray, first: int, count: int) -> None:
        """Add the outputs of ``states`` (R, count, nstate), the first at sample ``first``."""
        e, ed = sample_errors(self.ends, first, count)
        if e.ndim == 2:
            e, ed = e[..., None], ed[..., None]
        self.acc.push(self.map.evaluate(states[:, :, self.qidx], states[:, :, self.vidx],
                                        e, ed))


class LoadedOutputStream(OutputStream):
    """Outputs of a loaded run: each mesh's own force law at the state's time.

    A row of the constant-stiffness map reads mesh ``b``'s force law with weight
    ``g_b = De[b] / k_mean_b`` (the mesh force itself: 1; a bearing force: 0).  Its loaded
    value replaces ``g_b`` times the linear law ``k_mean_b (delta_b + e_b) + c_b (delta_b' +
    e_b')`` by ``g_b`` times the mesh's actual force: ``k_b(t) (delta_b + e_b) + c_b (...)`` in
    contact, with a gap ``B_b`` zero for ``-B_b <= delta_b + e_b <= 0`` and
    ``k_b(t) (delta_b + e_b + B_b) + c_b (...)`` beyond it.  ``k_b(t)`` is the stiffness at
    the state's time (:meth:`MeshStiffness.k_of_time`).
    """

    def __init__(self, plan, meshes: list[tuple], gm, R: int, system: LinearSystem) -> None:
        super().__init__(plan, meshes, gm, R)
        ls = plan.loaded
        self.dt = plan.config.timestep_s
        self.J, self.k, self.c = system.mesh_J, system.mesh_k, system.mesh_c
        self.g = self.map.De / self.k[None, :]  # (nout, nmesh)
        self.stiffness, self.f_hz, self.gap = ls.stiffness, ls.mesh_frequencies_hz, ls.backlash_m

    def push(self, states: NDArray, first: int, count: int) -> None:
        """Add the outputs of ``states`` (R, count, nstate), the first at sample ``first``."""
        e, ed = sample_errors(self.ends, first, count)
        if e.ndim == 2:
            e, ed = e[..., None], ed[..., None]
        x, v = states[:, :, self.qidx], states[:, :, self.vidx]
        y = self.map.evaluate(x, v, e, ed)
        t = (first + 1 + np.arange(count)) * self.dt  # state j of the chunk: (first + j + 1) dt
        d = x @ self.J.T + e  # (R, count, nmesh)
        rate = v @ self.J.T + ed
        for b, (stiff, f, gap) in enumerate(zip(self.stiffness, self.f_hz, self.gap)):
            if not np.any(self.g[:, b]):
                continue
            kt = stiff.k_of_time(t, f)
            actual = kt * d[:, :, b] + self.c[b] * rate[:, :, b]
            if gap is not None:
                back = kt * (d[:, :, b] + gap) + self.c[b] * rate[:, :, b]
                actual = np.where(d[:, :, b] > 0, actual,
                                  np.where(d[:, :, b] < -gap, back, 0.0))
            linear = self.k[b] * d[:, :, b] + self.c[b] * rate[:, :, b]
            y = y + (actual - linear)[..., None] * self.g[:, b]
        self.acc.push(y)
