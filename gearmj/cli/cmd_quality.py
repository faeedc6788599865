"""``gearmj quality``: vibration against ISO 1328 quality class, and the class a limit needs.

The stationary error model (the paper's band-limited error, its SD set by the class) runs here,
on the packaged pair or on a ``--train`` description through one table
(:func:`gearmj.analytic.quality.permesh.quality_table`: every mesh at the SD of its own
driving gear's class, independent errors; every DOF and force, and ``--dof`` names either).
``--confirm CLASS`` checks a class with a MuJoCo ensemble of the same model.  The production
error model (classes judged by a percentile of a batch of gearboxes) is
:mod:`gearmj.cli.quality_percentile`.
"""

from __future__ import annotations

import argparse

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.iso1328 import Tolerance
from gearmj.analytic.excitation.spectra import PsdReading, read_psd_csv
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_mean_square
from gearmj.analytic.quality.permesh import drivers_of, equivalent_class, quality_table
from gearmj.analytic.quality.stationary import ClassMapping, Mapping, required_class

from gearmj.cli.model_option import add_train_option, model_from
from gearmj.cli.options import add_param_options
from gearmj.cli.production_options import ERROR_MODELS, add_production_options
from gearmj.cli.scheduler import add_scheduler_options, executor_from
from gearmj.io.output import dumps, format_table

__all__ = ["register"]


def register(sub) -> None:
    """Add ``gearmj quality``."""
    p = sub.add_parser("quality",
                       help="vibration against ISO 1328 quality classes, or the class a limit "
                            "needs")
    add_param_options(p)
    add_train_option(p)
    # stationary-model options default to None, so that the production branch can refuse
    # them when given (they would be ignored there); _STATIONARY_DEFAULTS fills them in
    p.add_argument("--mapping", choices=[m.value for m in Mapping], default=None,
                   help="class-to-error-SD assumption (default iso-step)")
    p.add_argument("--anchor-class", type=int, default=None, help="iso-step anchor class (7)")
    p.add_argument("--anchor-sd", type=float, default=None, help="iso-step anchor SD [m] (1e-6)")
    p.add_argument("--tolerance", choices=[t.value for t in Tolerance], default=None,
                   help="fraction: which tolerance (default total-profile)")
    p.add_argument("--fraction-k", type=float, default=None,
                   help="fraction: SD = tol / k (default 6)")
    p.add_argument("--band", nargs=2, type=float, default=None, metavar=("F_LO", "F_HI"),
                   help="error band [Hz] of the class SDs (default 0 200); not with "
                        "--psd-file, whose table sets its own band")
    p.add_argument("--psd-reading", choices=[r.value for r in PsdReading], default=None,
                   help="SD-to-level convention (default two-sided)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--class", dest="quality_class", type=int, help="one class (1-11)")
    g.add_argument("--limit", type=float, help="RMS limit of --dof (SI: m or rad)")
    g.add_argument("--psd-file", help="measured error PSD (CSV): report its equivalent class")
    p.add_argument("--dof", default=None,
                   help="DOF of the limit (e.g. y1); with --train also a force, e.g. "
                        "F_bearing_g3")
    p.add_argument("--confirm", type=int, action="append", default=[], metavar="CLASS",
                   help="also run a MuJoCo Monte Carlo check at this class (repeatable)")
    p.add_argument("--rollouts", type=int, default=8, help="rollouts per --confirm check")
    p.add_argument("--duration", type=float, default=1.0, help="seconds per rollout [s]")
    p.add_argument("--seed", type=int, default=0, help="root seed of the checks")
    p.add_argument("--error-model", choices=ERROR_MODELS, default="stationary",
                   help="stationary (the paper's band-limited error, default) or production "
                        "(lines at the shaft orders, random from gearbox to gearbox)")
    p.add_argument("--percentile", type=float, default=None,
                   help="production: percent of gearboxes that must meet --limit (e.g. 95)")
    p.add_argument("--speed-rpm", type=float, default=None,
                   help="production: driving-gear speed [rpm]")
    add_production_options(p, with_class=False)
    add_scheduler_options(p)
    p.set_defaults(run=_quality)


#: the stationary model's options and their defaults (``None`` in the parser)
_STATIONARY_DEFAULTS = {"mapping": "iso-step", "anchor_class": 7, "anchor_sd": 1e-6,
                        "tolerance": Tolerance.TOTAL_PROFILE.value, "fraction_k": 6.0,
                        "band": None, "psd_reading": PsdReading.TWO_SIDED.value}


