"""Errors as real gears have them: lines at the shaft orders, random from gear to gear.

A gear's deviations are cut into it once, so the transmission error (TE) it causes repeats
every revolution of that gear.  Along the line of action (LOA) the TE of gear ``g`` is
``e_g(theta) = Re sum_k a_k exp(i k theta)`` with ``theta`` its shaft angle and ``k = 1..K``
its orders.  What varies over a production batch is the gear: the ``a_k`` are random.  This
module builds that random model from the ISO 1328 tolerances of one class.

Components (:class:`Component`) and their sizes, each an SD along the LOA [m]
----------------------------------------------------------------------------
The sizing rule is an assumption (:class:`ProductionAssumption`): a tolerance is the width of
``+-n`` standard deviations of production (``n = 3`` by default).  A *range* tolerance
(``F_pT``, ``f_falphaT``, runout ``F_rT``) is ``2 n`` SD wide; a *plus-minus* tolerance
(``f_pT``, ``f_HalphaT``) is ``n`` SD.

* runout: the tooth centre is offset from the axis by a random isotropic vector whose
  Cartesian components have SD ``F_rT / (2 n)``.  Order 1 only.
* cumulative pitch: a smooth random function round the gear, orders ``2 .. 1 + n_c`` with
  variance shares ``~ 1/k^2``; its SD at a point is ``F_pT / (2 n)`` along the reference arc.
* single pitch: every tooth ``i`` sits at a random angular position, independent from tooth to
  tooth (SD ``sigma_p``); the pitch deviation (difference of neighbours) then has SD
  ``sqrt(2) sigma_p = f_pT / n``.  The TE holds tooth ``i``'s value while it is in mesh (a
  sample-and-hold of the tooth sequence), so it has lines at *every* order.
* profile, the same on every tooth: a slope deviation (real, SD ``f_HalphaT / n``), which
  makes a ramp over each tooth's mesh period, and a form deviation (random lines at the mesh
  harmonics ``m z``, ``m = 1..M``, shares ``~ 1/m^2``, SD ``f_falphaT / (2 n)``).
* profile, per tooth: the slope deviation also scatters from tooth to tooth, independently,
  with SD ``share * f_HalphaT / n`` (``share`` = ``tooth_slope_share``, default 0.5).

Projection onto the line of action (spur gear, transverse plane).  The base circle carries
the involutes, and the LOA is tangent to both base circles.  (i) A centre offset ``e``
moves the base circle; only its component along the LOA moves the contact point along the
LOA (a shift across the LOA slides the tangent line but, for involutes, leaves the contact
position along it unchanged to first order).  As the offset rotates with the gear, the TE is
``|e| cos(theta + phi)``: a line at order 1 of amplitude ``|e|``.  A ball probe in the tooth
spaces moves radially by ``+-|e|``, so the radial runout of a purely eccentric gear is
``F_r = 2 |e|``.  (ii) Pitch deviations are arcs on the reference circle (radius ``r``); an
angular deviation ``d phi`` moves the flank by ``r_b d phi = r cos(alpha) d phi`` along the
LOA, so pitch deviations are multiplied by ``cos(alpha)``.  (iii) Profile deviations are
measured normal to the involute in the transverse plane, which is the LOA direction: factor
1.  These are the standard geometric results of gear metrology and TE analysis (J. D. Smith,
*Gear Noise and Vibration*, 2nd ed., Marcel Dekker 2003, ch. 2 and 4; ISO/TR 10064-2 on
runout and eccentricity).  Profile errors enter the TE unchanged: one pair in contact and
rigid teeth (load sharing with a contact ratio above 1 would reduce them; leaving it out
errs on the safe side).

Tolerances.  Pitch and profile tolerances are ISO 1328-1:2013 (:mod:`.iso1328`).  ISO
1328-1:2013 has no runout tolerance; runout is the subject of ISO 1328-2 (the 1997 edition,
annex B, "allowable values of runout"), whose class-5 value is ``0.8`` times its total
cumulative pitch formula: ``F_r = 0.24 m + 1.0 sqrt(d) + 5.6`` [um; ``m``, ``d`` in mm],
stepped by ``sqrt(2)`` per class and rounded as the other tolerances.

Line algebra.  Tooth ``i`` (of ``z``) occupies ``[2 pi i / z, 2 pi (i + 1) / z)``.  A per-tooth
sequence ``s_i`` held with shape ``h`` over each tooth gives ``a_k = (2 / z) H(k / z) S_k``
with ``S_k = sum_i s_i exp(-2 pi i k i / z)``; ``H(nu) = int_0^1 shape(x) exp(-2 pi i nu x) dx``
(hold: ``(1 - exp(-2 pi i nu)) / (2 pi i nu)``, zero at the mesh harmonics; centred ramp of
unit rise: ``R(m) = i / (2 pi m)`` at integer ``m``).  ``S_k`` depends only on the residue
``r = k mod z``, and ``S_{z - r} = conj(S_r)``; for i.i.d. Gaussian ``s_i`` the ``S_r``,
``0 < r < z/2``, are independent circular complex Gaussians.  So the lines of one gear fall
into independent *blocks*, one per residue pair ``{r, z - r}``, each depending on a few
random variables only; :mod:`.population` exploits this.
"""

