"""One entry of a train description: the keys each TOML table allows, and their checks.

Each ``[[gear]]``, ``[[inertia]]``, ``[[shaft]]`` and ``[[mesh]]`` table is checked on its own
here: unknown or missing keys, the kind and range of every value, a gear's base radius from its
tooth size, and the key combinations of a mesh's error spectrum and stiffness model.  Every
refusal is one line naming the entry (``two_stage.toml: [mesh.1] stiffness_n_m = -1.0: must
be > 0``).  What needs the whole train (names, ends, the tree of bodies) and the
:class:`~gearmj.analytic.description.schema.Train` itself are in
:mod:`gearmj.analytic.description.schema`, which re-exports the public constants below.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from gearmj.analytic.errors import InputError

__all__ = ["KEYS", "SECTIONS", "NUMERIC_KEYS", "STIFFNESS_MODELS", "RELIEF_SHAPES",
           "GEOMETRY_MESH_KEYS", "GEAR_EXTRA", "label", "check_table", "base_radius",
           "check_mesh_error", "check_mesh_stiffness"]

#: allowed keys of each table: name -> (kind, required); kinds: name, pos, teeth, angle, ...
KEYS: dict[str, dict[str, tuple[str, bool]]] = {
    "inertia": {"name": ("name", True), "inertia_kg_m2": ("pos", True)},
    "gear": {"name": ("name", True), "mass_kg": ("pos", True), "inertia_kg_m2": ("pos", True),
             "base_radius_m": ("pos", False), "module_m": ("pos", False),
             "pressure_angle_deg": ("angle", False), "teeth": ("teeth", False),
             "bearing_stiffness_n_m": ("pos", True), "bearing_damping_n_s_m": ("pos", True),
             # tooth geometry and body (for the geometry mesh-stiffness model)
             "face_width_m": ("pos", False), "helix_angle_deg": ("helix", False),
             "profile_shift": ("shift", False), "tip_diameter_m": ("pos", False),
             "bore_diameter_m": ("pos", False), "youngs_modulus_pa": ("pos", False),
             "poisson_ratio": ("poisson", False),
             # production errors of this gear: its class and/or its own tolerances
             "iso_class": ("class", False), "single_pitch_tolerance_m": ("pos", False),
             "cumulative_pitch_tolerance_m": ("pos", False),
             "profile_form_tolerance_m": ("pos", False),
             "profile_slope_tolerance_m": ("pos", False), "runout_tolerance_m": ("pos", False)},
    "shaft": {"ends": ("pair", True), "stiffness_nm_rad": ("pos", True),
              "damping_nms_rad": ("pos", True)},
    "mesh": {"gears": ("pair", True), "stiffness_n_m": ("pos", True),
             "damping_n_s_m": ("pos", True), "error_sd_m": ("pos", False),
             "error_band_hz": ("band", False), "error_psd_file": ("path", False),
             # the mesh-stiffness model over one mesh cycle, its phase, and backlash
             "stiffness_model": ("model", False), "contact_ratio": ("ratio", False),
             "stiffness_table_file": ("path", False), "stiffness_phase_rad": ("real", False),
             "backlash_m": ("pos", False),
             # the geometry model: centre distance, slices and the tip relief of gear a / b
             "centre_distance_m": ("pos", False), "stiffness_slices": ("count", False),
             "tip_relief_shape": ("relief", False),
             "tip_relief_a_m": ("nonneg", False), "tip_relief_b_m": ("nonneg", False),
             "tip_relief_start_a_diameter_m": ("pos", False),
             "tip_relief_start_b_diameter_m": ("pos", False),
             "tip_relief_start_a_roll_deg": ("nonneg", False),
             "tip_relief_start_b_roll_deg": ("nonneg", False),
             "lead_crowning_m": ("nonneg", False)},
}
#: the four table names
SECTIONS: tuple[str, ...] = ("gear", "inertia", "shaft", "mesh")
#: the keys of each table that hold one number (what ``--set`` may change)
NUMERIC_KEYS: dict[str, tuple[str, ...]] = {
    section: tuple(k for k, (kind, _) in keys.items()
                   if kind in ("pos", "angle", "teeth", "helix", "shift", "poisson", "class",
                               "ratio", "real", "nonneg", "count"))
    for section, keys in KEYS.items()}
#: the mesh-stiffness models a ``[[mesh]]`` may name in ``stiffness_model``
STIFFNESS_MODELS: tuple[str, ...] = ("constant", "rectangular", "table", "geometry")
#: the tip-relief profiles a ``[[mesh]]`` may name in ``tip_relief_shape``
RELIEF_SHAPES: tuple[str, ...] = ("linear", "parabolic")
#: the ``[[mesh]]`` keys that only the geometry model reads
GEOMETRY_MESH_KEYS: tuple[str, ...] = (
    "centre_distance_m", "stiffness_slices", "tip_relief_shape", "tip_relief_a_m",
    "tip_relief_b_m", "tip_relief_start_a_diameter_m", "tip_relief_start_b_diameter_m",
    "tip_relief_start_a_roll_deg", "tip_relief_start_b_roll_deg", "lead_crowning_m")


def label(section: str, index: int, table: Mapping[str, Any]) -> str:
    """How messages name an entry: ``[gear.g1]`` by its name, ``[mesh.0]`` by its index."""
    name = table.get("name") if section in ("gear", "inertia") else None
    return f"[{section}.{name}]" if isinstance(name, str) and name else f"[{section}.{index}]"


def _number(where: str, key: str, value: Any, kind: str) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where} {key} = {value!r}: must be a finite number")
    if kind == "teeth":
        if not (float(value).is_integer() and 5 <= value <= 10000):
            raise InputError(f"{where} {key} = {value!r}: must be a whole number from 5 to 10000")
        return int(value)
    if kind == "angle" and not 0.0 < value < 45.0:
        raise InputError(f"{where} {key} = {value!r}: must lie in (0, 45) degrees")
    if kind == "helix":
        if not 0.0 <= value < 45.0:
            raise InputError(f"{where} {key} = {value!r}: must lie in [0, 45) degrees")
        return float(value)
    if kind == "shift":
        if not -1.0 <= value <= 2.0:
            raise InputError(f"{where} {key} = {value!r}: must lie in [-1, 2]")
        return float(value)
    if kind == "poisson":
        if not 0.0 < value < 0.5:
            raise InputError(f"{where} {key} = {value!r}: must lie in (0, 0.5)")
        return float(value)
    if kind == "class":
        if not (float(value).is_integer() and 1 <= value <= 11):
            raise InputError(f"{where} {key} = {value!r}: must be a whole ISO 1328 class "
                             "from 1 to 11")
        return int(value)
    if kind == "ratio":
        if not value >= 1.0:
            raise InputError(f"{where} {key} = {value!r}: must be at least 1")
        return float(value)
    if kind == "real":
        return float(value)
    if kind == "nonneg":
        if value < 0:
            raise InputError(f"{where} {key} = {value!r}: must be >= 0")
        return float(value)
    if kind == "count":
        if not (float(value).is_integer() and 1 <= value <= 1000):
            raise InputError(f"{where} {key} = {value!r}: must be a whole number from 1 to 1000")
        return int(value)
    if value <= 0:
        raise InputError(f"{where} {key} = {value!r}: must be > 0")
    return float(value)


def check_table(where: str, section: str, table: Any) -> dict[str, Any]:
    """The checked keys of one ``[[section]]`` entry, each value converted to its kind.

    Parameters
    ----------
    where : str
        Prefix of every message (``"two_stage.toml: [mesh.1]"``).
    section : str
        One of :data:`SECTIONS`.
    table : object
        The entry as TOML parsed it.

    Raises
    ------
    InputError
        For an entry that is no table, an unknown or missing key, or a bad value.
    """
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table (write [[{section}]])")
    allowed = KEYS[section]
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    out: dict[str, Any] = {}
    for key, (kind, required) in allowed.items():
        if key not in table:
            if required:
                raise InputError(f"{where}: missing {key}")
            continue
        value = table[key]
        if kind == "name":
            if not (isinstance(value, str) and value.isidentifier()):
                raise InputError(f"{where} name = {value!r}: must be a word of letters, digits "
                                 "and _ (it becomes part of a joint name)")
        elif kind == "pair":
            if not (isinstance(value, list) and len(value) == 2
                    and all(isinstance(v, str) for v in value)):
                raise InputError(f"{where} {key} = {value!r}: must be two body names")
            if value[0] == value[1]:
                raise InputError(f"{where} {key} = {value!r}: joins {value[0]!r} to itself")
            value = (value[0], value[1])
        elif kind == "band":
            if not (isinstance(value, list) and len(value) == 2 and all(
                    not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                    for v in value) and 0 <= value[0] < value[1]):
                raise InputError(f"{where} {key} = {value!r}: must be [lo, hi] in Hz with "
                                 "0 <= lo < hi")
            value = (float(value[0]), float(value[1]))
        elif kind == "path":
            if not (isinstance(value, str) and value):
                raise InputError(f"{where} {key} = {value!r}: must be a file name")
        elif kind == "relief":
            if value not in RELIEF_SHAPES:
                raise InputError(f"{where} {key} = {value!r}: must be one of "
                                 f"{', '.join(RELIEF_SHAPES)}")
        elif kind == "model":
            if value not in STIFFNESS_MODELS:
                raise InputError(f"{where} {key} = {value!r}: must be one of "
                                 f"{', '.join(STIFFNESS_MODELS)}")
        else:
            value = _number(where, key, value, kind)
        out[key] = value
    return out


def base_radius(where: str, t: dict[str, Any]) -> float:
    """A gear's base radius [m]: ``base_radius_m`` as given, else from the module, tooth
    number and pressure angle (in the transverse plane for a helical gear).

    Raises
    ------
    InputError
        When neither way is complete, or a given radius comes with only half the tooth size.
    """
    gear_keys = ("module_m", "pressure_angle_deg")
    if "base_radius_m" in t:
        # a given radius may come with the tooth size (module and pressure angle), as the
        # paper's pair has it: the radius sets the dynamics, the tooth size the ISO 1328
        # tolerances; one of the two alone is ambiguous
        if sum(k in t for k in gear_keys) == 1:
            raise InputError(f"{where}: with base_radius_m give module_m and pressure_angle_deg "
                             "together (they size the teeth; the radius stays the given one), "
                             "or neither")
        return float(t["base_radius_m"])
    missing = [k for k in (*gear_keys, "teeth") if k not in t]
    if missing:
        raise InputError(f"{where}: missing base_radius_m (or module_m, pressure_angle_deg and "
                         f"teeth; {', '.join(missing)} not given)")
    alpha_n = math.radians(t["pressure_angle_deg"])
    beta = math.radians(t.get("helix_angle_deg", 0.0))
    if beta == 0.0:
        return 0.5 * t["module_m"] * t["teeth"] * math.cos(alpha_n)
    # transverse plane of a helical gear: r_b = m_n z cos(alpha_t) / (2 cos(beta))
    alpha_t = math.atan(math.tan(alpha_n) / math.cos(beta))
    return 0.5 * t["module_m"] * t["teeth"] * math.cos(alpha_t) / math.cos(beta)


def check_mesh_error(where: str, t: dict[str, Any]) -> None:
    """Refuse a mesh's error keys that do not make one spectrum (SD and band, or a file)."""
    if "error_psd_file" in t and ("error_sd_m" in t or "error_band_hz" in t):
        raise InputError(f"{where}: give error_sd_m with error_band_hz, or error_psd_file, "
                         "not both")
    if ("error_sd_m" in t) != ("error_band_hz" in t):
        raise InputError(f"{where}: error_sd_m and error_band_hz go together")


