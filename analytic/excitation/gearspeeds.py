"""Shaft speeds of a gear train and its gears as the production model sees them.

Every body of a train (:class:`~gearmj.analytic.description.schema.Train`) turns at a fixed
ratio of the input body's speed: a shaft joins two bodies at one speed, and a mesh of gears
``a`` and ``b`` (teeth ``z_a``, ``z_b``) turns ``b`` at ``z_a / z_b`` of ``a``'s speed (the
sense of rotation does not matter to the errors).  The ratios are exact fractions, found by a
walk over the tree from the input body, so that the lines of all gears fall on one grid of
frequencies (:class:`~.production.ProductionModel`'s ``denominator``).

:func:`train_gear_specs` gives each gear its teeth, its tooth size (normal module, normal
pressure angle and helix angle), its speed ratio, the mesh its transmission error enters and
its own ISO 1328 class (``iso_class``, else the command line's).  With the paper's pair as a
one-mesh train (``examples/paper_pair.toml``) it gives the gears of :func:`pair_gears`.
:class:`GearSpec` is what :mod:`.production` builds its lines from.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Gear, Train, as_train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.iso1328 import reference_diameter_m

#: a gear's own tolerance keys (its ``[[gear]]`` table) and their ISO symbols
TOLERANCE_KEYS: tuple[tuple[str, str], ...] = (
    ("single_pitch_tolerance_m", "f_pT"), ("cumulative_pitch_tolerance_m", "F_pT"),
    ("profile_form_tolerance_m", "f_falphaT"), ("profile_slope_tolerance_m", "f_HalphaT"),
    ("runout_tolerance_m", "F_rT"))

__all__ = ["GearSpec", "TOLERANCE_KEYS", "own_tolerances", "own_tolerance_map", "pair_gears",
           "shaft_speed_ratios", "train_gear_specs", "gear_specs", "input_body"]


def own_tolerances(gear: Gear) -> tuple[tuple[str, float], ...]:
    """The tolerances a description's gear gives itself, by symbol [m]
    (:attr:`GearSpec.tolerances_m`)."""
    return tuple((sym, float(getattr(gear, key))) for key, sym in TOLERANCE_KEYS
                 if getattr(gear, key) is not None)


def own_tolerance_map(gears: tuple[GearSpec, ...]) -> dict[str, dict[str, float]]:
    """``{gear: {symbol: tolerance [m]}}`` of the gears that give some tolerances themselves."""
    return {g.name: dict(g.tolerances_m) for g in gears if g.tolerances_m}


@dataclasses.dataclass(frozen=True)
class GearSpec:
    """One gear: teeth, geometry, speed and the mesh whose error it feeds.

    Parameters
    ----------
    name : str
        Label.
    teeth : int
        Tooth number ``z``.
    module_m : float
        Module [m].
    pressure_angle_rad : float
        Transverse pressure angle [rad].
    speed_ratio : Fraction
        Shaft speed divided by the driving (input) shaft's speed (1 for a gear on it).
    mesh : int
        Index of the mesh (row of ``LinearSystem.mesh_J``) its TE enters.
    quality_class : int, optional
        This gear's own ISO 1328 class (1 to 11); None: the model's class applies.
    helix_angle_rad : float
        Reference helix angle [rad] (0: spur); ``module_m`` and ``pressure_angle_rad`` are
        then the normal ones.
    tolerances_m : tuple of (str, float)
        This gear's own tolerances [m] by symbol (``f_pT``, ``F_pT``, ``f_falphaT``,
        ``f_HalphaT``, ``F_rT``; :data:`TOLERANCE_KEYS`), in place of its class's.
    """

    name: str
    teeth: int
    module_m: float
    pressure_angle_rad: float
    speed_ratio: Fraction = Fraction(1)
    mesh: int = 0
    quality_class: int | None = None
    helix_angle_rad: float = 0.0
    tolerances_m: tuple[tuple[str, float], ...] = ()

    @property
    def takes_model_class(self) -> bool:
        """Whether the model's class sizes some of this gear's tolerances: it has no class
        of its own and gives fewer than all five of :data:`TOLERANCE_KEYS` itself."""
        return self.quality_class is None and len(dict(self.tolerances_m)) < len(TOLERANCE_KEYS)

    @property
    def reference_diameter_m(self) -> float:
        """``d = z m_n / cos(beta)`` [m] (``z m`` for a spur gear)."""
        d = reference_diameter_m(self.teeth, self.module_m)
        return d if self.helix_angle_rad == 0.0 else d / math.cos(self.helix_angle_rad)

    @property
    def transverse_pressure_angle_rad(self) -> float:
        """``alpha_t = atan(tan(alpha_n) / cos(beta))`` [rad], the angle of the line of action
        in the transverse plane."""
        if self.helix_angle_rad == 0.0:
            return self.pressure_angle_rad
        return math.atan(math.tan(self.pressure_angle_rad) / math.cos(self.helix_angle_rad))


def pair_gears(params: GearParams) -> tuple[GearSpec, GearSpec]:
    """The driving and driven gear of the pair (driven speed ``N1 / N2`` of the driving):
    :func:`train_gear_specs` of its one-mesh train."""
    return train_gear_specs(as_train(params))


def input_body(train: Train, name: str | None = None) -> str:
    """The body whose speed is the driving speed: ``name``, else the first inertia (the first
    gear when the train has no inertia).

    Raises
    ------
    InputError
        For a name that is no body of the train.
    """
    bodies = [g.name for g in train.gears] + [i.name for i in train.inertias]
    if name is not None:
        if name not in bodies:
            raise InputError(f"{train.source}: input body {name!r} is no gear or inertia; "
                             f"bodies: {', '.join(bodies)}")
        return name
    return train.inertias[0].name if train.inertias else train.gears[0].name


def shaft_speed_ratios(train: Train, *, input_name: str | None = None) -> dict[str, Fraction]:
    """Speed of every body divided by the input body's speed (exact fractions).

    Raises
    ------
    InputError
        When a mesh that the walk crosses has a gear without ``teeth``.
    """
    start = input_body(train, input_name)
    links: dict[str, list[tuple[str, Fraction | None, str]]] = {}
    for sh in train.shafts:
        a, b = sh.ends
        links.setdefault(a, []).append((b, Fraction(1), ""))
        links.setdefault(b, []).append((a, Fraction(1), ""))
    for me in train.meshes:
        a, b = me.gears
        za, zb = train.gear(a).teeth, train.gear(b).teeth
        r = Fraction(za, zb) if za and zb else None
        links.setdefault(a, []).append((b, r, me.name))
        links.setdefault(b, []).append((a, None if r is None else 1 / r, me.name))
    ratio = {start: Fraction(1)}
    todo = [start]
    while todo:
        body = todo.pop()
        for other, r, mesh in links.get(body, []):
            if other in ratio:
                continue
            if r is None:
                raise InputError(f"{train.source}: [mesh.{mesh[5:]}] needs teeth on both gears "
                                 "to give the speed of the gears behind it")
            ratio[other] = ratio[body] * r
            todo.append(other)
    return ratio


def train_gear_specs(train: Train, *, input_name: str | None = None) -> tuple[GearSpec, ...]:
    """The gears of ``train`` for :func:`~.production.production_model`, in file order.

    Parameters
    ----------
    train : Train
        The validated description.
    input_name : str, optional
        The body whose speed is the driving speed (default: :func:`input_body`).

    Returns
    -------
    tuple of GearSpec
        Speed ratio to the input body, mesh index (file order of ``[[mesh]]``), the gear's
        own ``iso_class`` (None: the command line's class applies).

    Raises
    ------
    InputError
        For a gear without ``teeth``, ``module_m`` or ``pressure_angle_deg``: the ISO 1328
        tolerances need them.
    """
    mesh_of = {g: i for i, me in enumerate(train.meshes) for g in me.gears}
    for g in train.gears:
        missing = [k for k, v in (("teeth", g.teeth), ("module_m", g.module_m),
                                  ("pressure_angle_deg", g.pressure_angle_deg)) if v is None]
        if missing:
            raise InputError(f"{train.source}: [gear.{g.name}] has no {', '.join(missing)}: "
                             "production errors take the ISO 1328 tolerances of its tooth size "
                             "(give module_m and pressure_angle_deg, beside base_radius_m if "
                             "the radius is given)")
    ratio = shaft_speed_ratios(train, input_name=input_name)
    return tuple(GearSpec(train.label(g.name), int(g.teeth), float(g.module_m),
                          math.radians(g.pressure_angle_deg), ratio[g.name], mesh_of[g.name],
                          g.iso_class, math.radians(g.helix_angle_deg or 0.0),
                          own_tolerances(g))
                 for g in train.gears)


def gear_specs(description: Train | GearParams, *,
               input_name: str | None = None) -> tuple[GearSpec, ...]:
    """:func:`train_gear_specs` of either description (the packaged pair's is its one-mesh
    train, :func:`~gearmj.analytic.description.schema.as_train`: ``gear1`` and ``gear2``)."""
    return train_gear_specs(as_train(description), input_name=input_name)