from __future__ import annotations

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import GearSpec, pair_gears
from gearmj.analytic.excitation.iso1328 import CLASS_RANGE
from gearmj.analytic.excitation.linemodel import (Component, GearErrorSizes, LineBlock,
                                                  ProductionAssumption, ProductionModel,
                                                  runout_tolerance_m)
from gearmj.analytic.excitation.lines import build

__all__ = ["Component", "ProductionAssumption", "GearSpec", "GearErrorSizes", "LineBlock",
           "ProductionModel", "production_model", "runout_tolerance_m", "pair_gears"]


def production_model(gears: tuple[GearSpec, ...], quality_class: int | None, *,
                     assumption: ProductionAssumption | None = None,
                     n_mesh: int | None = None) -> ProductionModel:
    """Build the random line model of ``gears`` for ``quality_class``.

    Parameters
    ----------
    gears : tuple of GearSpec
        The gears (e.g. :func:`pair_gears`, or
        :func:`gearmj.analytic.excitation.gearspeeds.train_gear_specs`).
    quality_class : int or None
        ISO 1328 flank tolerance class, 1 to 11, of every gear without a class of its own
        (None only when each gear has one).
    assumption : ProductionAssumption, optional
        Sizing rule and extent (default :class:`ProductionAssumption()`).
    n_mesh : int, optional
        Number of meshes (default ``1 + max(gear.mesh)``).

    Returns
    -------
    ProductionModel

    Raises
    ------
    InputError
        For a class outside 1-11, no class for a gear, or a gear outside the ISO
        1328-1:2013 ranges.
    """
    lo, hi = CLASS_RANGE
    if not gears:
        raise InputError("the production model needs at least one gear")
    for c in (quality_class, *(g.quality_class for g in gears)):
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, np.integer))
                              or not lo <= c <= hi):
            raise InputError(f"quality class {c!r} is not allowed; use a whole number {lo} "
                             f"to {hi}")
    bare = [g.name for g in gears if g.takes_model_class]
    if quality_class is None and bare:
        raise InputError(f"gear {bare[0]} has no ISO 1328 class: give --class A (1-11), or "
                         "iso_class or all five tolerances in its [[gear]] table")
    a = assumption or ProductionAssumption()
    nm = n_mesh if n_mesh is not None else 1 + max(g.mesh for g in gears)
    if any(not 0 <= g.mesh < nm for g in gears):
        raise InputError(f"a gear's mesh index lies outside 0..{nm - 1}")
    return build(tuple(gears), None if quality_class is None else int(quality_class), a, nm)
