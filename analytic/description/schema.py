"""Gear trains described in a TOML file: the description, its parsing and its validation.

A train is a set of bodies joined by elastic elements (SI units throughout):

* ``[[inertia]]`` a disk that only rotates (motor, load, coupling): DOF ``theta_<name>``;
* ``[[gear]]`` a gear on a bearing: DOFs ``y_<name>`` (along the line of action of its mesh)
  and ``theta_<name>``; the bearing is a spring-damper from ``y_<name>`` to ground;
* ``[[shaft]]`` a torsional spring-damper between two bodies, twist ``theta_a - theta_b``;
* ``[[mesh]]`` two gears in contact, driver first, deflection
  ``delta = y_a - y_b + R_a theta_a - R_b theta_b`` (Eq. 9 for the paper's pair), with an
  optional error spectrum of its own.

Validation refuses, with a one-line message naming the entry (``two_stage.toml: [mesh.1]
stiffness_n_m ...``): unknown keys, a missing or non-positive value, a name used twice, an
element naming an unknown body, a gear in no mesh or in two, and a train that falls apart into
unconnected pieces or closes a loop (a tree of bodies has exactly one rigid-body mode, the free
rotation of the whole train).  Meshes and shafts are numbered from 0 in file order; gears and
inertias are addressed by name.  Each table's own keys and values are checked in
:mod:`gearmj.analytic.description.entries`; this module adds the checks of the whole train.
Reading a file and ``--set`` live in :mod:`gearmj.analytic.description.files`, the assembly
of the matrices in :mod:`gearmj.analytic.lti.assembly`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gearmj.analytic.description.entries import (GEAR_EXTRA, GEOMETRY_MESH_KEYS, KEYS,
                                                 NUMERIC_KEYS, RELIEF_SHAPES, SECTIONS,
                                                 STIFFNESS_MODELS, base_radius, check_mesh_error,
                                                 check_mesh_stiffness, check_table, label)
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.errors import InputError

__all__ = ["Inertia", "Gear", "Shaft", "Mesh", "Train", "parse_train", "as_train", "SECTIONS",
           "NUMERIC_KEYS", "STIFFNESS_MODELS", "RELIEF_SHAPES", "GEOMETRY_MESH_KEYS"]


@dataclasses.dataclass(frozen=True)
class Inertia:
    """A rotating disk: name and polar moment of inertia [kg m^2]."""

    name: str
    inertia_kg_m2: float


@dataclasses.dataclass(frozen=True)
class Gear:
    """A gear on a bearing.

    Attributes
    ----------
    name : str
        Body name; DOFs ``y_<name>`` and ``theta_<name>``.
    mass_kg, inertia_kg_m2 : float
        Mass [kg] and polar moment of inertia [kg m^2].
    base_radius_m : float
        Radius that turns rotation into motion along the line of action [m] (given, or
        ``module_m * teeth * cos(pressure_angle) / 2``).  A given radius may come with
        ``module_m`` and ``pressure_angle_deg``, which then size the teeth only.
    bearing_stiffness_n_m, bearing_damping_n_s_m : float
        Bearing support along the line of action of its mesh [N/m, N s/m].
    teeth : int or None
        Tooth number [-], when given.
    module_m : float or None
        Normal module [m], when the radius is given by ``module_m`` and
        ``pressure_angle_deg``.
    pressure_angle_deg : float or None
        Normal pressure angle [deg], when given.
    face_width_m, helix_angle_deg, profile_shift, tip_diameter_m : float or None
        Tooth geometry: face width [m], reference helix angle [deg], profile shift
        coefficient [-], tip diameter [m] (None: not given).
    bore_diameter_m : float or None
        Bore (or rim inner) diameter of the gear body [m].
    youngs_modulus_pa, poisson_ratio : float or None
        Material [Pa, -].
    iso_class : int or None
        ISO 1328-1 flank tolerance class of this gear (1 to 11), for production errors.
    single_pitch_tolerance_m, cumulative_pitch_tolerance_m : float or None
        This gear's own ``f_pT`` and ``F_pT`` [m] (ISO 1328-1), in place of its class's.
    profile_form_tolerance_m, profile_slope_tolerance_m : float or None
        Its own ``f_falphaT`` and ``f_HalphaT`` [m] (ISO 1328-1).
    runout_tolerance_m : float or None
        Its own runout tolerance ``F_rT`` [m] (ISO 1328-2).
    """

    name: str
    mass_kg: float
    inertia_kg_m2: float
    base_radius_m: float
    bearing_stiffness_n_m: float
    bearing_damping_n_s_m: float
    teeth: int | None = None
    module_m: float | None = None
    pressure_angle_deg: float | None = None
    face_width_m: float | None = None
    helix_angle_deg: float | None = None
    profile_shift: float | None = None
    tip_diameter_m: float | None = None
    bore_diameter_m: float | None = None
    youngs_modulus_pa: float | None = None
    poisson_ratio: float | None = None
    iso_class: int | None = None
    single_pitch_tolerance_m: float | None = None
    cumulative_pitch_tolerance_m: float | None = None
    profile_form_tolerance_m: float | None = None
    profile_slope_tolerance_m: float | None = None
    runout_tolerance_m: float | None = None


@dataclasses.dataclass(frozen=True)
class Shaft:
    """Torsional element ``ends[0] - ends[1]`` [N m/rad, N m s/rad]; named ``shaft_<index>``."""

    name: str
    ends: tuple[str, str]
    stiffness_nm_rad: float
    damping_nms_rad: float


@dataclasses.dataclass(frozen=True)
class Mesh:
    """Two gears in contact (driver first); named ``mesh_<index>``.

    Attributes
    ----------
    name : str
        ``mesh_<index>``, also the name of its MJCF tendon.
    gears : tuple of str
        Driver ``a`` and driven gear ``b``.
    stiffness_n_m, damping_n_s_m : float
        Mesh spring and damper along the line of action [N/m, N s/m].
    error_sd_m : float or None
        SD of this mesh's band-limited white error [m], with ``error_band_hz``.
    error_band_hz : tuple of float or None
        Band ``(lo, hi)`` of that error [Hz], ``0 <= lo < hi``.
    error_psd_file : str or None
        One-sided PSD table of this mesh's error (path resolved against the TOML file).
    stiffness_model : str or None
        One of :data:`STIFFNESS_MODELS` (None: the command line's choice applies).
    contact_ratio : float or None
        Contact ratio of the rectangular model [-].
    stiffness_table_file : str or None
        Periodic stiffness table of the table model (path resolved against the TOML file).
    stiffness_phase_rad : float or None
        Phase of the stiffness cycle at t = 0 [rad of the mesh cycle].
    backlash_m : float or None
        Total backlash along the line of action [m].
    centre_distance_m : float or None
        Operating centre distance of the geometry model [m] (None: zero backlash).
    stiffness_slices : int or None
        Slices across the face of the geometry model (None: 1 for an uncrowned spur pair,
        else 20).
    tip_relief_shape : str or None
        ``linear`` or ``parabolic`` (None: linear).
    tip_relief_a_m, tip_relief_b_m : float or None
        Tip relief at the tip of gear a (driver) and gear b [m] (None: none).
    tip_relief_start_a_diameter_m, tip_relief_start_b_diameter_m : float or None
        Diameter where each relief starts [m].
    tip_relief_start_a_roll_deg, tip_relief_start_b_roll_deg : float or None
        Or the roll angle where it starts [deg] (neither: from the gear's highest point of
        single contact, "long" relief).
    lead_crowning_m : float or None
        Lead crowning of the pair at each end of the face [m] (None: none).
    """

    name: str
    gears: tuple[str, str]
    stiffness_n_m: float
    damping_n_s_m: float
    error_sd_m: float | None = None
    error_band_hz: tuple[float, float] | None = None
    error_psd_file: str | None = None
    stiffness_model: str | None = None
    contact_ratio: float | None = None
    stiffness_table_file: str | None = None
    stiffness_phase_rad: float | None = None
    backlash_m: float | None = None
    centre_distance_m: float | None = None
    stiffness_slices: int | None = None
    tip_relief_shape: str | None = None
    tip_relief_a_m: float | None = None
    tip_relief_b_m: float | None = None
    tip_relief_start_a_diameter_m: float | None = None
    tip_relief_start_b_diameter_m: float | None = None
    tip_relief_start_a_roll_deg: float | None = None
    tip_relief_start_b_roll_deg: float | None = None
    lead_crowning_m: float | None = None

    @property
    def has_error(self) -> bool:
        """Whether the description gives this mesh its own error spectrum."""
        return self.error_sd_m is not None or self.error_psd_file is not None


@dataclasses.dataclass(frozen=True)
class Train:
    """A validated gear train (see the module docstring for the rules).

    Attributes
    ----------
    source : str
        Label used in messages (the file name).
    gears, inertias, shafts, meshes : tuple
        The elements, in file order.
    labels : tuple of (str, str)
        Names shown in place of generated ones (``(generated, shown)``: a DOF ``y_<gear>``
        or ``theta_<body>``, a force ``F_bearing_<gear>``, a gear's name in production
        results).  A file gives none; the packaged pair's view
        (:meth:`~gearmj.analytic.description.params.GearParams.as_train`) shows Eq. 11's.
    """

    source: str
    gears: tuple[Gear, ...]
    inertias: tuple[Inertia, ...]
    shafts: tuple[Shaft, ...]
    meshes: tuple[Mesh, ...]
    labels: tuple[tuple[str, str], ...] = ()

    def label(self, name: str) -> str:
        """The name shown for the generated ``name`` (itself unless :attr:`labels` says)."""
        for generated, shown in self.labels:
            if generated == name:
                return shown
        return name

    def slide(self, gear: str) -> str:
        """The DOF of ``gear``'s bearing (``y_<gear>``)."""
        return self.label(f"y_{gear}")

    def hinge(self, body: str) -> str:
        """The rotation DOF of a gear or inertia (``theta_<body>``)."""
        return self.label(f"theta_{body}")

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names in the model's order: every ``y_<gear>``, every ``theta_<gear>``, then
        every ``theta_<inertia>`` (file order; Eq. 11's order for the paper's pair)."""
        return (tuple(self.slide(g.name) for g in self.gears)
                + tuple(self.hinge(g.name) for g in self.gears)
                + tuple(self.hinge(i.name) for i in self.inertias))

    @property
    def mesh_names(self) -> tuple[str, ...]:
        """``mesh_0, mesh_1, ...``."""
        return tuple(m.name for m in self.meshes)

    def gear(self, name: str) -> Gear:
        """The gear called ``name``."""
        return next(g for g in self.gears if g.name == name)


#: the packaged pair's names (Eq. 11's DOFs, its forces and gears) for the generated ones
_EQ11_LABELS = (("y_g1", "y1"), ("y_g2", "y2"), ("theta_g1", "theta_1"), ("theta_g2", "theta_2"),
                ("theta_motor", "theta_m"), ("theta_load", "theta_b"),
                ("F_bearing_g1", "F_bearing_1"), ("F_bearing_g2", "F_bearing_2"),
                ("g1", "gear1"), ("g2", "gear2"))


def as_train(description: Train | GearParams) -> Train:
    """The train a description is: itself, or the packaged pair's one-mesh train.

    The pair is ``examples/paper_pair.toml``'s train with the parameters' values: motor -
    shaft - g1 = mesh = g2 - shaft - load, the radii ``R_b1``, ``R_b2`` as base radii, the
    teeth, module, pressure angle and face width of both gears, its one mesh called ``mesh``,
    and Eq. 11's names (:data:`_EQ11_LABELS`).  Its contact ratio is left to the tooth
    sizes (standard full-depth teeth), and it carries no per-mesh error, stiffness model or
    backlash: the command line's options apply.  (Its compiled model stays the packaged
    MJCF, :mod:`gearmj.model.build`.)
    """
    if isinstance(description, Train):
        return description
    p = description
    teeth = dict(module_m=p.module, pressure_angle_deg=p.pressure_angle_deg,
                 face_width_m=p.face_width)
    return Train(
        source="the packaged pair",
        gears=(Gear("g1", p.m1, p.I1, p.R_b1, p.k_y1, p.c_y1, teeth=p.N1, **teeth),
               Gear("g2", p.m2, p.I2, p.R_b2, p.k_y2, p.c_y2, teeth=p.N2, **teeth)),
        inertias=(Inertia("motor", p.I_m), Inertia("load", p.I_b)),
        shafts=(Shaft("shaft_0", ("motor", "g1"), p.k_p, p.c_p),
                Shaft("shaft_1", ("g2", "load"), p.k_g, p.c_g)),
        meshes=(Mesh("mesh", ("g1", "g2"), p.k_t, p.c_t),),
        labels=_EQ11_LABELS)


def _check_topology(src: str, train: Train) -> None:
    """Unique names, known ends, one mesh per gear, a connected tree of bodies."""
    bodies: dict[str, str] = {}
    for section, items in (("gear", train.gears), ("inertia", train.inertias)):
        for item in items:
            if item.name in bodies:
                raise InputError(f"{src}: [{section}.{item.name}] name {item.name!r} is used "
                                 "twice")
            bodies[item.name] = section
    mesh_of: dict[str, str] = {}
    edges: list[tuple[str, str, str]] = []
    for sh in train.shafts:
        for end in sh.ends:
            if end not in bodies:
                raise InputError(f"{src}: [shaft.{sh.name[6:]}] ends names {end!r}, which is "
                                 f"no gear or inertia; bodies: {', '.join(bodies)}")
        edges.append((f"[shaft.{sh.name[6:]}]", *sh.ends))
    for me in train.meshes:
        where = f"{src}: [mesh.{me.name[5:]}]"
        for g in me.gears:
            if bodies.get(g) != "gear":
                raise InputError(f"{where} gears names {g!r}, which is no gear; gears: "
                                 f"{', '.join(x.name for x in train.gears)}")
            if g in mesh_of:
                raise InputError(f"{where}: gear {g!r} is already in [mesh.{mesh_of[g][5:]}]; a "
                                 "gear belongs to one mesh (join two gears with a [[shaft]])")
            mesh_of[g] = me.name
        edges.append((f"[mesh.{me.name[5:]}]", *me.gears))
    for g in train.gears:
        if g.name not in mesh_of:
            raise InputError(f"{src}: [gear.{g.name}] is in no mesh")
    if not train.meshes:
        raise InputError(f"{src}: a train needs at least one [[mesh]]")
    # union-find over bodies: an edge inside one piece closes a loop
    parent = {b: b for b in bodies}

    def root(b: str) -> str:
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        return b

    for entry, a, b in edges:
        ra, rb = root(a), root(b)
        if ra == rb:
            raise InputError(f"{src}: {entry} closes a loop between {a!r} and {b!r}; a train "
                             "must be a tree of bodies (one rigid-body rotation)")
        parent[ra] = rb
    pieces: dict[str, list[str]] = {}
    for b in bodies:
        pieces.setdefault(root(b), []).append(b)
    if len(pieces) > 1:
        groups = "; ".join(", ".join(p) for p in pieces.values())
        raise InputError(f"{src}: the train falls apart into {len(pieces)} unconnected pieces "
                         f"({groups})")


def parse_train(data: Mapping[str, Any], *, source: str = "train",
                base_dir: str | Path | None = None) -> Train:
    """Validate a parsed TOML mapping and return the :class:`Train`.

    Parameters
    ----------
    data : mapping
        The TOML document (arrays of tables ``inertia``, ``gear``, ``shaft``, ``mesh``).
    source : str
        Label for messages (usually the file name).
    base_dir : path, optional
        Folder against which a relative ``error_psd_file`` is resolved.

    Raises
    ------
    InputError
        For any rule of the module docstring that the description breaks.
    """
    for key in data:
        if key not in KEYS:
            raise InputError(f"{source}: unknown table {key!r}; allowed: "
                             "[[inertia]], [[gear]], [[shaft]], [[mesh]]")
    tables: dict[str, list[dict[str, Any]]] = {}
    for section in SECTIONS:
        items = data.get(section, [])
        if not isinstance(items, list):
            raise InputError(f"{source}: {section} must be an array of tables (write "
                             f"[[{section}]])")
        tables[section] = [
            check_table(f"{source}: {label(section, i, t if isinstance(t, dict) else {})}",
                         section, t) for i, t in enumerate(items)]
    gears = []
    for t in tables["gear"]:
        r = base_radius(f"{source}: [gear.{t['name']}]", t)
        gears.append(Gear(t["name"], t["mass_kg"], t["inertia_kg_m2"], r,
                          t["bearing_stiffness_n_m"], t["bearing_damping_n_s_m"], t.get("teeth"),
                          t.get("module_m"), **{k: t.get(k) for k in GEAR_EXTRA}))
    inertias = [Inertia(t["name"], t["inertia_kg_m2"]) for t in tables["inertia"]]
    shafts = [Shaft(f"shaft_{i}", t["ends"], t["stiffness_nm_rad"], t["damping_nms_rad"])
              for i, t in enumerate(tables["shaft"])]
    meshes = []
    for i, t in enumerate(tables["mesh"]):
        check_mesh_error(f"{source}: [mesh.{i}]", t)
        psd = t.get("error_psd_file")
        if psd is not None and base_dir is not None:
            psd = str(Path(base_dir) / psd)
        check_mesh_stiffness(f"{source}: [mesh.{i}]", t)
        table = t.get("stiffness_table_file")
        if table is not None and base_dir is not None:
            table = str(Path(base_dir) / table)
        meshes.append(Mesh(f"mesh_{i}", t["gears"], t["stiffness_n_m"], t["damping_n_s_m"],
                           t.get("error_sd_m"), t.get("error_band_hz"), psd,
                           t.get("stiffness_model"), t.get("contact_ratio"), table,
                           t.get("stiffness_phase_rad"), t.get("backlash_m"),
                           **{k: t.get(k) for k in GEOMETRY_MESH_KEYS}))
    train = Train(source, tuple(gears), tuple(inertias), tuple(shafts), tuple(meshes))
    _check_topology(source, train)
    return train
