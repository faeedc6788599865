"""Quality inverse with a percentile: the loosest class whose P-th percentile meets a limit.

For each class the production model (:mod:`.production`) gives the exact distribution of
the per-gearbox RMS (:mod:`.population`) at the given speed.  The required class is the
largest class number (the cheapest gears) whose ``P``-th percentile of the RMS of ``dof`` is
at or below the limit; the exceedance probabilities ``P(RMS > limit)`` at that class and its
neighbours say how sharp the choice is.
"""

from __future__ import annotations

import dataclasses
import math


from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.iso1328 import CLASS_RANGE
from gearmj.analytic.population.distribution import population
from gearmj.analytic.excitation.production import GearSpec, ProductionAssumption, production_model
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem

__all__ = ["ClassPercentile", "PercentileClassResult", "required_class_by_percentile"]


@dataclasses.dataclass(frozen=True)
class ClassPercentile:
    """One class: the percentile RMS, the mean RMS and the exceedance of the limit."""

    quality_class: int
    percentile_rms: float
    mean_rms: float
    exceedance: float


@dataclasses.dataclass(frozen=True)
class PercentileClassResult:
    """Answer of :func:`required_class_by_percentile`.

    Attributes
    ----------
    dof : str
    limit : float
        RMS limit (SI).
    percentile : float
        Percent of gearboxes that must stay within the limit.
    speed_rpm : float
    required_class : int or None
        Loosest class meeting the limit at that percentile (None if no class does).
    rows : tuple of ClassPercentile
        Every class 1-11.
    assumption : str
    """

    dof: str
    limit: float
    percentile: float
    speed_rpm: float
    required_class: int | None
    rows: tuple[ClassPercentile, ...]
    assumption: str

    def exceedance(self) -> dict[int, float]:
        """``P(RMS > limit)`` at the required class and its neighbours (class -> probability)."""
        c = self.required_class if self.required_class is not None else CLASS_RANGE[0]
        keep = {c - 1, c, c + 1}
        return {r.quality_class: r.exceedance for r in self.rows if r.quality_class in keep}


def required_class_by_percentile(gears: tuple[GearSpec, ...], system: LinearSystem, *, dof: str,
                                 limit: float, percentile: float, speed_rpm: float,
                                 assumption: ProductionAssumption | None = None,
                                 outputs: OutputMap | None = None
                                 ) -> PercentileClassResult:
    """The loosest class whose ``percentile``-th RMS percentile of ``dof`` is <= ``limit``.

    The class tried is that of every gear without an ISO class of its own
    (``GearSpec.quality_class``); gears with one keep it.

    Parameters
    ----------
    gears : tuple of GearSpec
        The gears (e.g. :func:`~.production.pair_gears`).
    system : LinearSystem
        The linear model.
    dof : str
        Output name (one of ``system.dofs`` or of ``outputs.names``).
    limit : float
        RMS limit [unit of the output], > 0.
    percentile : float
        Strictly between 0 and 100.
    speed_rpm : float
        Driving speed [rpm], > 0.
    assumption : ProductionAssumption, optional
    outputs : OutputMap, optional
        Outputs beside the DOFs (bearing and mesh forces) that ``dof`` may name.

    Returns
    -------
    PercentileClassResult

    Raises
    ------
    InputError
        For an unknown output, a limit <= 0, a percentile outside (0, 100), a speed <= 0,
        or gears that all have their own class (nothing left to choose).
    """
    names = tuple(system.dofs) + (tuple(outputs.names) if outputs is not None else ())
    if dof not in names:
        raise InputError(f"unknown output {dof!r}; choose from {', '.join(names)}")
    if not any(g.takes_model_class for g in gears):
        raise InputError("every gear has its own iso_class or tolerances: the class search "
                         "has no gear to choose a class for")
    if not (isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 0):
        raise InputError(f"--limit {limit!r}: must be a positive RMS (SI)")
    if not (isinstance(percentile, (int, float)) and 0 < percentile < 100):
        raise InputError(f"--percentile {percentile!r}: must lie strictly between 0 and 100")
    if not (isinstance(speed_rpm, (int, float)) and math.isfinite(speed_rpm) and speed_rpm > 0):
        raise InputError(f"--speed-rpm {speed_rpm!r}: must be > 0 rpm")
    j = names.index(dof)
    rows = []
    text = ""
    for c in range(CLASS_RANGE[0], CLASS_RANGE[1] + 1):
        model = production_model(gears, c, assumption=assumption)
        st = population(model, system, [float(speed_rpm)], percentiles=(float(percentile),),
                        outputs=outputs)
        rows.append(ClassPercentile(c, float(st.percentiles[float(percentile)][0, j]),
                                    float(st.mean_rms[0, j]),
                                    float(st.exceedance(float(limit), dof=dof)[0])))
        text = model.assumption.describe()
    ok = [r.quality_class for r in rows if r.percentile_rms <= limit]
    return PercentileClassResult(dof, float(limit), float(percentile), float(speed_rpm),
                                 max(ok) if ok else None, tuple(rows), text)