def check_mesh_stiffness(where: str, t: dict[str, Any]) -> None:
    """Refuse a mesh's stiffness keys that belong to a model other than its own."""
    model = t.get("stiffness_model")
    # a contact ratio without a model of the mesh's own serves the command line's choice
    if "contact_ratio" in t and model not in (None, "rectangular"):
        raise InputError(f"{where}: contact_ratio belongs to stiffness_model = \"rectangular\" "
                         f"(this mesh's is {model!r})")
    if ("stiffness_table_file" in t) != (model == "table"):
        raise InputError(f"{where}: stiffness_model = \"table\" and stiffness_table_file go "
                         "together")
    for key in GEOMETRY_MESH_KEYS:
        if key in t and model != "geometry":
            raise InputError(f"{where}: {key} belongs to stiffness_model = \"geometry\" (this "
                             f"mesh's is {model!r})")
    for g in ("a", "b"):
        if (f"tip_relief_start_{g}_diameter_m" in t and f"tip_relief_start_{g}_roll_deg" in t):
            raise InputError(f"{where}: give tip_relief_start_{g}_diameter_m or "
                             f"tip_relief_start_{g}_roll_deg, not both")


#: the optional keys of a ``[[gear]]`` that are stored as they are
GEAR_EXTRA: tuple[str, ...] = (
    "pressure_angle_deg", "face_width_m", "helix_angle_deg", "profile_shift", "tip_diameter_m",
    "bore_diameter_m", "youngs_modulus_pa", "poisson_ratio", "iso_class",
    "single_pitch_tolerance_m", "cumulative_pitch_tolerance_m", "profile_form_tolerance_m",
    "profile_slope_tolerance_m", "runout_tolerance_m")
