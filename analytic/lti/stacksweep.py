"""Vectorised sweeps of a gear train: RMS of every DOF and force over one numeric key.

The swept key is named with the path syntax of ``--set`` (``gear.g1.bearing_stiffness_n_m``,
``mesh.0.stiffness_n_m``, ``inertia.motor.inertia_kg_m2``, ...).  The ends of the range are
validated like a description file (:func:`gearmj.analytic.description.files.load_train`), then all
points are assembled as one stack of systems with the rules of
:mod:`gearmj.analytic.lti.assembly` (the tests hold every point of the stack equal to
:func:`~gearmj.analytic.lti.assembly.train_system`, which is held equal to the MuJoCo
extraction) and integrated in closed form a batch at a time, batches sized by
:func:`gearmj.analytic.lti.meansquare.batch_size` so that memory stays near
``MEMORY_BUDGET_BYTES`` for any number of points.

Each mesh has its own error spectrum (its keys in the file, else the command line's), the
errors are independent, so every DOF's and every force's mean square is the sum of one
closed-form integral per mesh.  Forces are those of
:func:`~gearmj.analytic.lti.assembly.train_force_outputs`: ``F_bearing_<gear>`` of every gear,
then ``F_mesh_<i>`` of every mesh.  An output whose closed form cancels badly (round-off
bound above ``MAX_BOUND``; typically a mesh force, which vanishes at ``w = 0`` because the
train turns freely) is integrated instead by Gauss quadrature of the same pole-residue form,
evaluated point by point; a point whose eigenvectors are nearly defective, or whose quadrature
does not converge, is recomputed through :func:`mean_square_by_mesh` and
:func:`output_mean_square`.  The batched assembly lives in :mod:`gearmj.analytic.lti.stack`.
Sweeping a mesh's ``error_sd_m`` changes no matrix: that mesh's
share scales with ``error_sd_m ** 2``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.frf import PoleResidue, Quantity, pole_residue
from gearmj.analytic.lti.meansquare import (MAX_BOUND, MAX_CONDITION, MEMORY_BUDGET_BYTES, _breakpoints,
                         _closed_form, _segment_integrals, batch_size, mean_square_by_mesh)
from gearmj.analytic.lti.outputs import output_mean_square
from gearmj.analytic.excitation.spectra import ErrorSpectrum, PiecewiseLinearSpectrum, PsdReading
from gearmj.analytic.description.files import load_train
from gearmj.analytic.lti.stack import COLUMN, TrainStack, parse_param, raw_after, stack_for
from gearmj.analytic.lti.assembly import mesh_spectra

__all__ = ["TrainSweepResult", "train_sweep", "stack_mean_square"]

def _gauss_rules() -> tuple[tuple[NDArray, NDArray], ...]:
    rules = []
    for order in (64, 32):
        x, w = np.polynomial.legendre.leggauss(order)
        x.setflags(write=False)
        w.setflags(write=False)
        rules.append((x, w))
    return tuple(rules)


#: Gauss-Legendre nodes and weights of orders 64 and 32 (read-only; computed once)
_GAUSS = _gauss_rules()


@dataclasses.dataclass(frozen=True, eq=False)
class TrainSweepResult:
    """Mean squares of every DOF and force along a sweep of one key of a train.

    Attributes
    ----------
    param : str
        Swept key, ``SECTION.WHICH.KEY``.
    values : ndarray, shape (N,)
        Its values (SI).
    dofs : tuple of str
        DOF names in the model's order.
    mean_square : ndarray, shape (N, ndof)
        Mean square of every DOF [m^2, rad^2].
    forces : tuple of str
        Force names (``F_bearing_<gear>``, then ``F_mesh_<i>``).
    force_mean_square : ndarray, shape (N, nforce)
        Mean square of every force [N^2].
    elapsed_s : float
        Wall time of the assembly and integration [s].
    n_recomputed : int
        Points x meshes that fell back to the one-system functions (a defective point, or
        quadrature that did not converge).
    n_quadrature : int
        Points x meshes whose closed form cancelled badly for some outputs, which were then
        integrated by Gauss quadrature of the pole-residue form.
    """

    param: str
    values: NDArray[np.float64]
    dofs: tuple[str, ...]
    mean_square: NDArray[np.float64]
    forces: tuple[str, ...]
    force_mean_square: NDArray[np.float64]
    elapsed_s: float
    n_recomputed: int = 0
    n_quadrature: int = 0

    @property
    def rms(self) -> NDArray[np.float64]:
        """RMS of every DOF, shape (N, ndof)."""
        return np.sqrt(self.mean_square)

    @property
    def force_rms(self) -> NDArray[np.float64]:
        """RMS of every force [N], shape (N, nforce)."""
        return np.sqrt(self.force_mean_square)


def _output_closed_form(pr: PoleResidue, st: TrainStack, sl: slice, mesh: int,
                        spectrum: PiecewiseLinearSpectrum,
                        budget_bytes: int) -> tuple[NDArray, NDArray]:
    """Batched closed-form mean square of the forces (the algebra of
    :mod:`gearmj.analytic.lti.outputs`, one system per row of the stack).

    Returns the mean squares (B, nforce), their round-off bounds, and the pole-residue
    coefficients ``(E, D, r)`` of every force for :func:`_gauss_outputs`."""
    lam, g = pr.poles, pr.residues                                    # (B, p), (B, n, p)
    Dx, Dv = st.Dx[sl], st.Dv[sl]
    r = Dx @ g + Dv @ (g * lam[:, None, :])                           # (B, o, p)
    D = np.real(np.einsum("bon,bn->bo", Dv, g.sum(axis=2))) + st.De[sl][:, :, mesh]
    E = st.Ded[sl][:, :, mesh]
    W = -1.0 / (lam[:, :, None] + np.conj(lam)[:, None, :])
    b = r * np.einsum("bol,bjl->boj", np.conj(r), W) + (D[..., None] - E[..., None]
                                                        * lam[:, None, :]) * r
    w, s = spectrum.omega_rad_s, spectrum.s_m2_per_rad_s
    lo, hi = w[:-1], w[1:]
    c1 = (s[1:] - s[:-1]) / (hi - lo)
    c0 = s[:-1] - c1 * lo
    I = _segment_integrals(-1j * lam, lo, hi, c0, c1, budget_bytes)  # (B, p)
    flat = float(np.sum(c0 * (hi - lo) + c1 * (hi ** 2 - lo ** 2) / 2))
    quad = float(np.sum(c0 * (hi ** 3 - lo ** 3) / 3 + c1 * (hi ** 4 - lo ** 4) / 4))
    const = D ** 2 - 2 * E * np.real(r.sum(axis=2))
    half = E ** 2 * quad + const * flat + 2 * np.real(np.einsum("bop,bp->bo", b, I))
    scale = (E ** 2 * quad + np.abs(const) * flat
             + 2 * np.einsum("bop,bp->bo", np.abs(b), np.abs(I)))
    with np.errstate(divide="ignore", invalid="ignore"):
        cancel = np.where(scale > 0, scale / np.abs(half), 0.0)
    zeta = -lam.real / np.abs(lam)
    bound = 16 * np.finfo(float).eps * (1.0 / zeta.min(axis=1)[:, None] + cancel)
    bound[pr.condition > MAX_CONDITION] = np.inf
    return 2.0 * half, bound, (E, D, r)


def _gauss_outputs(lam: NDArray, coef: tuple[NDArray, NDArray, NDArray],
                   spectrum: PiecewiseLinearSpectrum) -> tuple[NDArray, float]:
    """Mean square of the forces of one system by Gauss quadrature of ``|Y(i w)|^2 S``.

    ``Y(s) = E s + D + sum_j r_j / (s - lam_j)`` is evaluated point by point, where the
    closed form's sum of integrated terms cancels badly (a mesh force that vanishes at
    ``w = 0``); nodes as in :mod:`gearmj.analytic.lti.meansquare`.  Returns the values and the
    relative difference between 64- and 32-point rules.
    """
    E, D, r = coef
    lo, hi = spectrum.band_rad_s
    pts = _breakpoints(lam, lo, hi, spectrum.omega_rad_s)
    res = []
    for x, wts in _GAUSS:
        a, b = pts[:-1, None], pts[1:, None]
        nodes = (0.5 * (b - a) * x + 0.5 * (a + b)).ravel()
        weights = (0.5 * (b - a) * wts).ravel()
        iw = 1j * nodes[:, None]
        Y = E * iw + D + np.einsum("op,kp->ko", r, 1.0 / (iw - lam[None, :]))
        res.append(2.0 * np.einsum("k,ko->o", weights * spectrum.S(nodes), np.abs(Y) ** 2))
    scale = np.maximum(np.abs(res[0]), np.finfo(float).tiny)
    return res[0], float(np.max(np.abs(res[0] - res[1]) / scale))


def _check_values(param: str, key: str, vals: NDArray) -> None:
    if vals.ndim != 1 or vals.size == 0:
        raise InputError(f"sweep of {param!r} needs a non-empty 1-D array of values")
    if not np.all(np.isfinite(vals)):
        raise InputError(f"sweep of {param!r}: every value must be finite")
    if key == "teeth" and not np.all(vals == np.round(vals)):
        raise InputError(f"sweep of {param!r}: teeth must be whole numbers at every point "
                         "(use --num so that the step is whole)")


def train_sweep(path: str | Path, param: str, values: ArrayLike,
                default: ErrorSpectrum | None = None, *, assignments: Iterable[str] = (),
                reading: PsdReading = PsdReading.TWO_SIDED,
                budget_bytes: int = MEMORY_BUDGET_BYTES) -> TrainSweepResult:
    """Mean square of every DOF and force of a train for ``param`` taking each of ``values``.

    Parameters
    ----------
    path : str or Path
        Train description file (TOML, :mod:`gearmj.analytic.description.schema`).
    param : str
        Swept key ``SECTION.WHICH.KEY`` (the syntax of ``--set``), e.g.
        ``gear.g1.bearing_stiffness_n_m``.
    values : array_like, shape (N,)
        Its values (SI); the smallest and largest are validated like a file's value.
    default : ErrorSpectrum, optional
        Spectrum of the meshes that have none of their own (two-sided per rad/s).
    assignments : iterable of str
        ``--set`` overrides applied before the sweep.
    reading : PsdReading
        How a mesh's ``error_sd_m`` becomes a level (errata #10).
    budget_bytes : int
        Working memory of one batch [bytes].

    Raises
    ------
    InputError
        For a bad file, path, value or spectrum, or an undamped point.
    """
    assignments = tuple(assignments)
    train = load_train(path, assignments=assignments)
    section, which, key = parse_param(train, param)
    vals = np.asarray(values, float)
    _check_values(param, key, vals)
    ends = [load_train(path, assignments=(*assignments, f"{param}={float(v)!r}"))
            for v in (vals.min(), vals.max())]
    if COLUMN[(section, key)] == "gear_radius" and vals.min() != vals.max():
        r0, r1 = (next(g.base_radius_m for g in t.gears if g.name == which) for t in ends)
        if r0 == r1:  # e.g. teeth or module_m of a gear given by base_radius_m
            raise InputError(f"sweep of {param!r}: {which}'s base radius stays {r0:g} m over "
                             f"the sweep (the gear gives base_radius_m), so {key} does not "
                             "enter the model; sweep base_radius_m instead")
    ref = ends[1]  # spectra from the largest value (error_sd_m > 0 there)
    spectra = mesh_spectra(ref, default, reading=reading)
    start = time.perf_counter()
    column = COLUMN[(section, key)]
    sd_mesh, sd_ref = None, 1.0
    if column is None:
        sd_mesh, sd_ref = int(which), float(vals.max())
    raw = None
    if column == "gear_radius":
        raw = raw_after(path, assignments)
    n, nm = len(train.dofs), len(train.meshes)
    names = train.mesh_names
    n_seg = max((s.omega_rad_s.size - 1 if isinstance(s, PiecewiseLinearSpectrum) else 1)
                for s in spectra)
    step = batch_size(n_seg, n, budget_bytes=budget_bytes)
    ms = np.zeros((vals.size, n))
    fms = np.zeros((vals.size, len(train.gears) + nm))
    redone = 0
    n_quad = 0
    for s0 in range(0, vals.size, step):
        chunk = vals[s0:s0 + step]
        st = stack_for(train, section, which, key, column, chunk, raw)
        for m, spec in enumerate(spectra):
            scale = (chunk / sd_ref) ** 2 if m == sd_mesh else np.ones(chunk.size)
            share, fshare, stats = stack_mean_square(st, m, spec, spectra, names, budget_bytes)
            ms[s0:s0 + chunk.size] += scale[:, None] * share
            fms[s0:s0 + chunk.size] += scale[:, None] * fshare
            n_quad += stats[0]
            redone += stats[1]
    return TrainSweepResult(param, vals, train.dofs, ms, st.forces, fms,
                            time.perf_counter() - start, redone, n_quad)


def _one_by_one(st: TrainStack, i: int, m: int, names: tuple[str, ...],
                spectra: tuple[ErrorSpectrum, ...],
                quantity: Quantity) -> tuple[NDArray, NDArray]:
    """Mesh ``m``'s share of point ``i`` (DOFs, forces) through the one-system functions."""
    system = st.system(i, names)
    dofs = mean_square_by_mesh(system, spectra, quantity=quantity)[m].mean_square
    if not st.forces:
        return dofs, np.zeros(0)
    return dofs, output_mean_square(system, st.output_map(i), spectra).by_mesh[m]


