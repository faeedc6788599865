"""ISO 1328 quality class against vibration of any model: the class applies to every mesh.

A class gives every mesh of the model (the packaged pair's one mesh, or every mesh of a train)
a band-limited white error whose SD follows from the class mapping
(:class:`gearmj.analytic.quality.stationary.ClassMapping`), independent from mesh to mesh.
The response is linear in each mesh's error, so every mean square is

    E[y^2](class) = sum_m sd_m(class)^2 * E[y^2 | mesh m alone, sd 1 m],

one closed-form evaluation per mesh answers every class, and the loosest class that meets a
limit is exact (:func:`gearmj.analytic.quality.stationary.required_class`).  Where every
mesh has the same SD the RMS is ``sd * sqrt(sum_m E[y^2 | mesh m, sd 1 m])``.

Which mappings are honest for a train:

* ``iso-step`` and ``paper`` need no geometry: every mesh gets the same SD;
* ``fraction`` needs the driving gear of each mesh: its teeth and its module (the pair's
  ``N1`` and ``module``; a train's gear).  A gear given
  by ``module_m``, ``pressure_angle_deg`` and ``teeth`` has both; a gear given by
  ``base_radius_m`` has no module (turning a base radius into a module needs a pressure
  angle the file does not give), so the mapping is refused for it with a one-line message.

The description's own error keys (``error_sd_m``, ``error_psd_file``) describe one error,
while a class sets every mesh's error: a mesh that carries its own error is refused rather
than silently overridden.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.meansquare import mean_square_by_mesh
from gearmj.analytic.lti.outputs import OutputMap, output_mean_square
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.quality.stationary import ClassMapping, Mapping, QualityResult, QualityRow
from gearmj.analytic.excitation.spectra import ErrorSpectrum, PsdReading, band_limited_white
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.description.schema import Train, as_train

__all__ = ["Driver", "MeshQualityResult", "quality_table", "drivers_of", "pair_drivers",
           "mesh_class_sd_m", "equivalent_class"]


@dataclasses.dataclass(frozen=True)
class Driver:
    """The driving gear of one mesh, as the ``fraction`` mapping needs it.

    Attributes
    ----------
    mesh : str
        The mesh's name.
    teeth : int or None
        The driving gear's teeth (``None`` where the description does not give them).
    module_m : float or None
        Its normal module [m] (``None`` where not given).
    """

    mesh: str
    teeth: int | None
    module_m: float | None


@dataclasses.dataclass(frozen=True, eq=False)
class MeshQualityResult:
    """Vibration of every DOF and force of a model against quality class.

    Attributes
    ----------
    table : QualityResult
        Rows of every class; ``rms`` holds every DOF and force.  ``error_sd_m`` of a row is
        the SD shared by all meshes, or NaN when the meshes' SDs differ (``fraction``).
        ``rms_per_m`` is the RMS with a 1 m SD on every mesh.
    mesh_names : tuple of str
        The meshes.
    error_sd_by_mesh : tuple of dict
        For each row, ``{mesh name: SD [m]}``.
    """

    table: QualityResult
    mesh_names: tuple[str, ...]
    error_sd_by_mesh: tuple[dict[str, float], ...]

    def error_sd_of(self, quality_class: int) -> dict[str, float]:
        """``{mesh: SD [m]}`` of one class."""
        for row, sds in zip(self.table.rows, self.error_sd_by_mesh):
            if row.quality_class == quality_class:
                return sds
        self.table.row(quality_class)  # raises: the class is not defined
        raise AssertionError("unreachable")


def pair_drivers(params: GearParams, mesh_names: tuple[str, ...] = ("mesh",)) -> tuple[Driver, ...]:
    """The packaged pair's one driver: gear 1 (``N1`` teeth, ``module``)."""
    return tuple(Driver(m, int(params.N1), float(params.module)) for m in mesh_names)


