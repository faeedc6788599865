"""Run-up, dynamic factor and production spread over the input speed range.

Two models share the run-up, and the report says which produced each number:

* the **periodic part** (stiffness variation under the static load) and the stability come
  from the LPTV method (:func:`gearmj.analytic.lptv.runup.lptv_runup`) at every speed, with
  each mesh's own stiffness model (its ``stiffness_model`` key, else the report's
  ``--mesh-stiffness``, else constant), the static load of the case and the forces as extra
  outputs.  A constant mesh has no periodic part, so there it is exactly zero;
* the **random part** is the production line model of the chosen class (:mod:`.spread`)
  through the constant-mesh model, exact at each speed.  The LPTV random part of a
  multi-mesh train costs about a minute and a half a speed, so it is not used here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray
from scipy.signal import find_peaks

from gearmj.analytic.description.operating import drive_of, operating_point
from gearmj.analytic.excitation.iso1328 import tolerances
from gearmj.analytic.excitation.production import ProductionModel
from gearmj.analytic.geometry.iso6336 import dynamic_factor, resonance_speed_rpm
from gearmj.analytic.lptv.response import DEFAULT_RTOL
from gearmj.analytic.lptv.runup import LptvRunUp, lptv_runup
from gearmj.analytic.lti.frf import pole_residue_of

from .case import DesignCase
from .periodic import PeriodicPeaks, mesh_force_peaks
from .spread import OutputPopulation, line_contributions, line_labels
from .structure import CampbellSection

__all__ = ["Peak", "RunUpSection", "DynamicFactorSection", "runup_section", "periodic_runup",
           "dynamic_factor_section", "CREST_FACTOR", "PEAK_PROMINENCE"]

#: peak over RMS of the random part taken for the peak dynamic force (Gaussian 3 sigma)
CREST_FACTOR = 3.0
#: accuracy of the harmonic balance of the periodic part when a static TE drives it: the
#: loaded TE of a relieved tooth has kinks, its lines fall slowly, and 1e-4 needs more than
#: the balance's 308 harmonics at some speeds
STATIC_TE_RTOL = 1e-3
#: a mesh whose static force is below this fraction of the largest carries no load (a branch
#: without a load torque): it has no dynamic factor
UNLOADED_RTOL = 1e-9
#: a run-up peak must stand this fraction of its own height above the higher of the two
#: valleys that separate it from higher ground (scipy's prominence)
PEAK_PROMINENCE = 0.03


@dataclasses.dataclass(frozen=True)
class Peak:
    """A resonance peak of one output's run-up, and what explains it."""

    output: str
    speed_rpm: float
    rms: float
    crossing: str | None
    explanation: str


@dataclasses.dataclass(frozen=True, eq=False)
class RunUpSection:
    """RMS of every output against input speed: random and periodic parts apart.

    ``random`` is the batch RMS ``sqrt(E[ms])`` of the production errors (constant-mesh
    model), ``periodic`` the LPTV periodic SD under the static load (``nan`` at unstable
    speeds), both shape (S, nout) [SI].  ``stiffness_models`` names each mesh's model and
    where it came from; ``floquet_multiplier_max`` is the largest Floquet multiplier
    modulus at each speed; ``mesh_force_periodic`` the peak of each mesh force's periodic
    part (:mod:`.periodic`).
    """

    speed_rpm: NDArray[np.float64]
    names: tuple[str, ...]
    units: tuple[str, ...]
    random: NDArray[np.float64]
    periodic: NDArray[np.float64]
    unstable_rpm: tuple[tuple[float, float], ...]
    stable_margin: float
    peaks: tuple[Peak, ...]
    model: str
    stiffness_models: tuple[dict, ...] = ()
    floquet_multiplier_max: NDArray[np.float64] = dataclasses.field(
        default_factory=lambda: np.zeros(0))
    mesh_force_periodic: PeriodicPeaks | None = None

    @property
    def speed_step_rpm(self) -> float:
        """Largest spacing of the speed grid [rpm]."""
        return float(np.max(np.diff(self.speed_rpm)))


