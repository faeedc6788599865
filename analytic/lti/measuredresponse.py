"""The response of a linear model to measured transmission errors.

Angle records (:mod:`gearmj.analytic.excitation.measured`)
----------------------------------------------------------
A record names its gear (:class:`~gearmj.analytic.excitation.production.GearSpec`: its mesh and
its speed as a fraction of the driving gear's).  At driving speed ``Omega`` gear ``g`` turns
at ``r_g Omega`` and its shaft order ``k`` is the line ``k r_g Omega``.  Each record's angle
is taken as its gear's rotation from the assembled position at ``t = 0``, so lines of two
gears of one mesh at a common frequency add with their recorded phases.  Output ``o`` is
then, in the steady state, ``Re sum_n c_on exp(i w_n t)`` with ``c_on = sum_mesh
Y_o,mesh(w_n) A_n,mesh``, and its time-averaged mean square is exactly

    ms_lines = sum_n |c_on|^2 / 2.

Three figures are given for every output:

* ``lines``: the shaft orders (repeatable, the gear's own signature), exact;
* ``residual``: the part of the record that does not repeat every revolution, as a
  stationary random error of PSD ``S_theta(w / (r_g Omega)) / (r_g Omega)``; its expected
  mean square ``2 integral |Y|^2 S dw``, with a chi-square interval from the band estimates
  (Satterthwaite, :func:`~gearmj.analytic.excitation.measuredtime.mean_square_interval`'s rule);
* ``record``: the record itself, repeated every ``R`` revolutions, as lines at every DFT bin
  (the trigonometric interpolant of its samples): the exact periodic response to the
  signal a simulation interpolates from the same samples.

Time records: :mod:`gearmj.analytic.lti.measuredtime`.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.measured import OrderSpectrum
from gearmj.analytic.excitation.measuredtime import satterthwaite_interval
from gearmj.analytic.excitation.production import GearSpec
from gearmj.analytic.lti.measuredtime import hat_weights
from gearmj.analytic.lti.outputs import OutputMap, output_frequency_response
from gearmj.analytic.lti.system import LinearSystem

__all__ = ["LineSet", "record_lines", "AngleResponse", "angle_response", "gear_of", "gears_of"]


def gear_of(gears: Sequence[GearSpec], name: str) -> GearSpec:
    """The gear called ``name``.

    Raises
    ------
    InputError
        Naming the gears there are.
    """
    for g in gears:
        if g.name == name:
            return g
    raise InputError(f"record names gear {name!r}; the model's gears are "
                     f"{', '.join(g.name for g in gears)} (name the file after its gear)")


def gears_of(train: Train) -> tuple[GearSpec, ...]:
    """The gears of a train that can carry a record: teeth, mesh and speed ratio.

    The driving gear is the first mesh's driver (speed ratio 1); a mesh turns its driven
    gear at ``z_a / z_b`` of its driver, and a shaft turns both its ends at one speed.  A
    gear in two meshes (an idler) is left out: its record could not be told to one mesh.

    Raises
    ------
    InputError
        When a gear in a mesh has no ``teeth`` (its speed ratio is unknown).
    """
    teeth = {g.name: g.teeth for g in train.gears}
    for m in train.meshes:
        for name in m.gears:
            if teeth[name] is None:
                raise InputError(f"{train.source}: gear {name!r} has no teeth; measured records "
                                 "need every meshing gear's tooth number")
    links: dict[str, list[tuple[str, Fraction]]] = {}
    for m in train.meshes:
        a, b = m.gears
        links.setdefault(a, []).append((b, Fraction(teeth[a], teeth[b])))
        links.setdefault(b, []).append((a, Fraction(teeth[b], teeth[a])))
    for sh in train.shafts:
        a, b = sh.ends
        links.setdefault(a, []).append((b, Fraction(1)))
        links.setdefault(b, []).append((a, Fraction(1)))
    ratio = {train.meshes[0].gears[0]: Fraction(1)}
    todo = [train.meshes[0].gears[0]]
    while todo:
        here = todo.pop()
        for there, r in links.get(here, []):
            if there not in ratio:
                ratio[there] = ratio[here] * r
                todo.append(there)
    out = []
    for g in train.gears:
        meshes = [i for i, m in enumerate(train.meshes) if g.name in m.gears]
        if len(meshes) != 1 or g.name not in ratio:
            continue
        alpha = math.radians(g.pressure_angle_deg) if g.pressure_angle_deg is not None else math.nan
        out.append(GearSpec(train.label(g.name), int(g.teeth),
                            g.module_m if g.module_m is not None else math.nan,
                            alpha, ratio[g.name], meshes[0]))
    return tuple(out)


@dataclasses.dataclass(frozen=True, eq=False)
class LineSet:
    """Deterministic lines on every mesh.

    Attributes
    ----------
    denominator : int
        Line frequencies are ``units / denominator`` times the driving shaft frequency.
    units : ndarray of int, shape (nline,)
        Distinct line frequencies in those units, ascending.
    amplitude_m : ndarray of complex, shape (nline, nmesh)
        Line amplitudes [m]; ``e_mesh = Re sum_n A_n,mesh exp(i w_n t)``.
    """

    denominator: int
    units: NDArray[np.int64]
    amplitude_m: NDArray[np.complex128]

    def omega_rad_s(self, speed_rpm: float) -> NDArray[np.float64]:
        """Line frequencies [rad/s] at driving speed ``speed_rpm`` [rpm]."""
        return self.units * (_speed(speed_rpm) * 2 * math.pi / 60.0 / self.denominator)


def _speed(speed_rpm: float) -> float:
    s = float(speed_rpm)
    if not (math.isfinite(s) and s > 0):
        raise InputError(f"speed {speed_rpm!r} rpm must be > 0")
    return s


def record_lines(spectra: Sequence[OrderSpectrum], gears: Sequence[GearSpec], *, n_mesh: int,
                 every_bin: bool = False) -> LineSet:
    """The lines of every record on the common frequency grid.

    Parameters
    ----------
    spectra : sequence of OrderSpectrum
        One per record; each names its gear.
    gears : sequence of GearSpec
        The model's gears (mesh and speed ratio of each).
    n_mesh : int
        Meshes of the model.
    every_bin : bool
        False: the shaft orders only; True: every DFT bin (the record itself).

    Raises
    ------
    InputError
        For a record of an unknown gear, two records of one gear, or a mesh outside the model.
    """
    names = [s.gear for s in spectra]
    if len(set(names)) != len(names):
        raise InputError(f"two records for one gear ({', '.join(names)}): give one per gear")
    parts = []
    for s in spectra:
        g = gear_of(gears, s.gear)
        if not 0 <= g.mesh < n_mesh:
            raise InputError(f"gear {g.name!r} feeds mesh {g.mesh}; the model has {n_mesh}")
        step = Fraction(g.speed_ratio) / (s.revolutions if every_bin else 1)
        amp = s.bin_amplitude_m if every_bin else s.amplitude_m
        parts.append((step, amp, g.mesh))
    den = math.lcm(*(p[0].denominator for p in parts)) if parts else 1
    units = np.unique(np.concatenate([np.arange(1, p[1].size + 1, dtype=np.int64)
                                      * int(p[0] * den) for p in parts])) if parts else \
        np.zeros(0, np.int64)
    A = np.zeros((units.size, n_mesh), complex)
    for step, amp, mesh in parts:
        u = np.arange(1, amp.size + 1, dtype=np.int64) * int(step * den)
        A[np.searchsorted(units, u), mesh] += amp
    return LineSet(den, units, A)


def _line_mean_square(system: LinearSystem, outputs: OutputMap, lines: LineSet,
                      speed_rpm: float) -> tuple[NDArray, NDArray]:
    """Mean square of every output (nout,) and the output lines (nline, nout)."""
    w = lines.omega_rad_s(speed_rpm)
    c = np.zeros((w.size, len(outputs.names)), complex)
    for m in range(system.n_mesh):
        if np.any(lines.amplitude_m[:, m] != 0):
            c += output_frequency_response(system, outputs, w, mesh=m) * lines.amplitude_m[:, m, None]
    return 0.5 * np.sum(np.abs(c) ** 2, axis=0), c


@dataclasses.dataclass(frozen=True, eq=False)
class AngleResponse:
    """Every output's response to angle records at one speed.

    Attributes
    ----------
    names, units : tuple of str
        Outputs (DOFs first, then forces).
    speed_rpm : float
        Driving speed [rpm].
    gears : tuple of str
        The gears whose records drive the model.
    lines_mean_square : ndarray, shape (nout,)
        Exact mean square of the shaft-order lines [unit^2].
    residual_mean_square : ndarray, shape (nout,)
        Expected mean square of the residual as a random error [unit^2].
    residual_interval : ndarray, shape (2, nout)
        Its chi-square interval at ``level`` [unit^2] (equal to the estimate when no
        record has more than one revolution).
    record_mean_square : ndarray, shape (nout,)
        Exact periodic mean square of the records themselves [unit^2].
    level : float
    line_omega_rad_s : ndarray, shape (nline,)
        Shaft-order line frequencies [rad/s].
    line_response : ndarray of complex, shape (nline, nout)
        Each output's amplitude at each line [unit].
    mesh_lines : tuple of dict
        For each record, its mesh harmonics ``m z``: order, frequency [Hz], TE amplitude and
        phase [m, rad] and the SD of the amplitude estimate [m].
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    speed_rpm: float
    gears: tuple[str, ...]
    lines_mean_square: NDArray[np.float64]
    residual_mean_square: NDArray[np.float64]
    residual_interval: NDArray[np.float64]
    record_mean_square: NDArray[np.float64]
    level: float
    line_omega_rad_s: NDArray[np.float64]
    line_response: NDArray[np.complex128]
    mesh_lines: tuple[dict, ...] = ()

    @property
    def mean_square(self) -> NDArray[np.float64]:
        """Lines plus the expected residual [unit^2]."""
        return self.lines_mean_square + self.residual_mean_square

    def to_json(self) -> dict:
        """Every figure by output name."""
        def by(a):
            return dict(zip(self.names, map(float, a)))

        return {"error_kind": "angle", "speed_rpm": self.speed_rpm, "gears": list(self.gears),
                "outputs": list(self.names), "units": dict(zip(self.names, self.units)),
                "mean_square": by(self.mean_square), "rms": by(np.sqrt(self.mean_square)),
                "lines_mean_square": by(self.lines_mean_square),
                "residual_mean_square": by(self.residual_mean_square),
                "residual_interval": {n: [float(lo), float(hi)] for n, lo, hi in
                                      zip(self.names, *self.residual_interval)},
                "record_mean_square": by(self.record_mean_square), "level": self.level,
                "mesh_lines": list(self.mesh_lines)}


