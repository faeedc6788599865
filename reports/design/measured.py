"""Design-report section "Measured transmission error": the train's response to its records.

Angle records (one per gear, named after it) go through :func:`gearmj.sim.measured.measured_runup`
over the report's speed range: every output's RMS against speed, the shaft-order lines and the
residual apart, one figure and a table at each output's worst speed.  A time record holds one
speed: :func:`gearmj.sim.measured.measured_prediction` gives every output's mean square with
its interval.  Angle records go through the time-varying mesh (LPTV) where a mesh of the
train has a time-varying stiffness model of its own, and through the constant-mesh (LTI)
model otherwise (also when the report's ``--mesh-stiffness`` varies: the harmonic ladder of
the records' lines is not yet fast or convergent enough on a two-stage train, measured 6 min
and no convergence at 41 harmonics for three speeds); a time record always through the LTI
model.  The JSON's ``method`` and the text say which.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.measured import ErrorKind
from gearmj.analytic.lptv.measuredlines import LptvAngleResponse
from gearmj.sim.measured import MeasuredConfig, measured_prediction, measured_runup

from ..htmlbits import e, f, img, table
from ..plotbits import png

__all__ = ["MeasuredInputs", "MeasuredSection", "QUICK_SPEEDS", "measured_section",
           "measured_json", "measured_figure", "measured_html", "FIGURE"]

#: speeds of the measured run-up in quick mode (full mode uses the report's grid)
QUICK_SPEEDS = 16
#: file name of the section's figure
FIGURE = "design_measured.png"


@dataclasses.dataclass(frozen=True)
class MeasuredInputs:
    """The measured records the designer gives.

    Attributes
    ----------
    paths : tuple of str
        CSV records: angle records named after their gears, or time records named after
        their meshes.
    kind : ErrorKind
        What the files hold.
    """

    paths: tuple[str, ...]
    kind: ErrorKind


@dataclasses.dataclass(frozen=True)
class MeasuredSection:
    """Every output's response to the records.

    Attributes
    ----------
    kind : ErrorKind
    files : tuple of str
    names, units : tuple of str
        Outputs (DOFs, then bearing and mesh forces).
    speed_rpm : ndarray, shape (nspeed,)
        Input speeds [rpm] (angle records); empty for a time record.
    rms, lines_rms, residual_rms : ndarray, shape (nspeed, nout)
        Total, shaft-order-line and residual RMS [unit] (angle records; for a time record
        ``rms`` has one row and the other two are empty).
    interval_rms : ndarray, shape (nspeed, 2, nout)
        Angle: the residual's interval, time: the mean square's interval, as RMS [unit].
    level : float
        Confidence level of the intervals.
    method : str
        ``"lptv"`` (time-varying mesh) or ``"lti"`` (constant mesh).
    """

    kind: ErrorKind
    files: tuple[str, ...]
    names: tuple[str, ...]
    units: tuple[str, ...]
    speed_rpm: NDArray[np.float64]
    rms: NDArray[np.float64]
    lines_rms: NDArray[np.float64]
    residual_rms: NDArray[np.float64]
    interval_rms: NDArray[np.float64]
    level: float
    method: str

    @property
    def worst(self) -> NDArray[np.int64]:
        """Index of each output's largest total RMS in ``speed_rpm``."""
        return np.argmax(self.rms, axis=0)


def measured_section(train, measured: MeasuredInputs, speed_rpm: tuple[float, float], *,
                     speeds: int) -> MeasuredSection:
    """The section's numbers.

    Parameters
    ----------
    train : Train
    measured : MeasuredInputs
    speed_rpm : (float, float)
        The report's input speed range [rpm].
    speeds : int
        Number of evenly spaced speeds of the angle-record run-up.
    """
    files = tuple(str(p) for p in measured.paths)
    if measured.kind is ErrorKind.ANGLE:
        grid = np.linspace(float(speed_rpm[0]), float(speed_rpm[1]), speeds)
        res = measured_runup(train, files, MeasuredConfig(ErrorKind.ANGLE, float(grid[0])),
                             grid)
        lines = np.sqrt([r.lines_mean_square for r in res])
        resid = np.sqrt([r.residual_mean_square for r in res])
        total = np.sqrt([r.mean_square for r in res])
        iv = np.sqrt([r.residual_interval for r in res])
        method = "lptv" if isinstance(res[0], LptvAngleResponse) else "lti"
        return MeasuredSection(measured.kind, files, res[0].names, res[0].units, grid, total,
                               lines, resid, iv, res[0].level, method)
    res = measured_prediction(train, files, MeasuredConfig(ErrorKind.TIME))
    empty = np.empty((0, len(res.names)))
    return MeasuredSection(measured.kind, files, res.names, res.units, np.empty(0),
                           np.sqrt(res.mean_square)[None, :], empty, empty,
                           np.sqrt(res.interval)[None], res.level, "lti")


