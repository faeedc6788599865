"""``gearmj mc --error-model production``: one gearbox a rollout, against the exact law.

Each rollout is a different gearbox of the batch, its line errors drawn from its gears'
tolerances (:func:`gearmj.sim.batchcheck.run_production`); the percentiles of every output's
RMS over the batch are compared with the exact generalised chi-square law, each with its 99 %
interval, and a KS test.  The packaged pair, or any train with ``--train``: every DOF and
every bearing and mesh force.
"""

from __future__ import annotations

import argparse

from gearmj.analytic.errors import InputError

from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.model.template import Integrator
from gearmj.io.output import check_writable_dir, dumps, format_table, write_json_into
from gearmj.sim.batchcheck import PERCENTS, run_production
from gearmj.cli.production_options import (production_from, production_target,
                                           refuse_stationary_options)
from gearmj.cli.mcrun import integrator_from, say_interrupted
from gearmj.cli.scheduler import executor_from
from gearmj.io.progress import ProgressBar

__all__ = ["mc_batch"]


def mc_batch(args: argparse.Namespace) -> int:
    """Run ``gearmj mc --error-model production``; returns the exit status.

    Raises
    ------
    InputError
        For an option of the stationary or loaded runs, a bad seed or integrator, a gear
        left without a class, or a bad model.
    """
    refuse_stationary_options(args)
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: must be >= 0")
    integrator = integrator_from(args)
    if integrator in (Integrator.IMPLICIT, Integrator.IMPLICITFAST):
        raise InputError(f"--integrator {integrator.value}: the production check starts every "
                         "gearbox on its stationary state, which the implicit integrators "
                         "let drift (docs/integrator.md); use RK4 or Euler")
    if args.out:
        check_writable_dir(args.out)  # fail now, not after the ensemble
    choice, gears = production_target(args)
    if args.quality_class is None and any(g.takes_model_class for g in gears):
        raise InputError("--error-model production needs --class A (1-11) for the gears "
                         "without an iso_class (or all five tolerances) of their own")
    model = production_from(args, gears, args.quality_class)
    target = choice.description
    bar = ProgressBar("gearmj mc", enabled=not args.quiet)
    with executor_from(args) as executor:
        check = run_production(model, args.speed_rpm, target, rollouts=args.rollouts,
                               seed=args.seed, periods=args.periods,
                               max_timestep_s=args.timestep or DEFAULT_TIMESTEP_S,
                               threads=args.threads, chunk_steps=args.chunk,
                               integrator=integrator, outputs=choice.forces, progress=bar,
                               executor=executor)
    say_interrupted(check.run, requested=args.rollouts)
    data = check.to_json()
    data.update(choice.source_keys())
    write_json_into(data, args.out, "mc_production.json")
    if args.json:
        print(dumps(data))
        return 130 if check.run.interrupted else 0
    rows = []
    for d in check.dofs:
        pc = data["percentiles"][d]
        for p in PERCENTS:
            k = f"p{p:g}"
            lo, hi = pc["mc_ci99"][k]
            rows.append([d, k, pc["analytic"][k], pc["mc"][k], lo, hi])
    print(f"{check.speed_rpm:g} rpm; {check.analytic.assumption}")
    print(format_table(["output", "percentile", "analytic rms", "mc rms", "mc lo99", "mc hi99"],
                       rows))
    ks = ", ".join(f"{d} {v:.3g}" for d, v in data["ks_pvalue"].items())
    print(f"\nKS p-values ({data['window']['law']}): {ks}")
    print(f"{check.run.completed} gearboxes x {check.run.n_steps} steps "
          f"({data['duration_s']:.6g} s), dt {data['timestep_s']:.6g} s, "
          f"{check.run.steps_per_second:,.0f} steps/s")
    return 130 if check.run.interrupted else 0
