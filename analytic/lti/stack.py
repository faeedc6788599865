"""A stack of variants of one gear train, assembled at once with the rules of trainsystem.

:func:`train_stack` writes M, C, K, the mesh rows and the force outputs of ``B`` variants of a
train that differ in some values (the same structure), as
:func:`gearmj.analytic.lti.assembly.train_system` and
:func:`~gearmj.analytic.lti.assembly.train_force_outputs` write one; the tests hold every
variant equal to them.  :func:`stack_for` builds the variants of a sweep of one key,
addressed as for ``--set`` (:func:`parse_param`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.description.schema import NUMERIC_KEYS, SECTIONS, Train
from gearmj.analytic.description.files import apply_assignments, read_train_data

__all__ = ["TrainStack", "train_stack", "stack_for", "column_stack", "parse_param",
           "raw_after", "COLUMN"]

#: swept key -> column of :class:`TrainStack` it sets (None: no column)
COLUMN: Mapping[tuple[str, str], str | None] = MappingProxyType({
    ("gear", "mass_kg"): "gear_mass", ("gear", "inertia_kg_m2"): "gear_inertia",
    ("gear", "base_radius_m"): "gear_radius", ("gear", "module_m"): "gear_radius",
    ("gear", "pressure_angle_deg"): "gear_radius", ("gear", "teeth"): "gear_radius",
    ("gear", "bearing_stiffness_n_m"): "bearing_k", ("gear", "bearing_damping_n_s_m"): "bearing_c",
    ("inertia", "inertia_kg_m2"): "inertia",
    ("shaft", "stiffness_nm_rad"): "shaft_k", ("shaft", "damping_nms_rad"): "shaft_c",
    ("mesh", "stiffness_n_m"): "mesh_k", ("mesh", "damping_n_s_m"): "mesh_c",
    ("mesh", "error_sd_m"): None})  # changes no matrix: the spectrum scales instead


@dataclasses.dataclass(frozen=True, eq=False)
class TrainStack:
    """Matrices of ``B`` variants of one train (same structure, different values).

    Attributes
    ----------
    dofs : tuple of str
        DOF names.
    M, C, K : ndarray, shape (B, n, n)
        Mass, damping and stiffness [SI].
    J : ndarray, shape (B, nmesh, n)
        Mesh rows.
    k, c : ndarray, shape (B, nmesh)
        Mesh stiffness [N/m] and damping [N s/m].
    Dx, Dv, De, Ded : ndarray, shape (B, nforce, n) and (B, nforce, nmesh)
        Force outputs of each variant, as in :class:`gearmj.analytic.lti.outputs.OutputMap`.
    forces : tuple of str
        ``F_bearing_<gear>`` of every gear, then ``F_mesh_<i>`` of every mesh.
    """

    dofs: tuple[str, ...]
    M: NDArray[np.float64]
    C: NDArray[np.float64]
    K: NDArray[np.float64]
    J: NDArray[np.float64]
    k: NDArray[np.float64]
    c: NDArray[np.float64]
    Dx: NDArray[np.float64]
    Dv: NDArray[np.float64]
    De: NDArray[np.float64]
    Ded: NDArray[np.float64]
    forces: tuple[str, ...]

    def system(self, i: int, mesh_names: tuple[str, ...]) -> LinearSystem:
        """Variant ``i`` as a :class:`LinearSystem`."""
        return LinearSystem(self.dofs, self.M[i], self.C[i], self.K[i], self.J[i], self.k[i],
                            self.c[i], mesh_names)

    def output_map(self, i: int) -> OutputMap:
        """The force outputs of variant ``i``."""
        return OutputMap(self.forces, ("N",) * len(self.forces), self.Dx[i], self.Dv[i],
                         self.De[i], self.Ded[i])

def parse_param(train: Train, param: str) -> tuple[str, str, str]:
    """Split and check ``SECTION.WHICH.KEY`` against ``train``.

    Raises
    ------
    InputError
        For a malformed path, an unknown section, element or key, a key that holds no
        number (e.g. ``gear.g1.name``) or one that does not enter the linear model (e.g.
        ``gear.g1.face_width_m``).
    """
    parts = param.strip().split(".")
    if len(parts) != 3:
        raise InputError(f"--param {param!r}: expected SECTION.WHICH.KEY, e.g. "
                         "gear.g1.bearing_stiffness_n_m or mesh.0.stiffness_n_m")
    section, which, key = parts
    if section not in NUMERIC_KEYS:
        raise InputError(f"--param {param!r}: unknown section {section!r}; choose from "
                         f"{', '.join(SECTIONS)}")
    if key not in NUMERIC_KEYS[section]:
        raise InputError(f"--param {param!r}: {section} has no numeric key {key!r}; choose "
                         f"from {', '.join(NUMERIC_KEYS[section])}")
    if (section, key) not in COLUMN:  # e.g. face width, helix angle, ISO class
        swept = sorted(k for s, k in COLUMN if s == section)
        raise InputError(f"--param {param!r}: {key} does not enter the linear model (it sets "
                         f"the tooth geometry or the production errors); sweep one of "
                         f"{', '.join(swept)}")
    items = {"gear": [g.name for g in train.gears], "inertia": [i.name for i in train.inertias],
             "shaft": [str(i) for i in range(len(train.shafts))],
             "mesh": [str(i) for i in range(len(train.meshes))]}[section]
    if which not in items:
        raise InputError(f"--param {param!r}: {train.source} has no {section} {which!r} (it "
                         f"has {', '.join(items) if items else 'none'})")
    return section, which, key

def _radius(raw: Mapping[str, Any], gear: str, key: str, values: NDArray) -> NDArray | None:
    """Base radius of ``gear`` for each value of ``key``, or None when it does not change."""
    table = next(t for t in raw.get("gear", []) if isinstance(t, dict) and t.get("name") == gear)
    if key == "base_radius_m":
        return values
    if "base_radius_m" in table:  # teeth only labels a gear given by its base radius
        return None
    t = {k: np.full(values.shape, float(table[k]))
         for k in ("module_m", "teeth", "pressure_angle_deg")}
    t[key] = values
    return 0.5 * t["module_m"] * t["teeth"] * np.cos(np.radians(t["pressure_angle_deg"]))

def train_stack(train: Train, columns: Mapping[str, NDArray] | None = None, *,
                size: int = 1) -> TrainStack:
    """Assemble ``size`` variants of ``train``, with some values given per variant.

    Parameters
    ----------
    train : Train
        The description; its values fill every column not in ``columns``.
    columns : mapping, optional
        ``{column: array (size, count)}`` for columns ``gear_mass, gear_inertia, gear_radius,
        bearing_k, bearing_c`` (count = gears), ``inertia`` (inertias), ``shaft_k, shaft_c``
        (shafts), ``mesh_k, mesh_c`` (meshes); SI values.
    size : int
        Number of variants ``B``.
    """
    g, ine, sh, me = train.gears, train.inertias, train.shafts, train.meshes
    base = _base_columns(train)
    col = {k: np.tile(np.asarray(v, float), (size, 1)) for k, v in base.items()}
    for k, v in (columns or {}).items():
        col[k] = np.asarray(v, float).reshape(size, -1)
    dofs = train.dofs
    index = {d: i for i, d in enumerate(dofs)}
    n, ng, nm = len(dofs), len(g), len(me)
    iy = np.array([index[train.slide(x.name)] for x in g], int)
    ith = np.array([index[train.hinge(x.name)] for x in g], int)
    ii = np.array([index[train.hinge(x.name)] for x in ine], int)
    M, C, K = (np.zeros((size, n, n)) for _ in range(3))
    M[:, iy, iy] += col["gear_mass"]
    M[:, ith, ith] += col["gear_inertia"]
    M[:, ii, ii] += col["inertia"]
    K[:, iy, iy] += col["bearing_k"]
    C[:, iy, iy] += col["bearing_c"]
    S = np.zeros((len(sh), n))
    for row, x in zip(S, sh):
        row[index[train.hinge(x.ends[0])]] += 1.0
        row[index[train.hinge(x.ends[1])]] -= 1.0
    K += np.einsum("bs,si,sj->bij", col["shaft_k"], S, S)
    C += np.einsum("bs,si,sj->bij", col["shaft_c"], S, S)
    gpos = {x.name: j for j, x in enumerate(g)}
    J = np.zeros((size, nm, n))
    for m, x in enumerate(me):
        a, b = gpos[x.gears[0]], gpos[x.gears[1]]
        J[:, m, iy[a]] += 1.0
        J[:, m, iy[b]] -= 1.0
        J[:, m, ith[a]] += col["gear_radius"][:, a]
        J[:, m, ith[b]] -= col["gear_radius"][:, b]
    k, c = col["mesh_k"], col["mesh_c"]
    K += np.einsum("bm,bmi,bmj->bij", k, J, J)
    C += np.einsum("bm,bmi,bmj->bij", c, J, J)
    # forces: every bearing k_b y + c_b y', then every mesh k (delta + e) + c (delta' + e')
    Dx, Dv = np.zeros((size, ng + nm, n)), np.zeros((size, ng + nm, n))
    De, Ded = np.zeros((size, ng + nm, nm)), np.zeros((size, ng + nm, nm))
    rows = np.arange(ng)
    Dx[:, rows, iy] = col["bearing_k"]
    Dv[:, rows, iy] = col["bearing_c"]
    Dx[:, ng:] = k[:, :, None] * J
    Dv[:, ng:] = c[:, :, None] * J
    De[:, ng + np.arange(nm), np.arange(nm)] = k
    Ded[:, ng + np.arange(nm), np.arange(nm)] = c
    forces = (tuple(train.label(f"F_bearing_{x.name}") for x in g)
              + tuple(f"F_{x.name}" for x in me))
    return TrainStack(dofs, M, C, K, J, k, c, Dx, Dv, De, Ded, forces)


def raw_after(path: str | Path, assignments: tuple[str, ...]) -> dict[str, Any]:
    """The description's TOML document with ``--set`` assignments applied (not validated)."""
    return apply_assignments(read_train_data(path), assignments, source=Path(path).name)


