"""Measured records as a prediction: description + records + configuration -> frozen result.

:func:`measured_prediction` builds the MJCF model of the paper's pair or of a train
description, extracts its matrices and passes the records through
:func:`gearmj.analytic.lti.measuredresponse.angle_response` (angle records: lines, residual,
record) or :func:`gearmj.analytic.lti.measuredtime.time_response` (time records: Welch PSD
and intervals).  With a time-varying mesh stiffness (``--mesh-stiffness``, or a train mesh's
own ``stiffness_model``) angle records go through
:func:`gearmj.analytic.lptv.measuredlines.lptv_angle_response` instead, on any model: each
record on its own gear's mesh at that gear's speed, the meshes over their common period.
It is what ``gearmj analytic --error-file`` prints and what a report calls.
"""

from __future__ import annotations

import dataclasses
import math

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.measured import ErrorKind, order_spectrum

__all__ = ["MeasuredConfig", "measured_prediction", "measured_runup", "model_of"]


@dataclasses.dataclass(frozen=True)
class MeasuredConfig:
    """How records become a prediction.

    Parameters
    ----------
    kind : ErrorKind
        Angle records (one per gear) or time records (one per mesh).
    speed_rpm : float
        Driving speed [rpm] (angle records; a time record was taken at its own speed).
    welch_segment : int, optional
        Samples per Welch segment of a time record (default: the power of two nearest
        ``N / 8``).
    level : float
        Confidence level of the intervals.
    mesh_stiffness : str, optional
        ``rectangular`` or ``table:FILE`` (``--mesh-stiffness``, for every mesh without a
        stiffness model of its own): angle records through the time-varying mesh (LPTV);
        default (or ``constant``): the LTI method.
    rtol : float
        Relative accuracy of the LPTV harmonic truncation.

    Raises
    ------
    InputError
        For a speed <= 0, a level outside (0, 1), a Welch segment with angle records, or a
        mesh stiffness with time records.
    """

    kind: ErrorKind
    speed_rpm: float = 1800.0
    welch_segment: int | None = None
    level: float = 0.95
    mesh_stiffness: str | None = None
    rtol: float = 1e-4

    def __post_init__(self) -> None:
        if not isinstance(self.kind, ErrorKind):
            raise InputError(f"error kind {self.kind!r}: use {', '.join(k.value for k in ErrorKind)}")
        if not (math.isfinite(self.speed_rpm) and self.speed_rpm > 0):
            raise InputError(f"speed {self.speed_rpm!r} rpm must be > 0")
        if not 0 < self.level < 1:
            raise InputError(f"confidence level {self.level!r} must lie in (0, 1)")
        if self.welch_segment is not None and self.kind is not ErrorKind.TIME:
            raise InputError("a Welch segment applies to time records only")
        if self.varying and self.kind is not ErrorKind.ANGLE:
            raise InputError("a time-varying mesh stiffness takes angle records (lines at the "
                             "shaft orders); a time record's Welch PSD drives the LTI method")
        if not (math.isfinite(self.rtol) and 0 < self.rtol < 1):
            raise InputError(f"rtol {self.rtol!r} must lie in (0, 1)")

    @property
    def varying(self) -> bool:
        """Whether the mesh stiffness varies over the mesh cycle (the LPTV method)."""
        return self.mesh_stiffness not in (None, "constant")


def model_of(description):
    """``(system, outputs, gears)`` of the MJCF model of a pair (``GearParams``) or a train.

    ``outputs`` are the DOFs and then the bearing and mesh forces; ``gears`` the gears that
    can carry an angle record.
    """
    from gearmj.analytic.description.schema import as_train
    from gearmj.analytic.lti.assembly import force_outputs
    from gearmj.analytic.lti.measuredresponse import gears_of
    from gearmj.analytic.lti.outputs import combine, dof_outputs
    from gearmj.model.build import system_of

    system = system_of(description)
    gears = gears_of(as_train(description))
    return system, combine(dof_outputs(system), force_outputs(description, system)), gears


def _mesh_of(path, system) -> int:
    from pathlib import Path

    stem = Path(path).stem
    if stem in system.mesh_names:
        return system.mesh_names.index(stem)
    if system.n_mesh == 1:
        return 0
    raise InputError(f"time record {str(path)!r}: name it after its mesh "
                     f"({', '.join(system.mesh_names)})")