def _quality(args: argparse.Namespace) -> int:
    if args.error_model == "production":   # the pair or a train (--train)
        from gearmj.cli.quality_percentile import quality_by_percentile

        given = [k for k in _STATIONARY_DEFAULTS if getattr(args, k) is not None]
        if given:
            flags = ", ".join("--" + k.replace("_", "-") for k in given)
            raise InputError(f"{flags}: option of the stationary error model; "
                             "--error-model production sizes its lines from the class itself")
        return quality_by_percentile(args)
    for k, v in _STATIONARY_DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.percentile is not None or args.speed_rpm is not None:
        raise InputError("--percentile and --speed-rpm need --error-model production")
    mapping = ClassMapping(Mapping(args.mapping), anchor_class=args.anchor_class,
                           anchor_sd_m=args.anchor_sd, tolerance=Tolerance(args.tolerance),
                           k=args.fraction_k)
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: must be >= 0")
    if args.psd_file is not None and args.band is not None:
        raise InputError("--band does not apply to --psd-file (the table sets the band)")
    band = tuple(args.band) if args.band is not None else (0.0, 200.0)
    reading = PsdReading(args.psd_reading)
    return _table(args, mapping, band, reading)


def _unit(name: str) -> str:
    return "N" if name.startswith("F_") else ("m" if name.startswith("y") else "rad")


def _table(args: argparse.Namespace, mapping: ClassMapping,
           band: tuple[float, float], reading: PsdReading) -> int:
    """The class table of the model (the packaged pair, or ``--train``): every mesh at its
    class's SD, every DOF and force.

    Raises
    ------
    InputError
        For bad parameters or a bad description, ``--params`` with ``--train``, a mapping
        the description cannot support, or an unknown ``--dof``.
    """
    choice = model_from(args)
    system = choice.system
    drivers = drivers_of(choice.description, mapping)
    res = quality_table(system, choice.forces, drivers, mapping=mapping, band_hz=band,
                        reading=reading)
    table = res.table
    outputs = list(table.rms_per_m)
    if args.dof is not None and args.dof not in outputs:
        raise InputError(f"unknown DOF or force {args.dof!r}; choose from {', '.join(outputs)}")

    def sd(value: float) -> float | None:
        return None if value != value else value  # NaN (meshes differ) -> null

    out: dict = {"mapping": mapping.kind.value, "assumption": mapping.describe(),
                 "applies_to": "every mesh, independent errors", "band_hz": list(table.band_hz),
                 "dofs": list(system.dofs), "forces": list(choice.forces.names),
                 "classes": [{"class": r.quality_class, "error_sd": sd(r.error_sd_m),
                              "error_sd_by_mesh": m, "rms": r.rms}
                             for r, m in zip(table.rows, res.error_sd_by_mesh)]}
    if args.limit is not None:
        if args.dof is None:
            raise InputError(f"--limit needs --dof NAME (e.g. --dof {outputs[0]})")
        table = required_class(table, dof=args.dof, limit=args.limit)
        out.update(dof=args.dof, limit=args.limit, required_class=table.required_class,
                   margin=table.margin, rms_at_required=table.rms_at_required,
                   exact=("linear in the error SD: every class is exact, no search"
                          if system.n_mesh == 1 else
                          "linear in each mesh's error variance: every class is exact, no "
                          "search"))
    elif args.quality_class is not None:
        row = table.row(args.quality_class)
        out.update(**{"class": row.quality_class, "error_sd": sd(row.error_sd_m),
                      "error_sd_by_mesh": res.error_sd_of(row.quality_class), "rms": row.rms})
    else:
        spectrum = read_psd_csv(args.psd_file)
        measured_sd, cls = equivalent_class(spectrum, mapping, drivers)
        dofs = mean_square(system, spectrum)
        forces = output_mean_square(system, choice.forces, spectrum)
        out.update(measured_error_sd=measured_sd, equivalent_class=cls,
                   measured_rms={**dict(zip(dofs.dofs, map(float, dofs.rms))),
                                 **dict(zip(forces.names, map(float, forces.rms)))})
    if args.confirm:
        out["mc_confirmation"] = _confirm(args, table, res.error_sd_of, band, reading,
                                          model=choice.description,
                                          forces=choice.forces)
    if args.json:
        print(dumps(out))
        return 0
    name = args.dof or outputs[0]
    scale, unit = (1.0, "N") if _unit(name) == "N" else (1e6, "u" + _unit(name))
    print(f"assumption: {mapping.describe()}, on every mesh; band {band[0]:g}-{band[1]:g} Hz")
    header = ["class", *(f"{m} SD [um]" for m in res.mesh_names), f"rms {name} [{unit}]"]
    print(format_table(header, [[r.quality_class, *(v * 1e6 for v in m.values()),
                                 r.rms[name] * scale]
                                for r, m in zip(table.rows, res.error_sd_by_mesh)]))
    if args.limit is not None:
        if table.required_class is None:
            print(f"\nno class meets rms({name}) <= {args.limit:g}")
        else:
            print(f"\nloosest class meeting rms({name}) <= {args.limit:g}: "
                  f"{table.required_class} (rms {table.rms_at_required:.4g}, margin "
                  f"{100 * table.margin:.1f} %)")
    for chk in out.get("mc_confirmation", []):
        zs = chk["z_mean_square"]
        worst = max(zs, key=lambda k: abs(zs[k])) if zs else None
        lo, hi = chk["mc_rms_ci95"][name]
        print(f"MuJoCo check, class {chk['class']}: {chk['rollouts']} rollouts x "
              f"{chk['duration']:g} s; rms({name}) {chk['mc_rms'][name]:.4g} [{lo:.4g}, "
              f"{hi:.4g}] vs analytic {chk['analytic_rms'][name]:.4g}; largest |z| of the "
              "mean square " + (f"{abs(zs[worst]):.2f} ({worst})" if worst else "n/a (one rollout)"))
    if args.psd_file and args.limit is None and args.quality_class is None:
        print(f"\nmeasured error SD {out['measured_error_sd'] * 1e6:.4g} um on every mesh -> "
              f"meets class {out['equivalent_class']}; rms({name}) from the measured PSD "
              f"{out['measured_rms'][name]:.4g}")
    return 0


