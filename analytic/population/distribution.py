"""Vibration of a production batch: the exact distribution of the per-gearbox RMS.

One gearbox has line amplitudes ``A_n`` (mesh by mesh) at frequencies ``w_n``; in the steady
state output ``j`` is ``Re sum_n b_jn exp(i w_n t)`` with ``b_jn = sum_mesh H_j,mesh(w_n)
A_n,mesh``, and its mean square over a common period of all lines is

    ms_j = sum_n |b_jn|^2 / 2,

a quadratic form in the Gaussian variables of :class:`~.production.ProductionModel`.  Within
a block of lines (:class:`~.production.LineBlock`) it is ``v^H G v`` with a small Hermitian
``G``; its eigenvalues ``mu`` turn it into ``sum mu |w|^2`` with independent unit ``w``.  A
circular block gives weights ``mu / 2`` on chi-square(2) variables, a real block weights
``mu`` on chi-square(1).  All blocks together: ``ms_j`` is a generalised chi-square, and
:mod:`.gchisq` gives its exact CDF, quantiles and ``E sqrt``.  The RMS percentiles are the
square roots of the mean-square ones (a monotone map).

The FRFs are taken per mesh from ``system.mesh_J``, ``mesh_k`` and ``mesh_c`` (a train with
several meshes works unchanged); DOF names come from ``system.dofs``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.population import blockweights, gchisq
from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.population.lineresponse import mesh_frequency_response, output_response
from gearmj.analytic.excitation.production import LineBlock, ProductionModel
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.lptv.threads import single_blas_thread
from gearmj.analytic.population.blockweights import LARGE_BLOCK, GramMap, stacked_weights

__all__ = ["PERCENTILES", "CHUNK_SPEEDS", "mesh_frequency_response", "output_response",
           "PopulationStats", "population_weights", "population"]

PERCENTILES: tuple[float, ...] = (50.0, 90.0, 95.0, 99.0)
#: speeds computed together: the working arrays of a chunk, not the number of speeds, set the
#: memory (a few MB a chunk for the pair)
CHUNK_SPEEDS: int = 32


def _plan(model: ProductionModel) -> tuple[tuple[bool, list[LineBlock] | GramMap], ...]:
    """The groups of blocks solved together: (circular, blocks to stack, or a block's map).

    Small blocks are padded to one stack; a large one (gears on one shaft couple all their
    orders into one block) is computed alone, so that no small block is padded to its size,
    and a large real one through its sparse Gram map (:mod:`.blockweights`).
    """
    out: list = []
    for circular in (True, False):
        blocks = [b for b in model.blocks if b.circular == circular]
        small = [b for b in blocks if b.coef.shape[2] <= LARGE_BLOCK]
        if small:
            out.append((circular, small))
        for b in blocks:
            if b.coef.shape[2] > LARGE_BLOCK:
                out.append((circular, [b] if circular else GramMap.of(b)))
    return tuple(out)


def population_weights(model: ProductionModel, system: LinearSystem,
                       speed_rpm: ArrayLike, *,
                       outputs: OutputMap | None = None) -> tuple[NDArray, NDArray]:
    """Generalised chi-square weights of every output's mean square at each speed.

    Parameters
    ----------
    model : ProductionModel
        The random line model.
    system : LinearSystem
        The linear model (its meshes must match ``model.n_mesh``).
    speed_rpm : array_like, shape (S,)
        Driving speeds [rpm].
    outputs : OutputMap, optional
        Outputs (bearing and mesh forces) after the DOFs.

    Returns
    -------
    lam : ndarray, shape (S, ndof + nout, W)
        Weights [unit^2 of each output].
    nu : ndarray, shape (W,)
        Degrees of freedom of each weight.

    Raises
    ------
    InputError
        For a speed that is not > 0, or meshes that do not match.
    """
    speeds = np.atleast_1d(np.asarray(speed_rpm, float))
    if speeds.ndim != 1 or speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
        raise InputError(f"speeds must be > 0 rpm, got {speed_rpm!r}")
    if system.n_mesh != model.n_mesh:
        raise InputError(f"the model has {model.n_mesh} meshes but the system {system.n_mesh}")
    with single_blas_thread():
        return _weights(_plan(model), model, system, speeds, outputs)


def _weights(plan: tuple, model: ProductionModel, system: LinearSystem, speeds: NDArray,
             outputs: OutputMap | None) -> tuple[NDArray, NDArray]:
    """:func:`population_weights` of checked speeds, with the block groups of ``plan``."""
    w_unit = 2 * np.pi / 60.0 / model.denominator
    omega = speeds[:, None] * w_unit * model.line_units[None, :]          # (S, nline)
    H = output_response(system, outputs, omega.ravel())
    n_out = H.shape[-1]
    H = H.reshape(speeds.size, model.line_units.size, model.n_mesh, n_out)
    lams, nus = [], []
    for circular in (True, False):
        parts = [g.weights(H) if isinstance(g, GramMap) else stacked_weights(H, g, circular)
                 for c, g in plan if c == circular]
        if not parts:
            continue
        mu = np.concatenate(parts, axis=-1).reshape(speeds.size, n_out, -1)
        lams.append(mu)
        nus.append(np.full(mu.shape[-1], 2.0 if circular else 1.0))
    # Sorted within each part (one dof per part), weights below 1e-13 of the case's mean
    # (eigen-solver round-off of padded blocks) are cut where no case needs them.
    total = sum((m * n[0]).sum(axis=-1) for m, n in zip(lams, nus))[..., None]
    out_l, out_n = [], []
    for m, n in zip(lams, nus):
        m = -np.sort(-m, axis=-1)
        m = np.where(m > 1e-13 * total, m, 0.0)
        width = max(int(np.max(np.count_nonzero(m, axis=-1))), 1)
        out_l.append(m[..., :width])
        out_n.append(n[:width])
    return np.concatenate(out_l, axis=-1), np.concatenate(out_n)


@dataclasses.dataclass(frozen=True, eq=False)
class PopulationStats:
    """Distribution over production of each output's per-gearbox RMS, speed by speed.

    Attributes
    ----------
    speed_rpm : ndarray, shape (S,)
        Driving speeds [rpm].
    dofs : tuple of str
        DOF names (``system.dofs``): the first ``len(dofs)`` columns.
    mean_rms, sd_rms : ndarray, shape (S, nout)
        Mean and SD of the per-gearbox RMS [unit of each output], one column per name of
        :attr:`names`.
    rms_of_mean_square : ndarray, shape (S, nout)
        ``sqrt(E[ms])``, the RMS over the whole batch (what a stationary model reports).
    percentiles : dict of float to ndarray (S, nout)
        RMS percentiles [unit], keyed by percent.
    mesh_frequency_hz : ndarray, shape (S,)
        Mesh frequency of mesh 0 at each speed [Hz].
    assumption : str
        The model and sizing assumption, in words.
    lam : ndarray, shape (S, nout, W), or None
        Generalised chi-square weights of the mean square (None when not kept).
    nu : ndarray, shape (W,), or None
        Their degrees of freedom.
    names : tuple of str
        Every output: the DOFs, then the forces of the output map (empty: DOFs only).
    units : tuple of str
        SI unit of each name.
    mesh_names : tuple of str
        The meshes (columns of :attr:`mesh_frequencies_hz`).
    mesh_frequencies_hz : ndarray, shape (S, nmesh)
        Mesh frequency of every mesh at each speed [Hz].
    """

    speed_rpm: NDArray[np.float64]
    dofs: tuple[str, ...]
    mean_rms: NDArray[np.float64]
    sd_rms: NDArray[np.float64]
    rms_of_mean_square: NDArray[np.float64]
    percentiles: dict[float, NDArray[np.float64]]
    mesh_frequency_hz: NDArray[np.float64]
    assumption: str
    lam: NDArray[np.float64] | None
    nu: NDArray[np.float64] | None
    names: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    mesh_names: tuple[str, ...] = ()
    mesh_frequencies_hz: NDArray[np.float64] | None = None

    def _dof(self, dof: str) -> int:
        names = self.names or self.dofs
        if dof not in names:
            raise InputError(f"unknown output {dof!r}; choose from {', '.join(names)}")
        return names.index(dof)

    def _weights(self) -> tuple[NDArray, NDArray]:
        if self.lam is None or self.nu is None:
            raise InputError("these statistics were computed without their weights "
                             "(population(..., keep_weights=True) keeps them)")
        return self.lam, self.nu

    def cdf_rms(self, rms: ArrayLike, *, dof: str, speed_index: int = 0) -> NDArray:
        """``P(RMS <= rms)`` for one output at one speed (``rms`` in its unit)."""
        lam_all, nu = self._weights()
        r = np.asarray(rms, float)
        lam = lam_all[speed_index, self._dof(dof)]
        return gchisq.cdf(lam, nu, np.where(r > 0, r, 0.0) ** 2)

    def exceedance(self, limit: float, *, dof: str) -> NDArray[np.float64]:
        """``P(RMS > limit)`` of one output at every speed, shape (S,).

        Raises
        ------
        InputError
            For a limit that is not > 0 or an unknown output.
        """
        if not (math.isfinite(limit) and limit > 0):
            raise InputError(f"limit {limit!r} must be a positive RMS (SI)")
        lam_all, nu = self._weights()
        lam = lam_all[:, self._dof(dof)]
        return gchisq.sf(lam, nu, np.full(lam.shape[0], float(limit) ** 2))


def _chunk_stats(lam: NDArray, nu: NDArray, percentiles: tuple[float, ...]) -> tuple:
    """Active mask, ``E ms``, ``E sqrt(ms)`` and mean-square quantiles of a block of speeds.

    The cases (speed, output) go through :mod:`.gchisq` in batches whose node arrays stay
    near :data:`.blockweights.WORK_BYTES` (81 real nodes of ``E sqrt`` by ``W`` weights, a
    quarter of it: they stay in cache; 24 complex contour nodes per level for the quantiles).
    """
    shape = lam.shape[:-1]
    flat = lam.reshape(-1, lam.shape[-1])
    active = gchisq.mean(flat, nu) > 0
    safe = np.where(active[:, None], flat, 0.0)
    safe[:, 0] = np.where(active, safe[:, 0], 1.0)  # placeholder for outputs never excited
    ms = gchisq.mean(safe, nu)
    m_sqrt = np.empty(ms.shape)
    q = np.zeros(ms.shape + (len(percentiles),))
    step = max(8, blockweights.WORK_BYTES // (4 * 81 * 8 * max(nu.size, 1)))
    for lo in range(0, flat.shape[0], step):
        m_sqrt[lo:lo + step] = gchisq.mean_sqrt(safe[lo:lo + step], nu)
    # the quantiles in larger batches: a Talbot contour of 24 complex nodes per case and level
    step = max(8, blockweights.WORK_BYTES // (16 * 24 * max(nu.size, 1) * max(len(percentiles), 1)))
    for lo in range(0, flat.shape[0], step) if percentiles else ():
        part = safe[lo:lo + step]
        q[lo:lo + step] = gchisq.quantile(part[:, None, :], nu, np.array(percentiles) / 100.0)
    return (active.reshape(shape), ms.reshape(shape), m_sqrt.reshape(shape),
            q.reshape(shape + (len(percentiles),)))


def _merge_weights(parts: list[tuple[NDArray, NDArray]]) -> tuple[NDArray, NDArray]:
    """Join weight arrays of consecutive speed blocks (2-dof run, then 1-dof run, zero-padded)."""
    if len(parts) == 1:
        return parts[0]
    w2 = max(int(np.count_nonzero(n == 2)) for _, n in parts)
    w1 = max(int(np.count_nonzero(n == 1)) for _, n in parts)
    out = []
    for lam, n in parts:
        k = int(np.count_nonzero(n == 2))
        block = np.zeros(lam.shape[:-1] + (w2 + w1,))
        block[..., :k] = lam[..., :k]
        block[..., w2:w2 + lam.shape[-1] - k] = lam[..., k:]
        out.append(block)
    return np.concatenate(out), np.concatenate([np.full(w2, 2.0), np.full(w1, 1.0)])


def _run(work, store, starts: range, n_par: int) -> None:
    """``store(work(lo))`` for every ``lo`` of ``starts``, ``n_par`` at a time, in order.

    numpy and LAPACK release the GIL; each speed is computed alone, so the numbers do not
    depend on ``n_par``.  At most ``2 n_par`` chunks are in flight.
    """
    if n_par == 1:
        for lo in starts:
            store(work(lo))
        return
    with ThreadPoolExecutor(n_par) as pool:
        pending: list = []
        for lo in starts:
            pending.append(pool.submit(work, lo))
            if len(pending) >= 2 * n_par:
                store(pending.pop(0).result())
        for f in pending:
            store(f.result())


def population(model: ProductionModel, system: LinearSystem, speed_rpm: ArrayLike, *,
               percentiles: tuple[float, ...] = PERCENTILES,
               outputs: OutputMap | None = None, keep_weights: bool = True,
               threads: int | None = None) -> PopulationStats:
    """Exact mean, SD and percentiles of every output's per-gearbox RMS at each speed.

    The speeds are computed in chunks of :data:`CHUNK_SPEEDS`, at most ``threads`` chunks
    at a time, and within a chunk in batches sized by memory (:mod:`.blockweights`);
    without ``keep_weights`` only the statistics (a few numbers per speed and output)
    outlive a chunk, so the memory does not grow with the number of speeds beyond them.

    Parameters
    ----------
    model : ProductionModel
        The random line model (:func:`~.production.production_model`).
    system : LinearSystem
        The linear model.
    speed_rpm : array_like
        Driving speeds [rpm], each > 0.
    percentiles : tuple of float
        Percent points wanted, each strictly between 0 and 100.
    outputs : OutputMap, optional
        Outputs after the DOFs (e.g. every bearing and mesh force,
        :mod:`gearmj.analytic.lti.outputs`).
    keep_weights : bool
        Keep the weights (``lam``, ``nu``) that :meth:`PopulationStats.cdf_rms` and
        :meth:`PopulationStats.exceedance` need; their size grows with the speeds.
    threads : int, optional
        Chunks computed in parallel (default: the CPU count), each with one BLAS thread.
        The result does not depend on it.

    Returns
    -------
    PopulationStats

    Raises
    ------
    InputError
        For a speed <= 0 or a percentile outside (0, 100).
    """
    for p in percentiles:
        if not (isinstance(p, (int, float)) and 0 < p < 100):
            raise InputError(f"percentile {p!r} must lie strictly between 0 and 100")
    if threads is not None and (isinstance(threads, bool) or int(threads) != threads or threads < 1):
        raise InputError(f"threads {threads!r} must be a whole number >= 1")
    speeds = np.atleast_1d(np.asarray(speed_rpm, float))
    if speeds.ndim != 1 or speeds.size == 0 or np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
        raise InputError(f"speeds must be > 0 rpm, got {speed_rpm!r}")
    if system.n_mesh != model.n_mesh:
        raise InputError(f"the model has {model.n_mesh} meshes but the system {system.n_mesh}")
    n_out = system.n + (len(outputs.names) if outputs is not None else 0)
    S, P = speeds.size, len(percentiles)
    active, ms, m_sqrt = (np.zeros((S, n_out), bool), np.zeros((S, n_out)), np.zeros((S, n_out)))
    q = np.zeros((S, n_out, P))
    kept: list[tuple[NDArray, NDArray]] = []

    def work(lo: int) -> tuple:
        lam_c, nu_c = _weights(plan, model, system, speeds[lo:lo + CHUNK_SPEEDS], outputs)
        return lo, (lam_c, nu_c) if keep_weights else None, _chunk_stats(lam_c, nu_c, percentiles)

    def store(result: tuple) -> None:
        lo, weights, (a, m, r, qq) = result
        sl = slice(lo, lo + a.shape[0])
        active[sl], ms[sl], m_sqrt[sl], q[sl] = a, m, r, qq
        if weights is not None:
            kept.append(weights)

    starts = range(0, S, CHUNK_SPEEDS)
    n_par = max(1, min(int(threads or os.cpu_count() or 1), len(starts)))
    # Parallel over chunks, one BLAS thread each: the work is thousands of small eigen-
    # problems, which a threaded BLAS splits badly (and, with the pool, oversubscribes).
    with single_blas_thread():
        plan = _plan(model)
        _run(work, store, starts, n_par)
    lam, nu = _merge_weights(kept) if keep_weights else (None, None)
    pct = {float(p): np.where(active, np.sqrt(q[..., i]), 0.0) for i, p in enumerate(percentiles)}
    zero = np.where(active, 1.0, 0.0)
    freqs = model.mesh_frequency_hz(1.0)   # per rpm: the frequencies scale with the speed
    f_mesh = speeds[:, None] * np.array([freqs[m] for m in range(model.n_mesh)])[None, :]
    names = tuple(system.dofs) + (tuple(outputs.names) if outputs is not None else ())
    units = tuple("m" if d.startswith("y") else "rad" for d in system.dofs) + (
        tuple(outputs.units) if outputs is not None else ())
    return PopulationStats(
        speed_rpm=speeds, dofs=tuple(system.dofs), mean_rms=m_sqrt * zero,
        sd_rms=np.sqrt(np.maximum(ms - m_sqrt ** 2, 0.0)) * zero,
        rms_of_mean_square=np.sqrt(ms) * zero, percentiles=pct,
        mesh_frequency_hz=f_mesh[:, 0].copy(), assumption=model.describe(), lam=lam, nu=nu,
        names=names, units=units, mesh_names=tuple(system.mesh_names),
        mesh_frequencies_hz=f_mesh)
