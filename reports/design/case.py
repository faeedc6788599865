"""The case a design report studies: the train, its operating range and what is derived once.

:func:`design_case` reads nothing but its arguments.  It compiles the train's MJCF and takes
the matrices from it (the single source of truth), adds the outputs (every bearing force,
every mesh force and the dynamic transmission error of every mesh), finds each body's speed
relative to the input through the tree of shafts and meshes, and solves the static load:
the input torque on the input body and the torque that balances it through the ratios on
the load body.

It also resolves each mesh's stiffness model (its own ``stiffness_model`` key, else the
report's ``--mesh-stiffness``, else constant).  A mesh on the ``geometry`` model takes the
effective stiffness of its tooth geometry at its own static torque (the static mesh force
times its driver's base radius, :func:`gearmj.analytic.lptv.geometrymesh.geometry_builder`)
and the loaded static transmission error that comes with it; the train is then compiled
again with that stiffness's cycle mean in place of the description's ``stiffness_n_m``, so
that every section (modes, random part, Monte Carlo) uses the stiffness the periodic part
varies about.  The static mesh forces do not change: with balanced torques statics fixes
them.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.operating import MeshKeys, drive_of
from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import own_tolerances
from gearmj.analytic.excitation.production import GearSpec
from gearmj.analytic.lptv.geometrymesh import GeometryMesh, geometry_builder
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, split_choice, stiffness_from_keys
from gearmj.analytic.lptv.mesherror import MeshError
from gearmj.analytic.lti.assembly import train_force_outputs
from gearmj.analytic.lti.outputs import OutputMap, combine
from gearmj.analytic.lti.system import LinearSystem, reduce_batch
from gearmj.model.template import Integrator
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.sim.strategies import compiled_train

__all__ = ["DesignInputs", "DesignCase", "design_case", "te_outputs", "DEFAULT_CLASS",
           "DEFAULT_PRESSURE_ANGLE_DEG"]

#: ISO 1328 class of the production errors when neither --class nor the file gives one
DEFAULT_CLASS = 7
#: pressure angle assumed for a gear that gives none [deg]
DEFAULT_PRESSURE_ANGLE_DEG = 20.0
#: relative difference of a stiffness model's cycle mean from the description's stiffness
#: above which the report refuses (the two parts would describe different gearboxes)
MEAN_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class DesignInputs:
    """What the designer asks (SI, speeds in rpm for display and input).

    Attributes
    ----------
    speed_rpm : (float, float)
        Input speed range [rpm], ``0 < lo < hi``.
    input_torque_nm : float
        Torque on the input body [N m], > 0.
    quality_class : int
        ISO 1328 class of every gear's production errors.
    class_source : str
        Where the class came from (``--class``, the file, or the default).
    limit : float or None
        RMS limit for the class question [SI unit of ``limit_output``].
    limit_output : str or None
        Output (a DOF, a force or a TE name) the limit applies to.
    mesh_stiffness : str or None
        Stiffness model (``constant``, ``rectangular``, ``table:FILE``, ``geometry``) of
        every mesh that names none of its own; None: constant.
    """

    speed_rpm: tuple[float, float]
    input_torque_nm: float
    quality_class: int
    class_source: str
    limit: float | None = None
    limit_output: str | None = None
    mesh_stiffness: str | None = None

    def __post_init__(self) -> None:
        lo, hi = self.speed_rpm
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise InputError(f"--speed-rpm {lo:g} {hi:g}: need 0 < LO < HI (rpm)")
        if not (math.isfinite(self.input_torque_nm) and self.input_torque_nm > 0):
            raise InputError(f"--input-torque {self.input_torque_nm!r}: must be > 0 (N m)")
        if (self.limit is None) != (self.limit_output is None):
            raise InputError("--limit and --dof go together: give both or neither")
        if self.limit is not None and not (math.isfinite(self.limit) and self.limit > 0):
            raise InputError(f"--limit {self.limit!r}: must be a positive RMS (SI)")


@dataclasses.dataclass(frozen=True, eq=False)
class DesignCase:
    """A train with everything the sections share (see the module docstring).

    Attributes
    ----------
    train : Train
        The train the model is compiled from: the description, with the cycle-mean
        ``k_eff`` of every ``geometry`` mesh as its ``stiffness_n_m``.
    inputs : DesignInputs
    system : LinearSystem
        Matrices extracted from the compiled MJCF.
    outputs : OutputMap
        Bearing forces, mesh forces and dynamic TEs (``TE_mesh_<i>``).
    input_body, load_body : str
        Names of the bodies the torques act on.
    speed_ratio : dict of str to float
        Each body's speed over the input speed [-].
    static_force : ndarray, shape (n,)
        Static load vector [N, N m].
    static_mesh_force_n : ndarray, shape (nmesh,)
        Static force each mesh carries [N] (signed as ``F_mesh``).
    timestep_s : float
        Step of the compiled model [s].
    mesh_keys : tuple of MeshKeys
        Each mesh's resolved stiffness description (model and where it came from).
    stiffness : tuple of MeshStiffness
        Each mesh's stiffness over its cycle (its mean is the model's mesh stiffness).
    geometry : dict of str to GeometryMesh
        The tooth-geometry solve of every ``geometry`` mesh, by mesh name.
    described_stiffness_n_m : tuple of float
        The description's ``stiffness_n_m`` of each mesh [N/m].
    """

    train: Train
    inputs: DesignInputs
    system: LinearSystem
    outputs: OutputMap
    input_body: str
    load_body: str
    speed_ratio: dict[str, float]
    exact_ratio: dict[str, Fraction | None]
    static_force: NDArray[np.float64]
    static_mesh_force_n: NDArray[np.float64]
    timestep_s: float
    mesh_keys: tuple[MeshKeys, ...] = ()
    stiffness: tuple[MeshStiffness, ...] = ()
    geometry: dict[str, GeometryMesh] = dataclasses.field(default_factory=dict)
    described_stiffness_n_m: tuple[float, ...] = ()

    def mesh_errors(self) -> tuple[MeshError | None, ...] | None:
        """Each mesh's periodic error from its loaded static TE (``geometry`` meshes, signed
        by their static load), None for the others; None when no mesh has one."""
        if not self.geometry:
            return None
        return tuple(self.geometry[k.name].mesh_error() if k.name in self.geometry else None
                     for k in self.mesh_keys)

    def mesh_frequency_hz(self, speed_rpm) -> NDArray[np.float64]:
        """Mesh frequency of every mesh at input speeds ``speed_rpm``, shape (S, nmesh) [Hz]."""
        s = np.atleast_1d(np.asarray(speed_rpm, float))
        z = np.array([self.mesh_teeth_times_ratio(m) for m in range(len(self.train.meshes))])
        return s[:, None] / 60.0 * z[None, :]

    def mesh_teeth_times_ratio(self, mesh: int) -> float:
        """Teeth of the driver of ``mesh`` times its speed ratio (mesh orders of the input)."""
        a = self.train.gear(self.train.meshes[mesh].gears[0])
        if a.teeth is None:
            raise InputError(f"{self.train.source}: gear {a.name} gives no teeth, so the mesh "
                             f"frequency of {self.train.meshes[mesh].name} is unknown")
        return a.teeth * self.speed_ratio[a.name]

    def gear_specs(self) -> tuple[GearSpec, ...]:
        """The gears as the production model needs them (module and angle completed).

        Raises
        ------
        InputError
            For a gear without teeth.
        """
        out = []
        mesh_of = {g: i for i, m in enumerate(self.train.meshes) for g in m.gears}
        for g in self.train.gears:
            if g.teeth is None:
                raise InputError(f"{self.train.source}: [gear.{g.name}] gives no teeth; the "
                                 "production errors and the mesh frequencies need them")
            alpha = math.radians(g.pressure_angle_deg or DEFAULT_PRESSURE_ANGLE_DEG)
            module = g.module_m or 2.0 * g.base_radius_m / (g.teeth * math.cos(alpha))
            ratio = self.exact_ratio[g.name]
            if ratio is None:
                raise InputError(f"{self.train.source}: the speed of gear {g.name} is not a "
                                 "ratio of tooth numbers (a gear without teeth upstream)")
            out.append(GearSpec(g.name, g.teeth, module, alpha, ratio, mesh_of[g.name],
                                tolerances_m=own_tolerances(g)))  # a gear's own win
        return tuple(out)


def te_outputs(system: LinearSystem) -> OutputMap:
    """``TE_<mesh> = J_m . x``: the dynamic transmission error of each mesh [m]."""
    n = system.n_mesh
    return OutputMap(tuple(f"TE_{m}" for m in system.mesh_names), ("m",) * n,
                     system.mesh_J.copy(), np.zeros((n, system.n)), np.zeros((n, n)),
                     np.zeros((n, n)))


def _ratios(train: Train, root: str) -> tuple[dict[str, float], dict[str, Fraction | None]]:
    """Speed of every body over the root's, through shafts (1) and meshes (z_a / z_b)."""
    edges: dict[str, list[tuple[str, float, Fraction | None]]] = {}

    def link(a: str, b: str, r: float, q: Fraction | None) -> None:
        edges.setdefault(a, []).append((b, r, q))
        edges.setdefault(b, []).append((a, 1.0 / r, None if q is None else 1 / q))

    for sh in train.shafts:
        link(sh.ends[0], sh.ends[1], 1.0, Fraction(1))
    for m in train.meshes:
        a, b = (train.gear(g) for g in m.gears)
        if a.teeth and b.teeth:
            link(a.name, b.name, a.teeth / b.teeth, Fraction(a.teeth, b.teeth))
        else:
            link(a.name, b.name, a.base_radius_m / b.base_radius_m, None)
    ratio: dict[str, float] = {root: 1.0}
    exact: dict[str, Fraction | None] = {root: Fraction(1)}
    todo = [root]
    while todo:
        u = todo.pop()
        for v, r, q in edges.get(u, []):
            if v not in ratio:
                ratio[v] = ratio[u] * r
                exact[v] = None if (q is None or exact[u] is None) else exact[u] * q
                todo.append(v)
    return ratio, exact