@dataclasses.dataclass(frozen=True, eq=False)
class DynamicFactorSection:
    """Per mesh: ``1 + peak dynamic force / static force`` and ISO 6336-1 K_v (Method B).

    The peak dynamic force is ``periodic_peak_n + random_peak_n``: the peak of the periodic
    part over the cycle (:mod:`.periodic`) plus ``crest_factor`` times the
    P``percentile`` gearbox's RMS of the random part; arrays (S, nmesh) [N or -], ``nan``
    for a mesh without static load (and for the periodic part at unstable speeds).
    """

    speed_rpm: NDArray[np.float64]
    meshes: tuple[str, ...]
    static_force_n: NDArray[np.float64]
    factor: NDArray[np.float64]
    iso_kv: NDArray[np.float64]
    iso_inputs: tuple[dict, ...]
    percentile: float
    periodic_peak_n: NDArray[np.float64] | None = None
    random_peak_n: NDArray[np.float64] | None = None
    crest_factor: float = CREST_FACTOR


def _explain(case: DesignCase, model: ProductionModel, output: str, speed: float,
             natural_hz: NDArray) -> tuple[str, str]:
    """The error line that carries most of ``output``'s mean square at ``speed``, and the
    mode it sits next to: ``(line label, sentence)``."""
    share = line_contributions(model, case.system, case.outputs, speed, output)
    k = int(np.argmax(share))
    label = line_labels(model)[k]
    order = model.line_units[k] / model.denominator
    f_line = order * speed / 60.0
    j = int(np.argmin(np.abs(natural_hz - f_line)))
    at = 60.0 * natural_hz[j] / order
    return label, (f"{label} ({f_line:.0f} Hz) carries {share[k] / share.sum():.0%} of the "
                   f"mean square here, next to mode {j + 1} ({natural_hz[j]:.1f} Hz), which "
                   f"it crosses at {at:.0f} rpm")


def lptv_rtol(case: DesignCase) -> float:
    """Accuracy asked of the LPTV periodic part: :data:`STATIC_TE_RTOL` with a static TE."""
    return DEFAULT_RTOL if case.mesh_errors() is None else STATIC_TE_RTOL


def periodic_runup(case: DesignCase, speed_rpm: NDArray) -> tuple[LptvRunUp, tuple[dict, ...]]:
    """The LPTV periodic response and Floquet stability of every output at every speed.

    Each mesh takes the stiffness the case resolved (its ``stiffness_model`` key, else
    ``case.inputs.mesh_stiffness``, else constant); a ``geometry`` mesh also brings its
    loaded static TE as a periodic mesh error (:meth:`DesignCase.mesh_errors`).  The load is
    the case's static load, the outputs the case's forces and TEs.

    Returns
    -------
    runup : LptvRunUp
        Periodic figures (no error spectrum: random parts zero).
    models : tuple of dict
        Per mesh: ``mesh``, ``stiffness_model``, ``source``, ``contact_ratio``, and for a
        ``geometry`` mesh ``torque_nm``, ``k_eff_mean_n_m``, ``described_stiffness_n_m`` and
        ``static_te_peak_to_peak_m``.

    Raises
    ------
    InputError
        For a train without a short common period.
    """
    drive = drive_of(case.train)
    op = operating_point(drive, speed_rpm=float(speed_rpm[0]), input_body=case.input_body,
                         load_body=case.load_body)
    g = op.f_base_hz / (op.speed_rpm / 60.0)
    ru = lptv_runup(case.system, case.stiffness, None, speed_rpm, teeth=g,
                    force=case.static_force, orders=op.orders, outputs=case.outputs,
                    errors=case.mesh_errors(), rtol=lptv_rtol(case))
    models = []
    for k, st, k_desc in zip(case.mesh_keys, case.stiffness, case.described_stiffness_n_m):
        d = {"mesh": k.name, "stiffness_model": k.model,
             "source": ("the description" if k.source == "mesh" else
                        "--mesh-stiffness" if case.inputs.mesh_stiffness else "default"),
             "contact_ratio": k.contact_ratio}
        gm = case.geometry.get(k.name)
        if gm is not None:
            d.update(torque_nm=gm.loaded.torque_nm, k_eff_mean_n_m=st.mean_n_per_m,
                     described_stiffness_n_m=k_desc,
                     static_te_peak_to_peak_m=gm.loaded.te_peak_to_peak_m)
        models.append(d)
    return ru, tuple(models)