def stack_for(train: Train, section: str, which: str, key: str, column: str | None,
              chunk: NDArray, raw: Mapping[str, Any] | None) -> TrainStack:
    """The stack of ``train`` with ``section.which.key`` set to each value of ``chunk``.

    ``column`` is ``COLUMN[(section, key)]``; ``raw`` the document from :func:`raw_after`,
    needed when the key moves a radius (``column == "gear_radius"``).
    """
    if column is None:
        return train_stack(train, size=chunk.size)
    names = {"gear": [g.name for g in train.gears],
             "inertia": [i.name for i in train.inertias]}.get(section)
    pos = names.index(which) if names is not None else int(which)
    if column == "gear_radius":
        assert raw is not None
        values = _radius(raw, which, key, chunk)
        if values is None:
            return train_stack(train, size=chunk.size)
        chunk = values
    return column_stack(train, column, pos, chunk)


def column_stack(train: Train, column: str, element: int, values: NDArray) -> TrainStack:
    """The stack of ``train`` with element ``element`` of ``column`` (a column of
    :func:`train_stack`) at each of ``values`` [SI], every other value the description's."""
    arr = np.tile(np.asarray(_base_columns(train)[column], float), (values.size, 1))
    arr[:, element] = values
    return train_stack(train, {column: arr}, size=values.size)


def _base_columns(train: Train) -> dict[str, list[float]]:
    """The values of every column of :func:`train_stack`, from the description."""
    g, ine, sh, me = train.gears, train.inertias, train.shafts, train.meshes
    return {"gear_mass": [x.mass_kg for x in g], "gear_inertia": [x.inertia_kg_m2 for x in g],
            "gear_radius": [x.base_radius_m for x in g],
            "bearing_k": [x.bearing_stiffness_n_m for x in g],
            "bearing_c": [x.bearing_damping_n_s_m for x in g],
            "inertia": [x.inertia_kg_m2 for x in ine],
            "shaft_k": [x.stiffness_nm_rad for x in sh], "shaft_c": [x.damping_nms_rad for x in sh],
            "mesh_k": [x.stiffness_n_m for x in me], "mesh_c": [x.damping_n_s_m for x in me]}
