"""Kinematics and operating point of a gear train: shaft speeds, mesh frequencies, torques.

A :class:`Drive` says how fast every body and every mesh of a train turns for a given input
speed, exactly, from the tooth numbers: across a mesh the speeds are in the inverse ratio of
the teeth, bodies joined by a shaft turn together.  A mesh's stiffness cycle is one tooth
pitch, so mesh ``m`` of driver ``a`` passes ``z_a`` cycles per revolution of ``a``; its
frequency is ``f_m = n_a / 60 z_a`` with ``n_a`` the driver's speed [rpm].

Common period.  The mesh rates are rational multiples of the input speed, so the meshes
share a period: the fundamental ``f_base = n_in / 60 g`` with ``g`` the greatest common divisor
of the rates ``r_m = f_m / (n_in / 60)``, and mesh ``m`` completes ``p_m = r_m / g`` cycles in
it.  For ``examples/two_stage.toml`` ``r = (29, 29 * 25 / 49)``, ``g = 29 / 49`` (one
revolution of the intermediate shaft) and ``p = (49, 25)``.  :func:`common_period` refuses a
train whose period is longer than :data:`MAX_ORDER` cycles of a mesh (the ratios share no
short period) with a one-line reason.

Operating point (:func:`operating_point`).  The input speed is given at a named body (an
inertia or a gear); the input torque acts on the input body and the load torque on the load
body.  With no names the input is the first inertia of the description and the load the
last.  With no load torque the load balances the input through the speed ratio of the two
bodies, ``M_load = M_in n_in / n_load``, taken from the base radii (the model's own rigid
rotation, so that the balanced train does not accelerate).

Stiffness keys (:meth:`Drive.mesh_keys`).  Each mesh may carry its stiffness model, contact
ratio, table and phase; the command line's choice applies to every mesh without a key of its
own.  A rectangular model with no contact ratio from either takes the one computed from its
gears: the exact one of their full geometry (shifts, tip diameters) where the caller of
:func:`drive_of` supplies it, else that of standard full-depth teeth from the module, teeth
and pressure angle (:func:`geometric_contact_ratio`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from fractions import Fraction

from gearmj.analytic.errors import InputError
from gearmj.analytic.description.schema import Train

__all__ = ["MAX_ORDER", "MeshKeys", "Drive", "OperatingPoint", "drive_of", "common_period",
           "operating_point", "geometric_contact_ratio"]

#: longest common period, in cycles of one mesh, that the LPTV method accepts
MAX_ORDER = 2000


def geometric_contact_ratio(module_m: float, teeth: tuple[int, int],
                            pressure_angle_deg: float) -> float:
    """Transverse contact ratio of standard full-depth spur teeth (addendum one module).

    ``eps = [sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(alpha)] / (pi m cos(alpha))``
    with ``r = z m / 2``, ``ra = r + m``, ``rb = r cos(alpha)``, ``a = r1 + r2``.

    Parameters
    ----------
    module_m : float
        Module [m].
    teeth : tuple of int
        Tooth numbers of the two gears.
    pressure_angle_deg : float
        Pressure angle [deg].
    """
    m, alpha = module_m, math.radians(pressure_angle_deg)
    r1, r2 = teeth[0] * m / 2, teeth[1] * m / 2
    path = sum(math.sqrt((r + m) ** 2 - (r * math.cos(alpha)) ** 2) for r in (r1, r2))
    return (path - (r1 + r2) * math.sin(alpha)) / (math.pi * m * math.cos(alpha))


@dataclasses.dataclass(frozen=True)
class MeshKeys:
    """The stiffness description of one mesh after the command line's defaults are applied.

    Attributes
    ----------
    name : str
        Mesh name.
    model : str
        ``constant``, ``rectangular``, ``table`` or ``geometry``.
    k_mean_n_m : float
        The description's mesh stiffness [N/m] (a table's own mean replaces it).
    contact_ratio : float or None
        Contact ratio of a rectangular model (None for the other models).
    table_file : str or None
        Stiffness table of a table model.
    phase_rad : float
        Mesh phase at ``t = 0`` [rad of the mesh cycle].
    source : str
        Where the model came from: ``"mesh"`` (its own key) or ``"command line"``.
    """

    name: str
    model: str
    k_mean_n_m: float
    contact_ratio: float | None
    table_file: str | None
    phase_rad: float
    source: str


@dataclasses.dataclass(frozen=True)
class _MeshGeometry:
    name: str
    driver: str
    teeth: tuple[int | None, int | None]
    k_mean_n_m: float
    model: str | None
    contact_ratio: float | None
    table_file: str | None
    phase_rad: float | None
    geometric_ratio: float | None
    where: str


@dataclasses.dataclass(frozen=True)
class Drive:
    """Bodies and meshes of a train, with their speeds relative to the first inertia.

    Build it with :func:`drive_of` (a description) or :meth:`from_parts`.

    Attributes
    ----------
    bodies : tuple of str
        Body names (gears and inertias).
    dofs : tuple of str
        Rotation DOF of each body (``theta_<name>`` in a train).
    inertias : tuple of str
        Names of the inertias, in description order.
    speed : tuple of Fraction or None
        Each body's speed per unit speed of the first body reached, from the teeth (None
        where a tooth number is missing on the way).
    speed_by_radius : tuple of (float, float)
        The same from the base radii (the model's rigid rotation), as a product of radii
        ``(numerator, denominator)``.
    meshes : tuple
        Per mesh: driver, teeth, stiffness keys (internal).
    """

    bodies: tuple[str, ...]
    dofs: tuple[str, ...]
    inertias: tuple[str, ...]
    speed: tuple[Fraction | None, ...]
    speed_by_radius: tuple[tuple[float, float], ...]
    meshes: tuple[_MeshGeometry, ...]

    @classmethod
    def from_parts(cls, bodies: dict[str, str], inertias: tuple[str, ...],
                   shafts: list[tuple[str, str]], meshes: list[dict]) -> "Drive":
        """Walk the tree of bodies from the first inertia (or the first body).

        Parameters
        ----------
        bodies : dict
            Body name -> rotation DOF name.
        inertias : tuple of str
            The inertias among the bodies.
        shafts : list of (str, str)
            Bodies that turn together.
        meshes : list of dict
            Keys ``name, gears (a, b), teeth (za, zb), radii (Ra, Rb), k_mean_n_m, model,
            contact_ratio, table_file, phase_rad, geometric_ratio, where``.
        """
        names = tuple(bodies)
        links: dict[str, list[tuple[str, Fraction | None, tuple[float, float]]]] = {
            b: [] for b in names}
        for a, b in shafts:
            links[a].append((b, Fraction(1), (1.0, 1.0)))
            links[b].append((a, Fraction(1), (1.0, 1.0)))
        for m in meshes:
            (a, b), (za, zb), (ra, rb) = m["gears"], m["teeth"], m["radii"]
            exact = Fraction(za, zb) if za and zb else None
            links[a].append((b, exact, (ra, rb)))
            links[b].append((a, 1 / exact if exact else None, (rb, ra)))
        start = inertias[0] if inertias else names[0]
        speed: dict[str, Fraction | None] = {start: Fraction(1)}
        by_radius = {start: (1.0, 1.0)}
        todo = [start]
        while todo:
            a = todo.pop()
            for b, ratio, rr in links[a]:
                if b not in speed:
                    sa = speed[a]
                    speed[b] = sa * ratio if sa is not None and ratio is not None else None
                    by_radius[b] = (by_radius[a][0] * rr[0], by_radius[a][1] * rr[1])
                    todo.append(b)
        geo = tuple(_MeshGeometry(m["name"], m["gears"][0], m["teeth"], m["k_mean_n_m"],
                                  m.get("model"), m.get("contact_ratio"), m.get("table_file"),
                                  m.get("phase_rad"), m.get("geometric_ratio"), m["where"])
                    for m in meshes)
        return cls(names, tuple(bodies.values()), tuple(inertias),
                   tuple(speed[b] for b in names), tuple(by_radius[b] for b in names), geo)

    @property
    def mesh_names(self) -> tuple[str, ...]:
        """The meshes, in order."""
        return tuple(m.name for m in self.meshes)

    def body(self, name: str, option: str) -> int:
        """Index of body ``name`` (a one-line refusal names ``option`` and the bodies)."""
        if name not in self.bodies:
            raise InputError(f"{option} {name!r}: no such body; choose from "
                             f"{', '.join(self.bodies)}")
        return self.bodies.index(name)

    def mesh_rates(self, input_body: str) -> tuple[Fraction, ...]:
        """Stiffness cycles of each mesh per revolution of ``input_body``.

        Raises
        ------
        InputError
            If a gear on the way has no tooth number.
        """
        i = self.body(input_body, "--input")
        out = []
        for m in self.meshes:
            s_in, s_a = self.speed[i], self.speed[self.bodies.index(m.driver)]
            if s_in is None or s_a is None or m.teeth[0] is None:
                raise InputError(f"{m.where}: the mesh frequency needs the tooth numbers of "
                                 f"the gears (key teeth) between {input_body!r} and this mesh")
            out.append(s_a / s_in * m.teeth[0])
        return tuple(out)

    def mesh_keys(self, *, model: str | None, contact_ratio: float | None,
                  table_file: str | None, phase_rad: float | None) -> tuple[MeshKeys, ...]:
        """Each mesh's stiffness keys, the command line's filling what a mesh leaves out.

        Parameters
        ----------
        model : str or None
            ``--mesh-stiffness`` kind (None: constant).
        contact_ratio : float or None
            ``--contact-ratio``.
        table_file : str or None
            The ``FILE`` of ``--mesh-stiffness table:FILE``.
        phase_rad : float or None
            ``--stiffness-phase`` [rad].

        Raises
        ------
        InputError
            For a rectangular mesh without a contact ratio from any source.
        """
        out = []
        for m in self.meshes:
            own = m.model is not None
            kind = m.model if own else (model or "constant")
            eps = None
            if kind == "rectangular":
                eps = (m.contact_ratio if m.contact_ratio is not None else contact_ratio
                       if contact_ratio is not None else m.geometric_ratio)
                if eps is None:
                    raise InputError(f"{m.where}: the rectangular stiffness needs a contact "
                                     "ratio: give the mesh contact_ratio, --contact-ratio, or "
                                     "module_m and pressure_angle_deg of its gears")
            table = (m.table_file if own else table_file) if kind == "table" else None
            phase = (m.phase_rad if m.phase_rad is not None else
                     phase_rad if phase_rad is not None else 0.0)
            out.append(MeshKeys(m.name, kind, m.k_mean_n_m, eps, table, float(phase),
                                "mesh" if own else "command line"))
        return tuple(out)


def drive_of(train: Train, *,
             exact_ratio: Callable[[int], float | None] | None = None) -> Drive:
    """The :class:`Drive` of a validated description.

    Parameters
    ----------
    train : Train
        The description.
    exact_ratio : callable, optional
        ``exact_ratio(mesh_index)``: the mesh's exact transverse contact ratio from its gears'
        full geometry, or None where the gears lack it (a higher layer's
        :func:`gearmj.analytic.lptv.geometrymesh.exact_contact_ratio`).  Where it gives
        None, or is not given, the ratio of standard full-depth teeth
        (:func:`geometric_contact_ratio`) is used.
    """
    bodies = {g.name: train.hinge(g.name) for g in train.gears}
    bodies.update({i.name: train.hinge(i.name) for i in train.inertias})
    meshes = []
    for index, me in enumerate(train.meshes):
        a, b = (train.gear(g) for g in me.gears)
        geo = None if exact_ratio is None else exact_ratio(index)
        if (geo is None and a.module_m and b.module_m and a.teeth and b.teeth and a.pressure_angle_deg
                and b.pressure_angle_deg and a.module_m == b.module_m
                and a.pressure_angle_deg == b.pressure_angle_deg):
            geo = geometric_contact_ratio(a.module_m, (a.teeth, b.teeth), a.pressure_angle_deg)
        meshes.append(dict(name=me.name, gears=me.gears, teeth=(a.teeth, b.teeth),
                           radii=(a.base_radius_m, b.base_radius_m),
                           k_mean_n_m=me.stiffness_n_m, model=me.stiffness_model,
                           contact_ratio=me.contact_ratio, table_file=me.stiffness_table_file,
                           phase_rad=me.stiffness_phase_rad, geometric_ratio=geo,
                           where=(f"{train.source}: [mesh.{me.name[5:]}]"  # a file's mesh_I
                                  if me.name.startswith("mesh_") else
                                  f"{train.source}'s {me.name}")))
    return Drive.from_parts(bodies, tuple(i.name for i in train.inertias),
                            [sh.ends for sh in train.shafts], meshes)


def common_period(rates: tuple[Fraction, ...]) -> tuple[Fraction, tuple[int, ...]]:
    """Fundamental ``g`` (cycles per input revolution) and the orders ``p_m = r_m / g``.

    Raises
    ------
    InputError
        If a mesh needs more than :data:`MAX_ORDER` cycles for the common period.
    """
    num = math.gcd(*(r.numerator for r in rates))
    den = math.lcm(*(r.denominator for r in rates))
    g = Fraction(num, den)
    orders = tuple(int(r / g) for r in rates)
    if max(orders) > MAX_ORDER:
        worst = max(range(len(orders)), key=orders.__getitem__)
        raise InputError(f"the meshes share no short period: mesh {worst} needs "
                         f"{orders[worst]} cycles (ratios {', '.join(str(r) for r in rates)} "
                         f"per input revolution), more than {MAX_ORDER}; the time-varying "
                         "mesh method needs a common period")
    return g, orders


@dataclasses.dataclass(frozen=True)
class OperatingPoint:
    """Where the train is driven and loaded (SI; speeds in rpm as given).

    Attributes
    ----------
    input_body, load_body : str
        Bodies of the input (speed and torque) and of the load torque.
    input_dof, load_dof : str
        Their rotation DOFs.
    speed_rpm : float
        Speed of the input body [rpm].
    input_torque_nm, load_torque_nm : float
        Torques [N m]; the load torque opposes the rotation.
    balanced : bool
        Whether the load torque was computed to balance the input.
    balancing_torque_nm : float
        The load torque that balances the input torque.
    f_base_hz : float
        Fundamental of the common period [Hz].
    orders : tuple of int
        Cycles of each mesh per common period.
    mesh_frequencies_hz : tuple of float
        Each mesh's frequency [Hz].
    """

    input_body: str
    load_body: str
    input_dof: str
    load_dof: str
    speed_rpm: float
    input_torque_nm: float
    load_torque_nm: float
    balanced: bool
    balancing_torque_nm: float
    f_base_hz: float
    orders: tuple[int, ...]
    mesh_frequencies_hz: tuple[float, ...]

    def describe(self) -> dict:
        """JSON-able summary."""
        return {"input": self.input_body, "load": self.load_body, "speed_rpm": self.speed_rpm,
                "input_torque_nm": self.input_torque_nm, "load_torque_nm": self.load_torque_nm,
                "load_torque_balanced": self.balanced, "base_frequency_hz": self.f_base_hz,
                "mesh_orders": list(self.orders)}


def operating_point(drive: Drive, *, speed_rpm: float, input_torque_nm: float = 0.0,
                    load_torque_nm: float | None = None, input_body: str | None = None,
                    load_body: str | None = None) -> OperatingPoint:
    """Resolve the input and load bodies, the balancing load torque and the mesh frequencies.

    Parameters
    ----------
    drive : Drive
        The train's kinematics.
    speed_rpm : float
        Speed of the input body [rpm], >= 0.
    input_torque_nm : float
        Torque on the input body [N m], >= 0 (the loaded flank convention).
    load_torque_nm : float, optional
        Torque taken off at the load body [N m] (default: the balancing one).
    input_body, load_body : str, optional
        Body names (default the first and the last inertia).

    Raises
    ------
    InputError
        For an unknown body, input and load on one body, a negative or non-finite torque or
        speed, missing tooth numbers or no short common period.
    """
    if not (math.isfinite(speed_rpm) and speed_rpm >= 0):
        raise InputError(f"--speed-rpm {speed_rpm!r}: must be finite and >= 0")
    for name, v in (("--input-torque", input_torque_nm), ("--load-torque", load_torque_nm)):
        if v is not None and not math.isfinite(v):
            raise InputError(f"{name} {v!r}: must be a finite number (N m)")
    if input_torque_nm < 0:
        raise InputError(f"--input-torque {input_torque_nm:g}: must be >= 0 N m (the drive "
                         "flank is the loaded one)")
    pool = drive.inertias or drive.bodies
    src = input_body if input_body is not None else pool[0]
    dst = load_body if load_body is not None else pool[-1]
    i, j = drive.body(src, "--input"), drive.body(dst, "--load")
    if i == j:
        raise InputError(f"--input and --load both name {src!r}: the load needs its own body")
    balanced = load_torque_nm is None
    (ni, di), (nj, dj) = drive.speed_by_radius[i], drive.speed_by_radius[j]
    balancing = input_torque_nm * (ni * dj) / (di * nj)
    m_load = balancing if balanced else float(load_torque_nm)
    rates = drive.mesh_rates(src)
    g, orders = common_period(rates)
    rev_hz = float(speed_rpm) / 60.0
    return OperatingPoint(src, dst, drive.dofs[i], drive.dofs[j], float(speed_rpm),
                          float(input_torque_nm), float(m_load), balanced, float(balancing),
                          rev_hz * float(g),
                          orders, tuple(rev_hz * float(r) for r in rates))
