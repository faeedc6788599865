"""ISO 1328 quality class: how a class becomes an error SD, and the class a limit needs.

The response is linear in the error, so every mean square scales exactly with the error
variance: ``rms(sigma) = sigma * rms(1 m)``.  One closed-form evaluation per case therefore
answers every class at once (the table of every model, the packaged pair included, is
:func:`gearmj.analytic.quality.permesh.quality_table`), and the inverse question (the loosest
class that meets a limit, :func:`required_class`) is exact, not a search over simulations.

How a class becomes an error standard deviation is an *assumption*, and the result says which
one was used (:class:`Mapping`):

* ``paper``: the paper's two values, class 7 -> 1 um and class 9 -> 2.5 um, and no others.
  Their ratio is 2.5 over two classes, **not** the ISO step: every ISO tolerance grows by
  ``sqrt(2)`` per class, i.e. 2x over two classes.
* ``iso-step``: an anchor class and SD (default class 7 -> 1 um, the paper's class-7 value),
  scaled by ``sqrt(2)`` per class, as every ISO 1328 tolerance is.
* ``fraction``: ``SD = tolerance / k`` for a chosen ISO tolerance of the driving gear
  (default the total profile tolerance ``F_alpha``) and ``k`` (default 6: the tolerance spans
  +-3 SD).
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.iso1328 import CLASS_RANGE, Tolerance, reference_diameter_m, tolerance_m
from gearmj.analytic.description.params import GearParams

__all__ = ["Mapping", "ClassMapping", "QualityRow", "QualityResult", "required_class"]

PAPER_CLASSES = {7: 1.0e-6, 9: 2.5e-6}


class Mapping(enum.Enum):
    """Assumption that turns a quality class into an error SD."""

    PAPER = "paper"
    ISO_STEP = "iso-step"
    FRACTION = "fraction"


@dataclasses.dataclass(frozen=True)
class ClassMapping:
    """A class-to-SD mapping with its settings.

    Parameters
    ----------
    kind : Mapping
        Which assumption.
    anchor_class : int
        ``iso-step``: the class whose SD is ``anchor_sd_m``.
    anchor_sd_m : float
        ``iso-step``: SD of the anchor class [m].
    tolerance : Tolerance
        ``fraction``: which ISO tolerance of the driving gear.
    k : float
        ``fraction``: SD = tolerance / k.
    """

    kind: Mapping = Mapping.ISO_STEP
    anchor_class: int = 7
    anchor_sd_m: float = 1.0e-6
    tolerance: Tolerance = Tolerance.TOTAL_PROFILE
    k: float = 6.0

    def __post_init__(self) -> None:
        _check_class(self.anchor_class)
        if not (math.isfinite(self.anchor_sd_m) and self.anchor_sd_m > 0):
            raise InputError(f"anchor SD {self.anchor_sd_m!r} m must be > 0")
        if not (math.isfinite(self.k) and self.k > 0):
            raise InputError(f"fraction k {self.k!r} must be > 0")

    def classes(self) -> tuple[int, ...]:
        """Classes this mapping defines."""
        if self.kind is Mapping.PAPER:
            return tuple(sorted(PAPER_CLASSES))
        return tuple(range(CLASS_RANGE[0], CLASS_RANGE[1] + 1))

    def sd_m(self, quality_class: int, params: GearParams) -> float:
        """Error SD [m] of ``quality_class`` for the pair of ``params`` (driver ``N1``,
        ``module``)."""
        return self.sd_for_driver(quality_class, teeth=params.N1, module_m=params.module)

    def sd_for_driver(self, quality_class: int, *, teeth: int | None,
                      module_m: float | None) -> float:
        """Error SD [m] of ``quality_class`` on a mesh whose driving gear has ``teeth`` and
        ``module_m`` [m] (used by ``fraction`` only; ``None`` where unknown).

        Raises
        ------
        InputError
            For a class the mapping does not define, or ``fraction`` without the driver's
            teeth and module.
        """
        _check_class(quality_class)
        if self.kind is Mapping.PAPER:
            if quality_class not in PAPER_CLASSES:
                raise InputError(f"the paper mapping defines classes 7 and 9 only, not "
                                 f"{quality_class}")
            return PAPER_CLASSES[quality_class]
        if self.kind is Mapping.ISO_STEP:
            return self.anchor_sd_m * math.sqrt(2.0) ** (quality_class - self.anchor_class)
        if teeth is None or module_m is None:
            raise InputError("--mapping fraction needs the driving gear's teeth and module")
        d = reference_diameter_m(int(teeth), module_m)
        return tolerance_m(self.tolerance, quality_class, reference_diameter_m=d,
                           module_m=module_m) / self.k

    def describe(self) -> str:
        """One-line statement of the assumption."""
        if self.kind is Mapping.PAPER:
            return "paper: class 7 -> 1 um, class 9 -> 2.5 um (ratio 2.5, not the ISO 2x)"
        if self.kind is Mapping.ISO_STEP:
            return (f"iso-step: class {self.anchor_class} -> {self.anchor_sd_m * 1e6:g} um, "
                    "x sqrt(2) per class")
        return f"fraction: SD = {self.tolerance.value} of the driving gear / {self.k:g}"


def _check_class(c: int) -> None:
    if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or not (
            CLASS_RANGE[0] <= c <= CLASS_RANGE[1]):
        raise InputError(f"quality class {c!r} is not allowed; use a whole number "
                         f"{CLASS_RANGE[0]} to {CLASS_RANGE[1]}")


@dataclasses.dataclass(frozen=True)
class QualityRow:
    """One class: its error SD [m] and the RMS of every DOF (SI)."""

    quality_class: int
    error_sd_m: float
    rms: dict[str, float]


@dataclasses.dataclass(frozen=True, eq=False)
class QualityResult:
    """Vibration against quality class, and the answer to a limit if one was asked.

    Attributes
    ----------
    rows : tuple of QualityRow
        Every class the mapping defines.
    mapping : ClassMapping
        The assumption used.
    band_hz : tuple of float
        Error band [Hz].
    rms_per_m : dict of str to float
        RMS of each DOF per metre of error SD (the linear factor).
    dof, limit : str or None, float or None
        The limit question, if asked.
    required_class : int or None
        Loosest class whose RMS of ``dof`` is <= ``limit`` (None if none is).
    margin : float or None
        ``limit / rms_at_required - 1`` (fractional headroom).
    rms_at_required : float or None
        RMS of ``dof`` at the required class.
    """

    rows: tuple[QualityRow, ...]
    mapping: ClassMapping
    band_hz: tuple[float, float]
    rms_per_m: dict[str, float]
    dof: str | None = None
    limit: float | None = None
    required_class: int | None = None
    margin: float | None = None
    rms_at_required: float | None = None

    def row(self, quality_class: int) -> QualityRow:
        """The row of one class."""
        _check_class(quality_class)
        for r in self.rows:
            if r.quality_class == quality_class:
                return r
        raise InputError(f"class {quality_class} is not defined by {self.mapping.kind.value}")


def required_class(table: QualityResult, *, dof: str, limit: float) -> QualityResult:
    """Answer "which class do I need": the loosest class with RMS of ``dof`` <= ``limit``."""
    if dof not in table.rms_per_m:
        raise InputError(f"unknown DOF {dof!r}; choose from {', '.join(table.rms_per_m)}")
    if not (math.isfinite(limit) and limit > 0):
        raise InputError(f"--limit {limit!r}: must be a positive RMS (SI)")
    ok = [r for r in table.rows if r.rms[dof] <= limit]
    best = max(ok, key=lambda r: r.quality_class) if ok else None
    return dataclasses.replace(
        table, dof=dof, limit=float(limit),
        required_class=None if best is None else best.quality_class,
        rms_at_required=None if best is None else best.rms[dof],
        margin=None if best is None or best.rms[dof] == 0 else limit / best.rms[dof] - 1.0)
