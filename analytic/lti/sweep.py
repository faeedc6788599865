"""Vectorised parameter sweeps of the packaged pair: RMS of every DOF and force over one parameter.

The points are assembled as stacks of the pair's one-mesh train
(:func:`gearmj.analytic.description.schema.as_train`) by the stack assembly of every train
(:func:`gearmj.analytic.lti.stack.train_stack`, with the swept parameter as one of its
columns), which gives Eq. 11 and the pair's force outputs (``F_bearing_1``, ``F_bearing_2``,
``F_mesh``) under their names, and integrated by the train sweep's kernel
(:func:`gearmj.analytic.lti.stacksweep.stack_mean_square`: the closed form a stack at once,
Gauss quadrature of the same pole-residue form for outputs whose closed form cancels badly,
the one-system functions for nearly defective points).  Stacks are sized by
:func:`gearmj.analytic.lti.meansquare.batch_size`, so memory stays near a fixed budget (64 MiB)
for any number of points and any length of PSD table.
"""

from __future__ import annotations

import dataclasses
import enum
import time

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.frf import Quantity
from gearmj.analytic.lti.meansquare import batch_size
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import ErrorSpectrum, PiecewiseLinearSpectrum
from gearmj.analytic.description.schema import as_train
from gearmj.analytic.lti.stack import TrainStack, column_stack
from gearmj.analytic.lti.stacksweep import stack_mean_square
from gearmj.analytic.lti.system import DOFS

__all__ = ["Spacing", "SweepResult", "sweep", "sweep_values"]

_NON_SWEEPABLE = ("N1", "N2", "module", "pressure_angle_deg", "face_width", "backlash")


class Spacing(enum.Enum):
    """Spacing of sweep values."""

    LINEAR = "linear"
    LOG = "log"


@dataclasses.dataclass(frozen=True, eq=False)
class SweepResult:
    """RMS of every DOF and force along a one-parameter sweep.

    Attributes
    ----------
    param : str
        Swept parameter name.
    values : ndarray, shape (N,)
        Parameter values (SI).
    dofs : tuple of str
        DOF names.
    mean_square : ndarray, shape (N, ndof)
        Mean squares (SI^2).
    elapsed_s : float
        Wall time of the computation itself [s].
    forces : tuple of str
        Force names (``F_bearing_1``, ``F_bearing_2``, ``F_mesh``; none for a velocity
        sweep).
    force_mean_square : ndarray, shape (N, nforce)
        Mean square of every force [N^2].
    n_quadrature, n_recomputed : int
        Points whose closed form cancelled for some outputs (integrated by quadrature), and
        points recomputed through the one-system functions.
    """

    param: str
    values: NDArray[np.float64]
    dofs: tuple[str, ...]
    mean_square: NDArray[np.float64]
    elapsed_s: float
    forces: tuple[str, ...] = ()
    force_mean_square: NDArray[np.float64] = dataclasses.field(
        default_factory=lambda: np.zeros((0, 0)))
    n_quadrature: int = 0
    n_recomputed: int = 0

    @property
    def force_rms(self) -> NDArray[np.float64]:
        """RMS of every force [N], shape (N, nforce)."""
        return np.sqrt(self.force_mean_square)

    @property
    def rms(self) -> NDArray[np.float64]:
        """RMS, shape (N, ndof)."""
        return np.sqrt(self.mean_square)

    def rms_of(self, dof: str) -> NDArray[np.float64]:
        """RMS of one DOF along the sweep."""
        return self.rms[:, self.dofs.index(dof)]


def sweep_values(start: float, stop: float, num: int, *,
                 spacing: Spacing = Spacing.LINEAR) -> NDArray[np.float64]:
    """Sweep values, checked: ``num >= 1``; log spacing needs positive ends."""
    if (isinstance(num, bool) or not isinstance(num, (int, float, np.integer, np.floating))
            or not np.isfinite(num) or int(num) != num or num < 1):
        raise InputError(f"--num {num!r}: must be a whole number >= 1")
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise InputError("sweep ends must be finite")
    if spacing is Spacing.LOG:
        if start <= 0 or stop <= 0:
            raise InputError(f"log sweep needs positive ends (got {start:g}, {stop:g})")
        return np.geomspace(start, stop, int(num))
    return np.linspace(start, stop, int(num))