def runup_section(case: DesignCase, pop: OutputPopulation, campbell: CampbellSection,
                  model: ProductionModel, natural_hz: NDArray) -> RunUpSection:
    """The run-up of every output, its resonance peaks matched to the Campbell crossings.

    The peaks are those of the total RMS ``sqrt(periodic^2 + random^2)``.
    """
    s = pop.speed_rpm
    lp, models = periodic_runup(case, s)
    periodic = np.column_stack([lp.periodic_sd[:, lp.dofs.index(n)] for n in pop.names])
    total = np.sqrt(np.nan_to_num(periodic) ** 2 + pop.batch_rms ** 2)
    step = float(np.max(np.diff(s)))
    peaks = []
    for o, name in enumerate(pop.names):
        y = total[:, o]
        idx, props = find_peaks(y, prominence=0.0)
        for i, prom in zip(idx, props["prominences"]):
            if prom < PEAK_PROMINENCE * y[i]:
                continue
            near = [c for c in campbell.crossings if abs(c.speed_rpm - s[i]) <= step]
            hit = min(near, key=lambda c: abs(c.speed_rpm - s[i])) if near else None
            _, why = _explain(case, model, name, float(s[i]), natural_hz)
            p2, r2 = np.nan_to_num(periodic[i, o]) ** 2, pop.batch_rms[i, o] ** 2
            if p2 > r2:
                why = (f"the periodic part (stiffness variation) carries {p2 / (p2 + r2):.0%} "
                       f"of the mean square here; of the random part, {why}")
            text = (f"within one speed step of the crossing {hit.line} / mode {hit.mode} "
                    f"({hit.natural_frequency_hz:.1f} Hz) at {hit.speed_rpm:.0f} rpm; {why}"
                    if hit else why)
            peaks.append(Peak(name, float(s[i]), float(y[i]),
                              None if hit is None else hit.line, text))
    poles = pole_residue_of(case.system, mesh=0).poles[0]
    elastic = poles[np.abs(poles) > 1e-6 * np.max(np.abs(poles))]
    used = ", ".join(f"{m['mesh']} {m['stiffness_model']} ({m['source']})" for m in models)
    return RunUpSection(s, pop.names, pop.units, pop.batch_rms, periodic,
                        lp.unstable_ranges_rpm, float(-np.max(elastic.real)), tuple(peaks),
                        f"periodic part and stability: LPTV (Floquet, harmonic balance) with "
                        f"the mesh stiffness models {used}, under the static load; random "
                        f"part: ISO 1328 class {pop.quality_class} production errors through "
                        "the constant-mesh model (cycle-mean stiffness), exact law",
                        models, lp.floquet_multiplier_max,
                        mesh_force_peaks(case, s, rtol=lptv_rtol(case)))


def _contact_ratio(case: DesignCase, mesh: int) -> tuple[float, str]:
    m = case.train.meshes[mesh]
    if m.contact_ratio is not None:
        return m.contact_ratio, f"{case.train.source} [mesh.{mesh}] contact_ratio"
    a, b = (case.train.gear(g) for g in m.gears)
    if a.module_m and b.module_m and a.teeth and b.teeth:
        mod, al = a.module_m, math.radians(a.pressure_angle_deg or 20.0)
        r1, r2 = a.teeth * mod / 2, b.teeth * mod / 2
        rb1, rb2 = r1 * math.cos(al), r2 * math.cos(al)
        eps = (math.sqrt((r1 + mod) ** 2 - rb1 ** 2) + math.sqrt((r2 + mod) ** 2 - rb2 ** 2)
               - (r1 + r2) * math.sin(al)) / (math.pi * mod * math.cos(al))
        return eps, "derived: full-depth teeth, no profile shift"
    return 1.5, "assumed (the description gives no contact ratio and no module)"