def design_case(train: Train, inputs: DesignInputs, *, timestep_s: float = DEFAULT_TIMESTEP_S,
                integrator: Integrator = Integrator.RK4) -> DesignCase:
    """Compile ``train`` and derive the shared pieces (see the module docstring).

    The input body is the first ``[[inertia]]`` (the first gear if there is none) and the
    load body the last one.

    Raises
    ------
    InputError
        For a train with a single body to load, inputs refused by the model builder, a
        rectangular mesh without a contact ratio, a ``geometry`` mesh without its geometry
        keys or without load, or a stiffness model whose cycle mean is not the mesh's
        ``stiffness_n_m``.
    """
    kind, table = split_choice(inputs.mesh_stiffness)
    keys = drive_of(train).mesh_keys(model=kind, contact_ratio=None, table_file=table,
                                     phase_rad=None)
    system, outputs, input_body, load_body, F, static = _compiled(train, inputs, timestep_s,
                                                                  integrator)
    built: dict[str, GeometryMesh] = {}
    model_train = train
    if any(k.model == "geometry" for k in keys):
        geometry, built = geometry_builder(train, system, F)
        stiffness = tuple(stiffness_from_keys(k, geometry=geometry) for k in keys)
        model_train = dataclasses.replace(train, meshes=tuple(
            dataclasses.replace(m, stiffness_n_m=s.mean_n_per_m) if k.model == "geometry"
            else m for m, k, s in zip(train.meshes, keys, stiffness)))
        system, outputs, input_body, load_body, F, static = _compiled(
            model_train, inputs, timestep_s, integrator)
    else:
        stiffness = tuple(stiffness_from_keys(k) for k in keys)
    for k, st, m in zip(keys, stiffness, model_train.meshes):
        if abs(st.mean_n_per_m - m.stiffness_n_m) > MEAN_RTOL * m.stiffness_n_m:
            raise InputError(f"{m.name}: its {k.model} stiffness has the cycle mean "
                             f"{st.mean_n_per_m:.6g} N/m but the mesh says stiffness_n_m = "
                             f"{m.stiffness_n_m:.6g} N/m; make them equal (the random part "
                             "uses the mesh's value)")
    ratio, exact = _ratios(model_train, input_body)
    return DesignCase(model_train, inputs, system, outputs, input_body, load_body, ratio,
                      exact, F, static, timestep_s, keys, stiffness, dict(built),
                      tuple(m.stiffness_n_m for m in train.meshes))


def _compiled(train: Train, inputs: DesignInputs, timestep_s: float, integrator: Integrator):
    """Compile ``train``: system, outputs, input and load bodies, static load and forces."""
    _, system = compiled_train(train, timestep_s, integrator)
    outputs = combine(train_force_outputs(train, system), te_outputs(system))
    bodies = [i.name for i in train.inertias] or [g.name for g in train.gears]
    input_body, load_body = bodies[0], bodies[-1]
    if input_body == load_body:
        raise InputError(f"{train.source}: the input and the load are the same body "
                         f"{input_body!r}; give an inertia at each end")
    ratio, _ = _ratios(train, input_body)
    dofs = system.dofs
    F = np.zeros(system.n)
    T = inputs.input_torque_nm
    F[dofs.index(f"theta_{input_body}")] = T
    F[dofs.index(f"theta_{load_body}")] = -T / ratio[load_body]   # equal power in and out
    _, B = reduce_batch(system.M[None], system.C[None], system.K[None])
    B = B[0]
    x = B @ np.linalg.solve(B.T @ system.K @ B, B.T @ F)
    static = system.mesh_k * (system.mesh_J @ x)
    return system, outputs, input_body, load_body, F, static