def drivers_of(description: Train | GearParams, mapping: ClassMapping) -> tuple[Driver, ...]:
    """The driving gear of every mesh of a train, checked for ``mapping`` (the packaged
    pair's is its one-mesh train, :func:`~gearmj.analytic.description.schema.as_train`:
    gear 1, ``N1`` teeth of ``module``).

    Raises
    ------
    InputError
        For a mesh that carries its own error (a class sets every mesh's error), or
        ``fraction`` with a driver that has no teeth or module.
    """
    train = as_train(description)
    for mesh in train.meshes:
        if mesh.has_error:
            raise InputError(f"{train.source}: [mesh.{mesh.name[5:]}] has its own error; a "
                             "quality class sets every mesh's error: remove error_sd_m / "
                             "error_psd_file for quality")
    out = []
    for mesh in train.meshes:
        g = train.gear(mesh.gears[0])
        if mapping.kind is Mapping.FRACTION and (g.teeth is None or g.module_m is None):
            missing = " and ".join(k for k, v in (("teeth", g.teeth), ("module_m", g.module_m))
                                   if v is None)
            raise InputError(f"{train.source}: [mesh.{mesh.name[5:]}] driver {g.name!r} has no "
                             f"{missing}: --mapping fraction needs the driving gear's teeth "
                             "and module (give module_m, pressure_angle_deg and teeth), or "
                             "use --mapping iso-step")
        out.append(Driver(mesh.name, None if g.teeth is None else int(g.teeth), g.module_m))
    return tuple(out)


def mesh_class_sd_m(drivers: tuple[Driver, ...], mapping: ClassMapping,
                    quality_class: int) -> tuple[float, ...]:
    """Error SD [m] of each mesh at ``quality_class``.

    Raises
    ------
    InputError
        For a class the mapping does not define, or ``fraction`` without a driver's teeth
        and module.
    """
    return tuple(mapping.sd_for_driver(quality_class, teeth=d.teeth, module_m=d.module_m)
                 for d in drivers)


def quality_table(system: LinearSystem, forces: OutputMap, drivers: tuple[Driver, ...], *,
                  mapping: ClassMapping, band_hz: tuple[float, float] = (0.0, 200.0),
                  reading: PsdReading = PsdReading.TWO_SIDED) -> MeshQualityResult:
    """RMS of every DOF and force of a model for every class of ``mapping``.

    Parameters
    ----------
    system : LinearSystem
        The model (MuJoCo extraction, Eq. 11 or :func:`train_system`).
    forces : OutputMap
        Force outputs (:func:`gearmj.analytic.lti.outputs.pair_force_outputs`,
        :func:`gearmj.analytic.lti.assembly.train_force_outputs`).
    drivers : tuple of Driver
        The driving gear of every mesh, in ``system.mesh_names`` order
        (:func:`pair_drivers`, :func:`drivers_of`).
    mapping : ClassMapping
        Class-to-SD assumption, applied to every mesh.
    band_hz : tuple of float
        Error band [Hz] of every mesh.
    reading : PsdReading
        SD-to-level convention (errata #10).

    Raises
    ------
    InputError
        See :func:`mesh_class_sd_m`, or drivers that do not match the meshes.
    """
    if tuple(d.mesh for d in drivers) != tuple(system.mesh_names):
        raise InputError(f"quality table: drivers of meshes {[d.mesh for d in drivers]} for a "
                         f"model with meshes {list(system.mesh_names)}")
    unit = band_limited_white(band_hz[0], band_hz[1], sd_m=1.0, reading=reading)
    dof_parts = np.array([p.mean_square for p in mean_square_by_mesh(system, unit)])
    force_parts = output_mean_square(system, forces, unit).by_mesh
    names = (*system.dofs, *forces.names)
    per_mesh = np.hstack([dof_parts, force_parts])        # (nmesh, nout), SD 1 m each
    per_m = np.sqrt(per_mesh.sum(axis=0))                  # RMS per metre of a shared SD
    rows, sds = [], []
    for c in mapping.classes():
        sd = np.array(mesh_class_sd_m(drivers, mapping, c))
        if np.all(sd == sd[0]):
            shared, rms = float(sd[0]), float(sd[0]) * per_m
        else:
            shared, rms = math.nan, np.sqrt((sd ** 2) @ per_mesh)
        rows.append(QualityRow(c, shared, dict(zip(names, map(float, rms)))))
        sds.append(dict(zip(system.mesh_names, map(float, sd))))
    table = QualityResult(tuple(rows), mapping, (float(band_hz[0]), float(band_hz[1])),
                          dict(zip(names, map(float, per_m))))
    return MeshQualityResult(table, system.mesh_names, tuple(sds))


def equivalent_class(spectrum: ErrorSpectrum, mapping: ClassMapping,
                     drivers: tuple[Driver, ...]) -> tuple[float, int | None]:
    """SD of a measured error spectrum [m] and the finest class it meets on every mesh.

    The class is the smallest whose mapped SD is >= the measured SD for every mesh (None
    when even the coarsest class is exceeded on some mesh).
    """
    sd = math.sqrt(spectrum.variance_m2)
    meets = [c for c in mapping.classes() if min(mesh_class_sd_m(drivers, mapping, c)) >= sd]
    return sd, (min(meets) if meets else None)