def dynamic_factor_section(case: DesignCase, pop: OutputPopulation, runup: RunUpSection, *,
                           percentile: float = 95.0) -> DynamicFactorSection:
    """Dynamic factor of every mesh from the run-up, beside ISO 6336-1 Method B.

    gearmj's factor is ``1 + (periodic peak + CREST_FACTOR x P_percentile RMS) / |F_static|``
    of the mesh force (the periodic peak from ``runup.mesh_force_periodic``, the RMS of the
    random part from ``pop``); ISO's ``K_v`` takes the pinion speed over the pair's resonance speed
    ``n_E1``, the mesh stiffness of the description (``c_gamma b``), ``c' = c_gamma /
    (0.75 eps + 0.25)``, the class's single-pitch and profile-form tolerances as the
    effective deviations (no running-in allowance) and no tip relief.
    """
    s = pop.speed_rpm
    names = tuple(m.name for m in case.train.meshes)
    fac, kv, info, per_pk, rnd_pk = [], [], [], [], []
    peaks = runup.mesh_force_periodic
    loaded = np.abs(case.static_mesh_force_n) > UNLOADED_RTOL * np.max(np.abs(case.static_mesh_force_n))
    for k, mesh in enumerate(case.train.meshes):
        f_static = abs(float(case.static_mesh_force_n[k])) if loaded[k] else 0.0
        rms = pop.percentiles[percentile][:, pop.names.index(f"F_{mesh.name}")]
        nan = np.full(s.size, np.nan)
        per = peaks.peak_n[:, k] if peaks is not None else np.zeros(s.size)
        per_pk.append(per if loaded[k] else nan)
        rnd_pk.append(CREST_FACTOR * rms if loaded[k] else nan)
        fac.append(1.0 + (per + CREST_FACTOR * rms) / f_static if loaded[k] else nan)
        a, b = (case.train.gear(g) for g in mesh.gears)
        eps, eps_src = _contact_ratio(case, k)
        width = a.face_width_m or b.face_width_m
        spec = {g.name: g for g in case.gear_specs()}
        tol = [tolerances(case.inputs.quality_class, reference_diameter_m=spec[g.name].teeth
                          * spec[g.name].module_m, module_m=spec[g.name].module_m)
               for g in (a, b)]
        own = [dict(spec[g.name].tolerances_m) for g in (a, b)]  # a gear's own win
        f_pt = max(o.get("f_pT", t.single_pitch_m) for o, t in zip(own, tol))
        f_fa = max(o.get("f_falphaT", t.profile_form_m) for o, t in zip(own, tol))
        n_e1 = resonance_speed_rpm(pinion_teeth=a.teeth, mesh_stiffness_n_m=mesh.stiffness_n_m,
                                   inertias_kg_m2=(a.inertia_kg_m2, b.inertia_kg_m2),
                                   base_radii_m=(a.base_radius_m, b.base_radius_m))
        b_m = width if width else 1.0
        w = f_static / b_m if width else 2e5   # above 100 N/mm when the width is unknown
        cg = mesh.stiffness_n_m / b_m
        pinion_rpm = s * case.speed_ratio[a.name]
        kv.append(np.full(s.size, np.nan) if not loaded[k] else dynamic_factor(
            pinion_rpm / n_e1, total_contact_ratio=eps,
                                 c_prime_n_m2=cg / (0.75 * eps + 0.25), c_gamma_alpha_n_m2=cg,
                                 line_load_n_m=max(w, 1.0),
                                 pitch_deviation_m=f_pt, profile_form_deviation_m=f_fa,
                                 tip_relief_m=0.0))
        info.append({"mesh": mesh.name, "resonance_speed_rpm": n_e1,
                     "resonance_input_speed_rpm": n_e1 / case.speed_ratio[a.name],
                     "contact_ratio": eps,
                     "contact_ratio_source": eps_src, "face_width_m": width,
                     "line_load_n_m": w if width else None,
                     "pitch_deviation_m": f_pt, "profile_form_deviation_m": f_fa,
                     "static_force_n": f_static})
    return DynamicFactorSection(s, names, np.abs(case.static_mesh_force_n), np.array(fac).T,
                                np.array(kv).T, tuple(info), percentile, np.array(per_pk).T,
                                np.array(rnd_pk).T)

