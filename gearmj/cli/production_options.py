"""Command-line options of the production error model, shared by runup, quality and mc.

The model is the pair's or a train's (``--train``): the gears come from
:func:`gearmj.analytic.excitation.production.pair_gears` or
:func:`gearmj.analytic.excitation.gearspeeds.train_gear_specs`, and everything after that is
one path.
"""

from __future__ import annotations

import argparse

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import gear_specs
from gearmj.analytic.excitation.production import (Component, GearSpec, ProductionAssumption,
                                                   ProductionModel, production_model)

from gearmj.cli.model_option import ModelChoice, model_from

__all__ = ["ERROR_MODELS", "add_production_options", "assumption_from", "production_target",
           "production_from", "refuse_stationary_options"]

ERROR_MODELS = ("stationary", "production")


def add_production_options(p: argparse.ArgumentParser, *, with_class: bool = True) -> None:
    """``--class`` (optional) and the sizing options of the production model."""
    g = p.add_argument_group("production error model (ISO 1328 class, lines at the shaft orders)")
    if with_class:
        g.add_argument("--class", dest="quality_class", type=int, default=None,
                       help="ISO 1328 flank tolerance class (1-11) of every gear without an "
                            "iso_class of its own")
    g.add_argument("--sigma-span", type=float, default=3.0,
                   help="a tolerance spans +-N SD of production (default 3)")
    g.add_argument("--mesh-harmonics", type=int, default=3,
                   help="mesh harmonics of the line model (default 3)")
    g.add_argument("--components", default="all",
                   help="comma-separated: runout, cumulative-pitch, single-pitch, profile, "
                        "profile-tooth (default all)")
    g.add_argument("--tooth-slope-share", type=float, default=0.5,
                   help="tooth-to-tooth profile slope scatter / slope SD (default 0.5)")


def assumption_from(args: argparse.Namespace) -> ProductionAssumption:
    """The :class:`ProductionAssumption` the options describe."""
    return ProductionAssumption(sigma_span=args.sigma_span, mesh_harmonics=args.mesh_harmonics,
                                tooth_slope_share=args.tooth_slope_share,
                                components=Component.parse(args.components))


def production_target(args: argparse.Namespace) -> tuple[ModelChoice, tuple[GearSpec, ...]]:
    """The model (``--train`` or the pair) and its gears, each with its speed and mesh.

    Raises
    ------
    InputError
        For a bad model, or a train gear without the tooth size its tolerances need.
    """
    choice = model_from(args)
    return choice, gear_specs(choice.description)


def production_from(args: argparse.Namespace, gears: tuple[GearSpec, ...],
                    quality_class: int | None) -> ProductionModel:
    """The production model of ``gears``: ``quality_class`` for every gear without its own.

    Raises
    ------
    InputError
        When a gear has no class, or ``--class`` is given but every gear has its own
        ``iso_class`` (it would change nothing).
    """
    if quality_class is not None and not any(g.takes_model_class for g in gears):
        raise InputError(f"--class {quality_class}: every gear has its own iso_class or "
                         "tolerances, so it would change nothing; leave it out")
    return production_model(gears, quality_class, assumption=assumption_from(args))


def refuse_stationary_options(args: argparse.Namespace) -> None:
    """Refuse, one line each, the options of ``gearmj mc``'s stationary and loaded runs that
    its production check would otherwise ignore.

    Raises
    ------
    InputError
        Naming the first such option.
    """
    for name in ("error_sd", "psd_level", "psd_file", "psd_reading", "band", "duration",
                 "transient"):
        if getattr(args, name, None) is not None:
            flag = "--" + name.replace("_", "-")
            raise InputError(f"{flag} does not apply to --error-model production "
                             "(the gearbox model sets the error; use --periods)")
    if args.mesh_stiffness is not None or args.backlash is not None or args.input_torque != 0.0 \
            or args.load_torque is not None:
        raise InputError("the loaded options (--mesh-stiffness, --input-torque, --load-torque, "
                         "--backlash) do not combine with --error-model production")
    if args.start is not None and args.start != "stationary":
        raise InputError(f"--start {args.start}: the production check starts every gearbox on "
                         "its own stationary state (its window law assumes it)")
    if not args.control_variate:
        raise InputError("--no-control-variate applies to loaded runs only; the production "
                         "check has no control variate")
    if args.bias_bound is not None:
        raise InputError("--bias-bound does not apply to --error-model production: its step "
                         "divides every mesh period exactly; set it with --timestep")
