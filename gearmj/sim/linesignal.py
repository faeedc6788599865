"""A production gearbox (lines at the shaft orders) as an excitation of the Monte Carlo ensemble.

:class:`ProductionExcitation` stands where the ensemble expects an error spectrum: it has the
``band_rad_s`` the ensemble checks, and draws one gearbox from the rollout's own random
stream (:meth:`~gearmj.analytic.excitation.production.ProductionModel.draw`).  One draw gives
the line amplitudes of every mesh, so the gears of a train that share a shaft (and so share
lines) stay correlated as the exact law has them.

Each mesh's error is a sum of lines at the orders of its two gears; it repeats after its
*mesh period* (whole revolutions of both of its gears).  Its signal is periodic in that
period and evaluated by one inverse FFT over it (:class:`~gearmj.sim.signals.ErrorSignal`,
no frequency shift), so the lines sit exactly on the signal's grid.  The timestep divides
every mesh period (:meth:`ProductionExcitation.grid_period_s`).
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.production import ProductionModel

from gearmj.sim.signals import ErrorSignal, period_samples

__all__ = ["ProductionExcitation", "production_timestep_s"]


def production_timestep_s(period_s: float, max_timestep_s: float) -> float:
    """The largest timestep <= ``max_timestep_s`` [s] that fits an even number of times into
    ``period_s`` [s]."""
    n = math.ceil(period_s / max_timestep_s - 1e-9)
    n += n % 2
    return period_s / n


@dataclasses.dataclass(frozen=True, eq=False)
class ProductionExcitation:
    """Every rollout a different gearbox of ``model`` at driving speed ``speed_rpm``.

    Parameters
    ----------
    model : ProductionModel
        The random line model (any number of meshes).
    speed_rpm : float
        Driving speed [rpm].
    """

    model: ProductionModel
    speed_rpm: float

    def __post_init__(self) -> None:
        self.model.line_omega_rad_s(self.speed_rpm)   # checks the speed

    @property
    def n_mesh(self) -> int:
        """The meshes one draw feeds (the model's)."""
        return self.model.n_mesh

    @property
    def band_rad_s(self) -> tuple[float, float]:
        """Lowest and highest line frequency [rad/s]."""
        w = self.model.line_omega_rad_s(self.speed_rpm)
        return float(w.min()), float(w.max())

    @property
    def common_period_s(self) -> float:
        """Whole revolutions of every gear [s]."""
        return self.model.period_s(self.speed_rpm)

    def mesh_lines(self, mesh: int) -> np.ndarray:
        """Which lines of the model reach mesh ``mesh`` (bool, one per line)."""
        on = np.zeros(self.model.line_units.size, bool)
        for b in self.model.blocks:
            on[b.line_index[np.any(b.coef[:, mesh, :] != 0, axis=-1)]] = True
        return on

    def _mesh_revolutions(self, mesh: int) -> Fraction:
        """Input-shaft revolutions of one mesh period (exact)."""
        m = self.model
        units = m.line_units[self.mesh_lines(mesh)]
        if units.size == 0:
            units = m.line_units
        return Fraction(m.denominator, math.gcd(*(int(u) for u in units)))

    def mesh_period_s(self, mesh: int) -> float:
        """Period of mesh ``mesh``'s error: whole revolutions of both of its gears [s]."""
        return float(self._mesh_revolutions(mesh)) * 60.0 / self.speed_rpm

    def grid_period_s(self) -> float:
        """The longest time that divides every mesh period [s]; a timestep that divides it
        fits every mesh's signal."""
        revs = [self._mesh_revolutions(m) for m in range(self.model.n_mesh)]
        num = math.gcd(*(r.numerator for r in revs))
        den = math.lcm(*(r.denominator for r in revs))
        return num / den * 60.0 / self.speed_rpm

    def _signal(self, amp: np.ndarray, w: np.ndarray, *, timestep_s: float, period_s: float,
                offset: float) -> ErrorSignal:
        n = period_samples(timestep_s, period_s)
        if abs(n * timestep_s - period_s) > 1e-9 * period_s:
            raise InputError(f"signal period {period_s:.9g} s must be a whole number of "
                             f"timesteps ({timestep_s:.9g} s)")
        if w.max() >= np.pi / timestep_s:
            raise InputError(f"a line at {w.max() / 2 / np.pi:g} Hz exceeds the Nyquist "
                             f"frequency {0.5 / timestep_s:g} Hz of the timestep")
        dw = 2 * np.pi / (n * timestep_s)
        k = np.rint(w / dw).astype(np.int64)
        base = amp * np.exp(1j * k * dw * offset * timestep_s)
        spec = np.zeros(n, complex)
        np.add.at(spec, k % n, base)
        spec_dot = np.zeros(n, complex)
        np.add.at(spec_dot, k % n, 1j * (k * dw) * base)
        return ErrorSignal(timestep_s, offset, 0.0, dw, np.fft.ifft(spec) * n,
                           np.fft.ifft(spec_dot) * n, k * dw, amp)

    def error_signal(self, *, timestep_s: float, period_s: float, rng: np.random.Generator,
                     offset: float = 0.5) -> ErrorSignal:
        """Draw one gearbox of a one-mesh model and return its TE as a periodic signal.

        Raises
        ------
        InputError
            For a model with several meshes (use :meth:`mesh_error_signals`), when
            ``period_s`` is not a whole number of common periods and of timesteps, or a
            line lies above the Nyquist frequency of the timestep.
        """
        if self.model.n_mesh != 1:
            raise InputError(f"one error signal for {self.model.n_mesh} meshes: use "
                             "mesh_error_signals")
        tp = self.common_period_s
        reps = period_s / tp
        if abs(reps - round(reps)) > 1e-9:
            raise InputError(f"signal period {period_s:.9g} s must be a whole number of "
                             f"timesteps and of the common period {tp:.9g} s")
        w = self.model.line_omega_rad_s(self.speed_rpm)
        amp = self.model.draw(rng)[:, 0]
        return self._signal(amp, w, timestep_s=timestep_s, period_s=period_s, offset=offset)

    def mesh_error_signals(self, *, timestep_s: float, rng: np.random.Generator,
                           offset: float = 0.5) -> tuple[ErrorSignal, ...]:
        """Draw one gearbox and return every mesh's TE, each periodic in its mesh period.

        With one mesh this is :meth:`error_signal` over the common period, number for
        number (the same draw from the same stream).

        Raises
        ------
        InputError
            When the timestep does not divide a mesh period, or a line lies above its
            Nyquist frequency.
        """
        w = self.model.line_omega_rad_s(self.speed_rpm)
        amp = self.model.draw(rng)
        out = []
        for m in range(self.model.n_mesh):
            on = self.mesh_lines(m)
            out.append(self._signal(amp[on, m], w[on], timestep_s=timestep_s,
                                    period_s=self.mesh_period_s(m), offset=offset))
        return tuple(out)