def measured_prediction(description, paths, config: MeasuredConfig):
    """Every output's response to measured records: a pure function of its inputs.

    Parameters
    ----------
    description : GearParams or Train
        The pair's parameters or a train description (its MJCF model is built and extracted).
    paths : sequence of path
        Angle records named after their gears (``gear1.csv``), or time records named after
        their meshes (any name for a one-mesh model).
    config : MeasuredConfig

    Returns
    -------
    AngleResponse, LptvAngleResponse or TimeResponse

    Raises
    ------
    InputError
        For a bad record, a record that fits no gear or mesh, or no record.
    """
    from gearmj.analytic.excitation.measured import read_angle_record
    from gearmj.analytic.excitation.measuredtime import read_time_record, welch_estimate
    from gearmj.analytic.lti.measuredresponse import angle_response
    from gearmj.analytic.lti.measuredtime import time_response

    if not paths:
        raise InputError("give at least one record (--error-file)")
    system, outputs, gears = model_of(description)
    varying = _varying(description, config)
    if config.kind is ErrorKind.ANGLE:
        spectra = [order_spectrum(read_angle_record(p)) for p in paths]
        if varying:
            return _through_lptv(description, spectra, gears, config)
        return angle_response(system, outputs, spectra, gears, config.speed_rpm,
                              level=config.level)
    estimates = [(_mesh_of(p, system), welch_estimate(read_time_record(p),
                                                      segment=config.welch_segment))
                 for p in paths]
    return time_response(system, outputs, estimates, level=config.level)


def measured_runup(description, paths, config: MeasuredConfig, speed_rpm) -> tuple:
    """:func:`measured_prediction` of angle records at every speed of ``speed_rpm`` [rpm].

    Returns
    -------
    tuple of AngleResponse or LptvAngleResponse
        One per speed.

    Raises
    ------
    InputError
        For time records (one speed each), or as :func:`measured_prediction`.
    """
    from gearmj.analytic.excitation.measured import read_angle_record
    from gearmj.analytic.lti.measuredresponse import angle_response

    if config.kind is not ErrorKind.ANGLE:
        raise InputError("a time record holds one speed; a run-up needs angle records (lines "
                         "at the shaft orders move with the speed)")
    if not paths:
        raise InputError("give at least one record (--error-file)")
    system, outputs, gears = model_of(description)
    spectra = [order_spectrum(read_angle_record(p)) for p in paths]
    varying = _varying(description, config)
    out = []
    for s in speed_rpm:
        cfg = dataclasses.replace(config, speed_rpm=float(s))
        out.append(_through_lptv(description, spectra, gears, cfg) if varying else
                   angle_response(system, outputs, spectra, gears, float(s), level=cfg.level))
    return tuple(out)


def _varying(description, config: MeasuredConfig) -> bool:
    """Whether some mesh's stiffness varies: ``--mesh-stiffness`` or a train mesh's own model.

    Raises
    ------
    InputError
        For time records on a train whose meshes carry a time-varying model of their own.
    """
    from gearmj.analytic.description.schema import as_train

    own = any(m.stiffness_model not in (None, "constant") for m in as_train(description).meshes)
    if own and config.kind is not ErrorKind.ANGLE:
        raise InputError("a mesh of the train has a time-varying stiffness model: it takes "
                         "angle records (lines at the shaft orders); a time record's Welch PSD "
                         "drives the LTI method")
    return config.varying or own


def _lptv_case(description, config: MeasuredConfig):
    """``(system, stiffness, f_base_hz, orders)`` of the time-varying mesh at the driving speed.

    Any model's train (the pair's is its one-mesh train,
    :func:`~gearmj.analytic.description.schema.as_train`) fills every mesh without a
    stiffness model of its own with ``--mesh-stiffness``
    (:meth:`~gearmj.analytic.description.operating.Drive.mesh_keys`), and its meshes share
    the common period of their rates per revolution of the driving gear (the first mesh's
    driver, speed ratio 1 of the records).
    """
    from gearmj.analytic.description.operating import common_period, drive_of
    from gearmj.analytic.description.schema import as_train
    from gearmj.analytic.lptv.geometrymesh import exact_contact_ratio
    from gearmj.analytic.lptv.meshstiffness import split_choice, stiffness_from_keys
    from gearmj.model.build import system_of

    train = as_train(description)
    drive = drive_of(train, exact_ratio=lambda i: exact_contact_ratio(train, i))
    kind, table = split_choice(config.mesh_stiffness)
    keys = drive.mesh_keys(model=kind, contact_ratio=None, table_file=table, phase_rad=None)
    for k in keys:
        if k.model == "geometry":
            raise InputError(f"{k.name}: the geometry stiffness depends on the static torque, "
                             "and measured records take no load; choose constant, rectangular "
                             "or table:FILE")
    stiffness = tuple(stiffness_from_keys(k) for k in keys)
    system = system_of(description, mesh_k=[s.mean_n_per_m for s in stiffness])
    g, orders = common_period(drive.mesh_rates(train.meshes[0].gears[0]))
    return system, stiffness, float(config.speed_rpm) / 60.0 * float(g), orders


def _through_lptv(description, spectra, gears, config: MeasuredConfig):
    """Angle records with the time-varying mesh stiffness of every mesh (LPTV method)."""
    from gearmj.analytic.lptv.measuredlines import lptv_angle_response

    system, stiffness, f_base_hz, orders = _lptv_case(description, config)
    return lptv_angle_response(system, stiffness, spectra, gears, config.speed_rpm,
                               f_mesh_hz=f_base_hz, orders=orders, rtol=config.rtol)