def sweep(base: GearParams, param: str, values: NDArray, spectrum: ErrorSpectrum, *,
          quantity: Quantity = Quantity.DISPLACEMENT) -> SweepResult:
    """RMS of every DOF and force for ``param`` taking each of ``values`` (other parameters
    from ``base``).

    Parameters
    ----------
    base : GearParams
        Parameters held fixed (SI).
    param : str
        Name of a :class:`GearParams` field that enters the dynamics.
    values : array_like, shape (N,)
        Values of ``param`` (SI); each is validated like a single parameter set.
    spectrum : ErrorSpectrum
        Error PSD (two-sided per rad/s inside).
    quantity : Quantity
        DOF displacement (with the forces) or velocity (the DOFs only).

    Raises
    ------
    InputError
        For an unknown or non-sweepable parameter, bad values, or an undamped point.
    """
    if param not in GearParams.names():
        raise InputError(f"unknown parameter {param!r}; valid names: {', '.join(GearParams.names())}")
    if param in _NON_SWEEPABLE:
        raise InputError(f"{param!r} does not enter the linear model; sweep one of "
                         + ", ".join(n for n in GearParams.names() if n not in _NON_SWEEPABLE))
    vals = np.asarray(values, float)
    if vals.ndim != 1 or vals.size == 0:
        raise InputError(f"sweep of {param!r} needs a non-empty 1-D array of values")
    if not np.all(np.isfinite(vals)):
        raise InputError(f"sweep of {param!r}: every value must be finite")
    for v in (vals.min(), vals.max()):
        base.replace(**{param: float(v)})  # validation of the range ends
    start = time.perf_counter()
    n_seg = spectrum.omega_rad_s.size - 1 if isinstance(spectrum, PiecewiseLinearSpectrum) else 1
    step = batch_size(n_seg, len(DOFS))
    with_forces = quantity is Quantity.DISPLACEMENT
    forces = FORCES if with_forces else ()
    ms = np.zeros((vals.size, len(DOFS)))
    fms = np.zeros((vals.size, len(forces)))
    n_quad = n_redo = 0
    for s in range(0, vals.size, step):
        # one batch of systems at a time: memory stays within the closed form's budget
        chunk = vals[s:s + step]
        st = _pair_stack(base, param, chunk, with_forces)
        share, fshare, (q, r) = stack_mean_square(st, 0, spectrum, (spectrum,), MESH_NAMES,
                                                  quantity=quantity)
        ms[s:s + chunk.size] = share
        fms[s:s + chunk.size] = fshare
        n_quad += q
        n_redo += r
    return SweepResult(param, vals, DOFS, ms, time.perf_counter() - start, forces, fms,
                       n_quad, n_redo)


#: the packaged pair's force outputs (:func:`gearmj.analytic.lti.assembly.force_outputs`)
FORCES = ("F_bearing_1", "F_bearing_2", "F_mesh")
#: the packaged pair's mesh
MESH_NAMES = ("mesh",)
#: each swept parameter as a column of its one-mesh train's stack: ``(column, element)``
_COLUMNS = {"m1": ("gear_mass", 0), "m2": ("gear_mass", 1), "I1": ("gear_inertia", 0),
            "I2": ("gear_inertia", 1), "R_b1": ("gear_radius", 0), "R_b2": ("gear_radius", 1),
            "k_y1": ("bearing_k", 0), "k_y2": ("bearing_k", 1), "c_y1": ("bearing_c", 0),
            "c_y2": ("bearing_c", 1), "I_m": ("inertia", 0), "I_b": ("inertia", 1),
            "k_p": ("shaft_k", 0), "k_g": ("shaft_k", 1), "c_p": ("shaft_c", 0),
            "c_g": ("shaft_c", 1), "k_t": ("mesh_k", 0), "c_t": ("mesh_c", 0)}


def _pair_stack(base: GearParams, param: str, chunk: NDArray, with_forces: bool) -> TrainStack:
    """The stack of the pair's one-mesh train (:func:`~gearmj.analytic.description.schema.
    as_train`) with ``param`` at each value of ``chunk``: the assembly of every train
    (:func:`~gearmj.analytic.lti.stack.column_stack`), Eq. 11's names, the forces
    ``F_bearing_1``, ``F_bearing_2``, ``F_mesh`` (none for a velocity sweep)."""
    st = column_stack(as_train(base), *_COLUMNS[param], chunk)
    if with_forces:
        return st
    return dataclasses.replace(st, Dx=st.Dx[:, :0], Dv=st.Dv[:, :0], De=st.De[:, :0],
                               Ded=st.Ded[:, :0], forces=())
