"""``gearmj quality --error-model production``: classes judged by a percentile of a batch.

Every gearbox of a production batch has its own errors, drawn from the tolerances of its
gears' ISO 1328 classes; the RMS of an output is then a random variable across the batch,
whose law (a generalised chi-square) is exact.  ``--class`` prints that law's mean, SD and
percentiles; ``--limit`` with ``--percentile`` finds the loosest class whose percentile meets
the limit.  The packaged pair, or any train with ``--train`` (each gear with an ``iso_class``
of its own keeps it; ``--class`` and the class search apply to the others).  ``--dof`` names
any DOF or force.
"""

from __future__ import annotations

import argparse

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import own_tolerance_map
from gearmj.analytic.population.distribution import population
from gearmj.analytic.quality.percentile import required_class_by_percentile

from gearmj.io.output import dumps, format_table
from gearmj.cli.production_options import assumption_from, production_from, production_target

__all__ = ["quality_by_percentile"]


def _refuse(args: argparse.Namespace) -> None:
    """Options that the production quality branch would otherwise ignore."""
    if args.psd_file is not None:
        raise InputError("--psd-file does not apply to --error-model production")
    if args.confirm:
        raise InputError("--confirm does not apply to --error-model production "
                         "(use gearmj mc --error-model production)")
    if args.speed_rpm is None:
        raise InputError("--error-model production needs --speed-rpm S (driving gear, rpm)")
    if args.limit is None and args.percentile is not None:
        raise InputError(f"--percentile {args.percentile:g} goes with --limit; with --class "
                         "every percentile (50, 90, 95, 99) is printed")
    if args.scheduler is not None:
        raise InputError("--scheduler: the production quality class is exact (no Monte "
                         "Carlo runs); use gearmj mc --error-model production --scheduler")


def quality_by_percentile(args: argparse.Namespace) -> int:
    """Run ``gearmj quality --error-model production``; returns the exit status.

    Raises
    ------
    InputError
        For an option this analysis would ignore, a missing ``--speed-rpm`` or
        ``--percentile``, an unknown output, or a bad model.
    """
    _refuse(args)
    choice, gears = production_target(args)
    system, forces = choice.system, choice.forces
    names = tuple(system.dofs) + tuple(forces.names)
    dof = args.dof or system.dofs[0]
    if dof not in names:
        raise InputError(f"unknown output {dof!r}; choose from {', '.join(names)}")
    if args.limit is None:   # --class: the distribution of one class
        out = _law(args, gears, system, forces, args.quality_class)
        out.update(choice.source_keys())
        if args.json:
            print(dumps(out))
            return 0
        print(f"{out['assumption']}; {args.speed_rpm:g} rpm")
        _print_law(out)
        return 0
    if args.dof is None:
        raise InputError(f"--limit needs --dof NAME (e.g. --dof {system.dofs[0]})")
    if args.percentile is None:
        raise InputError("--error-model production --limit needs --percentile P (e.g. 95)")
    res = required_class_by_percentile(gears, system, dof=args.dof, limit=args.limit,
                                       percentile=args.percentile, speed_rpm=args.speed_rpm,
                                       assumption=assumption_from(args), outputs=forces)
    out = {"error_model": "production", "assumption": res.assumption, "dof": res.dof,
           "limit": res.limit, "percentile": res.percentile, "speed_rpm": res.speed_rpm,
           "required_class": res.required_class,
           "exceedance": {str(c): p for c, p in res.exceedance().items()},
           "classes": [{"class": r.quality_class, "percentile_rms": r.percentile_rms,
                        "mean_rms": r.mean_rms, "exceedance": r.exceedance} for r in res.rows],
           "exact": "generalised chi-square of each class, no sampling"}
    fixed = {g.name: g.quality_class for g in gears if g.quality_class is not None}
    if fixed:
        out["fixed_gear_classes"] = fixed
    own = own_tolerance_map(gears)
    if own:
        out["own_tolerances_m"] = own
    # every output's law at the answer (the tightest class when none meets the limit)
    at = res.required_class if res.required_class is not None else min(
        r.quality_class for r in res.rows)
    law = _law(args, gears, system, forces, at)
    out["outputs_at_class"] = {"class": at, **{k: law[k] for k in (
        "gear_classes", "mean_rms", "sd_rms", "percentiles", "units")}}
    out.update(choice.source_keys())
    if args.json:
        print(dumps(out))
        return 0
    p = f"p{res.percentile:g}"
    print(f"{res.assumption}; {res.speed_rpm:g} rpm")
    print(format_table(["class", f"{p} rms {dof}", f"mean rms {dof}", f"P(rms > {res.limit:g})"],
                       [[r.quality_class, r.percentile_rms, r.mean_rms, r.exceedance]
                        for r in res.rows]))
    if res.required_class is None:
        print(f"\nno class keeps {p} of rms({dof}) within {res.limit:g}")
    else:
        ex = ", ".join(f"class {c}: {100 * v:.3g} %" for c, v in res.exceedance().items())
        print(f"\nloosest class with {p} of rms({dof}) <= {res.limit:g}: {res.required_class} "
              f"(exceedance {ex})")
    print(f"\nevery output at class {at}:")
    _print_law(out["outputs_at_class"])
    return 0


def _law(args: argparse.Namespace, gears, system, forces, quality_class: int | None) -> dict:
    """The exact law of every output at ``--speed-rpm`` for ``quality_class``, as JSON."""
    model = production_from(args, gears, quality_class)
    st = population(model, system, [args.speed_rpm], outputs=forces)
    own = model.own_tolerances()
    return {
        "error_model": "production", "assumption": st.assumption,
        "class": quality_class, "gear_classes": model.gear_classes(),
        **({"own_tolerances_m": own} if own else {}),
        "speed_rpm": args.speed_rpm,
        "mesh_frequency_hz": float(st.mesh_frequency_hz[0]),
        "meshes": {m: {"mesh_frequency_hz": float(st.mesh_frequencies_hz[0, i])}
                   for i, m in enumerate(st.mesh_names)},
        "mean_rms": dict(zip(st.names, st.mean_rms[0].tolist())),
        "sd_rms": dict(zip(st.names, st.sd_rms[0].tolist())),
        "percentiles": {d: {f"p{p:g}": float(v[0, j]) for p, v in st.percentiles.items()}
                        for j, d in enumerate(st.names)},
        "units": dict(zip(st.names, st.units))}


def _print_law(law: dict) -> None:
    names = list(law["mean_rms"])
    pct = list(next(iter(law["percentiles"].values())))
    print(format_table(["output", "mean rms", "sd rms", *pct],
                       [[d, law["mean_rms"][d], law["sd_rms"][d],
                         *law["percentiles"][d].values()] for d in names]))
