"""The line algebra of :mod:`.production`: tolerances to SDs, per-gear terms, blocks.

Every order ``k`` of a gear with ``z`` teeth belongs to the residue block ``{r, z - r}``
(``r = k mod z``); the per-tooth sequences (single pitch, tooth slope scatter) contribute
one circular variable per block, and the order-1 (runout), cumulative-pitch and profile-form
lines one variable each.  Residues 0 and ``z/2`` give real variables.  Blocks of different
gears that share a line frequency are merged (union-find) and then use real variables.
See the notes of :mod:`.production` for the formulas.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.iso1328 import tolerances
from gearmj.analytic.excitation.gearspeeds import TOLERANCE_KEYS, GearSpec
from gearmj.analytic.excitation.linemodel import (Component, GearErrorSizes, LineBlock,
                                                  ProductionAssumption, ProductionModel,
                                                  runout_tolerance_m)

__all__ = ["build"]


def _tolerances(gear: GearSpec, quality_class: int | None) -> dict[str, float]:
    """``f_pT, F_pT, f_falphaT, f_HalphaT, F_rT`` of ``gear`` [m]: its own where it gives
    them, the rest from its own class, else ``quality_class``."""
    own = dict(gear.tolerances_m)
    qc = gear.quality_class if gear.quality_class is not None else quality_class
    if qc is None:   # every tolerance is the gear's own (production_model checks it)
        return {sym: own[sym] for _, sym in TOLERANCE_KEYS}
    d = gear.reference_diameter_m
    t = tolerances(qc, reference_diameter_m=d, module_m=gear.module_m)
    fr = runout_tolerance_m(qc, reference_diameter_m=d, module_m=gear.module_m)
    return {**{"f_pT": t.single_pitch_m, "F_pT": t.total_cumulative_pitch_m,
               "f_falphaT": t.profile_form_m, "f_HalphaT": t.profile_slope_m, "F_rT": fr},
            **own}


def _sizes(gear: GearSpec, quality_class: int | None, a: ProductionAssumption) -> GearErrorSizes:
    """Tolerances of ``gear`` (:func:`_tolerances`) and their SDs."""
    tol = _tolerances(gear, quality_class)
    n, cos_a = a.sigma_span, math.cos(gear.transverse_pressure_angle_rad)
    on = set(a.components)
    sd = {
        "runout": tol["F_rT"] / (2 * n) if Component.RUNOUT in on else 0.0,
        "cumulative-pitch": cos_a * tol["F_pT"] / (2 * n)
        if Component.CUMULATIVE_PITCH in on else 0.0,
        "single-pitch": cos_a * tol["f_pT"] / (n * math.sqrt(2))
        if Component.SINGLE_PITCH in on else 0.0,
        "profile-slope": tol["f_HalphaT"] / n if Component.PROFILE in on else 0.0,
        "profile-form": tol["f_falphaT"] / (2 * n) if Component.PROFILE in on else 0.0,
        "profile-tooth": a.tooth_slope_share * tol["f_HalphaT"] / n
        if Component.PROFILE_TOOTH in on else 0.0,
    }
    return GearErrorSizes(gear.name, tol, sd)


def _hold(nu: NDArray) -> NDArray:
    nu = np.asarray(nu, float)
    safe = np.where(nu == 0, 1.0, nu)
    return np.where(nu == 0, 1.0 + 0j, (1 - np.exp(-2j * np.pi * safe)) / (2j * np.pi * safe))


def _ramp(nu: NDArray) -> NDArray:
    """``int_0^1 (x - 1/2) exp(-2 pi i nu x) dx`` (a centred ramp of unit rise)."""
    nu = np.asarray(nu, float)
    safe = np.where(nu == 0, 1.0, nu)
    w = 2 * np.pi * safe
    e = np.exp(-1j * w)
    val = 1j * e / w - (1 - e) / w ** 2 - (1 - e) / (2j * w)
    return np.where(nu == 0, 0.0 + 0j, val)


class _Builder:
    """Collects (gear, block key) -> variables and line coefficients."""

    def __init__(self) -> None:
        self.terms: dict[tuple, list] = {}   # key -> list of (unit, mesh, conj, coef, var_id)
        self.real: set[tuple] = set()
        self.nvar: dict[tuple, int] = {}

    def new_var(self, key: tuple) -> int:
        self.nvar[key] = self.nvar.get(key, 0) + 1
        self.terms.setdefault(key, [])
        return self.nvar[key] - 1

    def add(self, key: tuple, unit: int, mesh: int, conj: bool, coef: complex, var: int) -> None:
        self.terms[key].append((unit, mesh, conj, coef, var))


def _gear_terms(b: _Builder, gi: int, gear: GearSpec, size: GearErrorSizes,
                a: ProductionAssumption, den: int) -> None:
    z, M = gear.teeth, a.mesh_harmonics
    K = M * z + z // 2
    unit = gear.speed_ratio * den
    sd = size.sd_m

    def where(k: int) -> tuple[tuple, bool]:
        r = k % z
        if r == 0 or 2 * r == z:
            key = (gi, r)
            b.real.add(key)
            return key, False
        return (gi, min(r, z - r)), r > z - r

    def units(k: int) -> int:
        return int(k * unit)

    def seq(name: str, shape) -> None:
        """A per-tooth i.i.d. sequence of SD sd[name] held with ``shape`` (all orders)."""
        s = sd[name]
        if s == 0:
            return
        ids: dict[tuple, int] = {}
        for k in range(1, K + 1):
            key, cj = where(k)
            if key not in ids:
                ids[key] = b.new_var(key)
            # S_k = sqrt(z) s v (v unit circular, conj for k = -r; real for r = 0, z/2)
            c = complex(2.0 / z * shape(np.array([k / z]))[0] * math.sqrt(z) * s)
            b.add(key, units(k), gear.mesh, cj, np.conj(c) if cj else c, ids[key])

    def circ(k: int, c: float) -> None:
        """A line of its own circular variable, amplitude SD ``c`` (E|a|^2 = c^2)."""
        key, cj = where(k)
        if key in b.real:
            # a circular complex variable as two real ones: c (x + i y) / sqrt(2)
            for f in (1.0, 1j):
                b.add(key, units(k), gear.mesh, False, c * f / math.sqrt(2), b.new_var(key))
        else:
            b.add(key, units(k), gear.mesh, cj, c, b.new_var(key))

    if sd["runout"]:
        circ(1, math.sqrt(2) * sd["runout"])
    if sd["cumulative-pitch"]:
        ks = np.arange(2, 2 + a.cumulative_orders)
        share = (1.0 / ks ** 2) / np.sum(1.0 / ks ** 2)
        for k, w in zip(ks, share):
            if k <= K:
                circ(int(k), math.sqrt(2 * w) * sd["cumulative-pitch"])
    seq("single-pitch", _hold)
    seq("profile-tooth", _ramp)
    if sd["profile-slope"]:
        key = (gi, 0)
        b.real.add(key)
        v = b.new_var(key)
        for m in range(1, M + 1):   # a_{mz} = 2 f_H R(m) = i f_H / (pi m)
            b.add(key, units(m * z), gear.mesh, False, 1j * sd["profile-slope"] / (np.pi * m), v)
    if sd["profile-form"]:
        ms = np.arange(1, M + 1)
        share = (1.0 / ms ** 2) / np.sum(1.0 / ms ** 2)
        for m, w in zip(ms, share):
            circ(int(m * z), math.sqrt(2 * w) * sd["profile-form"])


def build(gears: tuple[GearSpec, ...], quality_class: int | None, a: ProductionAssumption,
          nm: int) -> ProductionModel:
    """The :class:`ProductionModel` of checked inputs (see :func:`.production.production_model`)."""
    sizes = tuple(_sizes(g, quality_class, a) for g in gears)
    den = math.lcm(*(Fraction(g.speed_ratio).denominator for g in gears))
    b = _Builder()
    for gi, (g, s) in enumerate(zip(gears, sizes)):
        _gear_terms(b, gi, g, s, a, den)
    return _assemble(quality_class, a, gears, sizes, nm, den, b)


def _assemble(qc, a, gears, sizes, nm, den, b: _Builder) -> ProductionModel:
    keys = [k for k in b.terms if b.terms[k]]
    units = np.array(sorted({t[0] for k in keys for t in b.terms[k]}), dtype=np.int64)
    pos = {int(u): i for i, u in enumerate(units)}
    # blocks that share a line frequency are merged (union-find)
    parent = {k: k for k in keys}

    def find(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    owner: dict[int, tuple] = {}
    for k in keys:
        for t in b.terms[k]:
            if t[0] in owner:
                parent[find(k)] = find(owner[t[0]])
            else:
                owner[t[0]] = k
    groups: dict[tuple, list] = {}
    for k in keys:
        groups.setdefault(find(k), []).append(k)
    blocks = []
    for members in groups.values():
        circular = len(members) == 1 and members[0] not in b.real
        rows: dict[tuple[int, bool], int] = {}
        entries = []
        offset = 0
        for k in members:
            for unit, mesh, cj, c, var in b.terms[k]:
                if circular:
                    entries.append((pos[unit], cj, mesh, offset + var, c))
                elif k in b.real:
                    entries.append((pos[unit], False, mesh, offset + 2 * var, c))
                else:  # circular variable in a real block: v = (x + i y) / sqrt(2)
                    cc = np.conj(c) if cj else c
                    sign = -1.0 if cj else 1.0
                    entries.append((pos[unit], False, mesh, offset + 2 * var, cc / math.sqrt(2)))
                    entries.append((pos[unit], False, mesh, offset + 2 * var + 1,
                                    sign * 1j * cc / math.sqrt(2)))
            offset += b.nvar[k] if circular else 2 * b.nvar[k]
        for e in entries:
            rows.setdefault((e[0], e[1]), len(rows))
        coef = np.zeros((len(rows), nm, offset), complex)
        for line, cj, mesh, var, c in entries:
            coef[rows[(line, cj)], mesh, var] += c
        if not circular:  # real variables were laid out with stride 2; drop unused columns
            used = np.any(coef != 0, axis=(0, 1))
            coef = coef[:, :, used]
        idx = np.array([r[0] for r in rows], dtype=np.int64)
        cjs = np.array([r[1] for r in rows], dtype=bool)
        blocks.append(LineBlock(circular, idx, cjs, coef))
    return ProductionModel(qc, a, gears, sizes, nm, den, units, tuple(blocks))