def _confirm(args: argparse.Namespace, table, error_sd_of, band: tuple[float, float],
             reading: PsdReading, *, model, forces) -> list[dict]:
    """MuJoCo ensembles at the ``--confirm`` classes against the analytic RMS of each output.

    Every class is one plan (each mesh driven at its own error SD of that class, white over
    ``band``); all are submitted together.  The step is the bias-bounded one of
    :func:`gearmj.cli.mcrun.auto_timestep` where every mesh has the same spectrum, else the
    10 us default.

    Parameters
    ----------
    table : QualityTable
        The analytic table: ``table.row(c).rms`` holds the reference of every DOF and
        force.
    error_sd_of : callable
        ``error_sd_of(c) -> {mesh: SD [m]}`` of class ``c``, in mesh order.
    band : tuple of float
        Error band [Hz].
    reading : PsdReading
        SD-to-level convention.
    model : GearParams or Train
        The description: the packaged pair's parameters or a ``--train`` description.
    forces : OutputMap
        Its bearing and mesh force outputs.

    Returns
    -------
    list of dict
        One JSON entry per class: its SD (``error_sd``, shared by the meshes or null, and
        ``error_sd_by_mesh``), seed, step, the MC RMS with its 95 % interval, the analytic RMS and the
        ``z`` of every mean square.
    """
    import numpy as np

    from gearmj.analytic.excitation.spectra import band_limited_white
    from gearmj.cli.mcrun import auto_timestep
    from gearmj.sim.runner import run_plans
    from gearmj.model.template import Integrator
    from gearmj.sim.bias import DEFAULT_BIAS_BOUND
    from gearmj.sim.ensemble import MonteCarloConfig, plan_ensemble
    from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
    from gearmj.sim.strategies import compiled_linear
    from gearmj.sim.results import summarise

    compiled, system = compiled_linear(model, DEFAULT_TIMESTEP_S, Integrator.RK4)
    plans, rows, seeds, steps = [], [], [], []
    for c in args.confirm:  # every class is one plan; all are submitted together
        row = table.row(c)
        sds = error_sd_of(c)
        spectra = [band_limited_white(*band, sd_m=sd, reading=reading) for sd in sds.values()]
        seed = int(np.random.SeedSequence([args.seed, c]).generate_state(1)[0])
        dt = (auto_timestep(compiled, system, spectra[0], Integrator.RK4,
                            bound=DEFAULT_BIAS_BOUND)
              if len(set(sds.values())) == 1 else DEFAULT_TIMESTEP_S)
        cfg = MonteCarloConfig(rollouts=args.rollouts, duration_s=args.duration, seed=seed,
                               timestep_s=dt)
        plans.append(plan_ensemble(spectra, cfg, model=model, outputs=forces))
        rows.append(row)
        seeds.append(seed)
        steps.append(dt)
    with executor_from(args) as executor:
        runs = run_plans(plans, executor=executor)
    out = []
    for c, row, seed, dt, run in zip(args.confirm, rows, seeds, steps, runs):
        dofs = {d: row.rms[d] for d in run.dofs}
        outs = {f: row.rms[f] for f in getattr(run, "forces", ()) if f in row.rms}
        r = summarise(run, analytic_rms=dofs, analytic_force_rms=outs or None)
        shared = row.error_sd_m
        sd = {"error_sd": None if shared != shared else shared,  # NaN: the meshes differ
              "error_sd_by_mesh": error_sd_of(c)}
        out.append({"class": c, **sd, "seed": seed, "timestep": dt,
                    "rollouts": args.rollouts, "duration": args.duration,
                    "mc_rms": {**{d: r.rms[d].value for d in r.dofs},
                               **{f: r.force_rms[f].value for f in outs}},
                    "mc_rms_ci95": {**{d: [r.rms[d].lo, r.rms[d].hi] for d in r.dofs},
                                    **{f: [r.force_rms[f].lo, r.force_rms[f].hi]
                                       for f in outs}},
                    "analytic_rms": {**dofs, **outs},
                    "z_mean_square": {**r.z_scores(),
                                      **(r.force_z_scores() if outs else {})}})
    return out