def stack_mean_square(st: TrainStack, m: int, spec: ErrorSpectrum,
                      spectra: tuple[ErrorSpectrum, ...], names: tuple[str, ...],
                      budget_bytes: int = MEMORY_BUDGET_BYTES, *,
                      quantity: Quantity = Quantity.DISPLACEMENT
                      ) -> tuple[NDArray, NDArray, tuple[int, int]]:
    """Mean squares of every DOF and force of the stack caused by mesh ``m``'s error.

    Parameters
    ----------
    st : TrainStack
        The variants (any model: a train's :func:`stack_for`, the packaged pair's
        :func:`gearmj.analytic.lti.sweep.sweep`).
    m : int
        The mesh whose error drives.
    spec : ErrorSpectrum
        Its spectrum (two-sided per rad/s).
    spectra : tuple of ErrorSpectrum
        Every mesh's spectrum (for the one-system fallback).
    names : tuple of str
        The mesh names.
    budget_bytes : int
        Working memory of the closed form [bytes].
    quantity : Quantity
        DOF displacement or velocity; the forces (if the stack has any) need the
        displacement residues, so a velocity stack carries none.

    Returns
    -------
    tuple
        The DOF share (B, n), the force share (B, nforce) and the counts of points that
        used quadrature and the one-system functions.
    """
    if st.forces and quantity is not Quantity.DISPLACEMENT:
        raise InputError("force outputs are displacement-based: a velocity sweep lists the "
                         "DOFs only")
    B = st.M.shape[0]
    if not isinstance(spec, PiecewiseLinearSpectrum):
        parts = [_one_by_one(st, i, m, names, spectra, quantity) for i in range(B)]
        return np.array([p[0] for p in parts]), np.array([p[1] for p in parts]), (0, B)
    pr = pole_residue(st.M, st.C, st.K, st.J[:, m], st.k[:, m], st.c[:, m], quantity=quantity)
    part, bd = _closed_form(pr, spec, budget_bytes=budget_bytes)
    fpart, fbd, (E, D, r) = _output_closed_form(pr, st, slice(0, B), m, spec, budget_bytes)
    share, fshare = np.maximum(part, 0.0), np.maximum(fpart, 0.0)
    # a nearly defective or unresolvable point (infinite bound): the one-system path decides
    bad = ~np.isfinite(bd).all(axis=1) | ~np.isfinite(fbd).all(axis=1)
    flag = np.hstack([bd, fbd]) > MAX_BOUND
    flag[bad] = False
    if quantity is not Quantity.DISPLACEMENT:
        # the quadrature below measured 4e-9 off on a velocity FRF (its direct term) where
        # mean_square agreed with adaptive quadrature to 2e-13: such a point goes through
        # the one-system functions
        bad |= flag.any(axis=1)
        flag[:] = False
    # outputs whose closed form cancels: Gauss quadrature of the same pole-residue form
    pts = np.flatnonzero(flag.any(axis=1))
    if pts.size:
        n = share.shape[1]
        cols = flag[pts].any(axis=0)
        cd, cf = cols[:n], cols[n:]
        E_all = np.hstack([np.zeros((pts.size, int(cd.sum()))), E[pts][:, cf]])
        D_all = np.hstack([pr.direct[pts][:, cd], D[pts][:, cf]])
        r_all = np.concatenate([pr.residues[pts][:, cd], r[pts][:, cf]], axis=1)
        both = np.hstack([share, fshare])
        for row, i in enumerate(pts):
            # one system at a time: its temporaries stay in the CPU cache, which measured
            # faster than blocks of systems
            j = flag[i][cols]
            value, err = _gauss_outputs(pr.poles[i], (E_all[row][j], D_all[row][j],
                                                      r_all[row][j]), spec)
            if err > MAX_BOUND:
                bad[i] = True
            both[i, np.flatnonzero(cols)[j]] = value
        share, fshare = both[:, :n], both[:, n:]
    for i in np.flatnonzero(bad):
        share[i], fshare[i] = _one_by_one(st, i, m, names, spectra, quantity)
    return share, fshare, (int(pts.size), int(bad.sum()))