def measured_json(s: MeasuredSection) -> dict:
    """The section's numbers by output name (results.json key ``measured``)."""
    def by(a):
        return {n: a[:, j] for j, n in enumerate(s.names)}

    out = {"error_kind": s.kind.value, "files": list(s.files), "outputs": list(s.names),
           "units": dict(zip(s.names, s.units)), "method": s.method, "level": s.level,
           "rms": by(s.rms)}
    if s.kind is ErrorKind.ANGLE:
        w = s.worst
        out.update(speed_rpm=s.speed_rpm, lines_rms=by(s.lines_rms),
                   residual_rms=by(s.residual_rms),
                   residual_interval_rms={n: s.interval_rms[:, :, j]
                                          for j, n in enumerate(s.names)},
                   worst_speed_rpm={n: float(s.speed_rpm[w[j]]) for j, n in enumerate(s.names)})
    else:
        out.update(rms={n: float(s.rms[0, j]) for j, n in enumerate(s.names)},
                   interval_rms={n: [float(s.interval_rms[0, 0, j]),
                                     float(s.interval_rms[0, 1, j])]
                                 for j, n in enumerate(s.names)})
    return out


def measured_figure(s: MeasuredSection) -> bytes:
    """Angle records: total and lines RMS of every output against speed, each over its own
    maximum; time record: each output's interval over its estimate."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    if s.kind is ErrorKind.ANGLE:
        for j, n in enumerate(s.names):
            scale = float(np.max(s.rms[:, j])) or 1.0
            line, = ax.plot(s.speed_rpm, s.rms[:, j] / scale, label=n)
            ax.plot(s.speed_rpm, s.lines_rms[:, j] / scale, ":", color=line.get_color())
        ax.set_xlabel("input speed [rpm]")
        ax.set_ylabel("RMS / its maximum (solid: total, dotted: lines)")
        ax.set_title("response to the measured records")
        ax.legend(fontsize=6, ncol=3)
    else:
        lo, hi = s.interval_rms[0]
        scale = np.where(s.rms[0] > 0, s.rms[0], 1.0)
        x = np.arange(len(s.names))
        ax.bar(x, np.ones_like(scale))
        ax.errorbar(x, np.ones_like(scale), yerr=[1 - lo / scale, hi / scale - 1], fmt="none",
                    color="k")
        ax.set_xticks(x, s.names, rotation=60, fontsize=7)
        ax.set_ylabel(f"RMS interval / estimate ({s.level:.0%})")
        ax.set_title("response to the measured time record")
    ax.grid(True, alpha=0.3)
    return png(fig)


def measured_html(s: MeasuredSection, figs: dict, number: int) -> str:
    """The section's HTML."""
    files = ", ".join(e(p) for p in s.files)
    if s.kind is ErrorKind.ANGLE:
        w = s.worst
        rows = [[e(n), e(u), f(s.speed_rpm[w[j]], ".0f"), f(s.rms[w[j], j]),
                 f(s.lines_rms[w[j], j]), f(s.residual_rms[w[j], j]),
                 f"{f(s.interval_rms[w[j], 0, j])} - {f(s.interval_rms[w[j], 1, j])}"]
                for j, (n, u) in enumerate(zip(s.names, s.units))]
        head = ["output", "unit", "worst speed [rpm]", "RMS", "lines RMS", "residual RMS",
                f"residual {s.level:.0%} interval"]
        model = ("time-varying mesh (LPTV)" if s.method == "lptv" else
                 "constant-mesh model")
        text = (f"<p>Angle records {files} through the {model} at "
                f"{s.speed_rpm.size} input speeds from {s.speed_rpm[0]:g} to "
                f"{s.speed_rpm[-1]:g} rpm: the shaft-order lines exactly, the residual of "
                "the records as a random error. The table gives each output at its worst "
                "speed.</p>")
    else:
        rows = [[e(n), e(u), f(s.rms[0, j]),
                 f"{f(s.interval_rms[0, 0, j])} - {f(s.interval_rms[0, 1, j])}"]
                for j, (n, u) in enumerate(zip(s.names, s.units))]
        head = ["output", "unit", "RMS", f"{s.level:.0%} interval"]
        text = (f"<p>Time record {files} (one speed, the one it was taken at) through the "
                "constant-mesh model: its Welch PSD gives every output's RMS with its "
                "interval.</p>")
    return (f"<h2>{number}. Measured transmission error</h2>{text}"
            + img(figs, FIGURE, "measured transmission error") + table(head, rows))