def angle_response(system: LinearSystem, outputs: OutputMap, spectra: Sequence[OrderSpectrum],
                   gears: Sequence[GearSpec], speed_rpm: float, *,
                   level: float = 0.95) -> AngleResponse:
    """Lines, residual and record mean squares of every output (module notes).

    Parameters
    ----------
    system : LinearSystem
    outputs : OutputMap
        What to report (e.g. the DOFs combined with the forces).
    spectra : sequence of OrderSpectrum
        One per record, each naming its gear.
    gears : sequence of GearSpec
        The model's gears.
    speed_rpm : float
        Driving speed [rpm].
    level : float
        Confidence level of the residual interval.

    Raises
    ------
    InputError
        For a bad speed or level, or a record that does not fit the model.
    """
    s = _speed(speed_rpm)
    if not 0 < level < 1:
        raise InputError(f"confidence level {level!r} must lie in (0, 1)")
    if not spectra:
        raise InputError("give at least one angle record")
    lines = record_lines(spectra, gears, n_mesh=system.n_mesh)
    lines_ms, c = _line_mean_square(system, outputs, lines, s)
    record_ms, _ = _line_mean_square(system, outputs,
                                     record_lines(spectra, gears, n_mesh=system.n_mesh,
                                                  every_bin=True), s)
    nout = len(outputs.names)
    res, var = np.zeros(nout), np.zeros(nout)
    for sp in spectra:
        g = gear_of(gears, sp.gear)
        shaft = float(g.speed_ratio) * s * 2 * math.pi / 60.0
        spec = sp.residual_spectrum(shaft)
        if spec is None:
            continue
        a = hat_weights(system, outputs, spec.omega_rad_s, mesh=g.mesh)
        part = a * spec.s_m2_per_rad_s[None, :]
        res += part.sum(axis=1)
        var += np.sum(part ** 2, axis=1) * 2.0 / sp.residual_dof
    lo, hi, _ = satterthwaite_interval(res, var, level=level)
    interval = np.vstack([lo, hi])
    for arr in (lines_ms, res, interval, record_ms, c):
        arr.setflags(write=False)
    mesh_lines = tuple(_mesh_lines(sp, gear_of(gears, sp.gear), s) for sp in spectra)
    return AngleResponse(tuple(outputs.names), tuple(outputs.units), s,
                         tuple(sp.gear for sp in spectra), lines_ms, res, interval, record_ms,
                         float(level), lines.omega_rad_s(s), c, mesh_lines)


def _mesh_lines(sp: OrderSpectrum, gear: GearSpec, speed_rpm: float) -> dict:
    """The mesh harmonics of one record, for display."""
    orders = sp.mesh_orders(gear.teeth)
    a = sp.amplitude_m[orders - 1]
    sd = sp.line_sd_m()[orders - 1]
    f = orders * float(gear.speed_ratio) * speed_rpm / 60.0
    return {"gear": sp.gear, "teeth": gear.teeth, "order": orders.tolist(),
            "frequency_hz": f.tolist(), "amplitude_m": np.abs(a).tolist(),
            "phase_rad": np.angle(a).tolist(), "sd_m": sd.tolist()}
