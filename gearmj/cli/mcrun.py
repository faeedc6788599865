"""What every Monte Carlo run of the command line shares: wall-time notices, interrupts,
writing, the integrator, the configuration and the step.

``gearmj mc`` (with its loaded and production ensembles, :mod:`gearmj.cli.mc_loaded` and
:mod:`gearmj.cli.mc_batch`) and ``gearmj quality --confirm`` take these from here, so no
command module imports another.
"""

from __future__ import annotations

import argparse
import sys

from gearmj.analytic.errors import InputError
from gearmj.model.template import Integrator
from gearmj.sim.ensemble import MonteCarloConfig, Start
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.sim.results import write_result

__all__ = ["estimated_wall_s", "wall_time_notice", "say_interrupted", "keep_and_write",
           "auto_timestep", "integrator_from", "ensemble_config"]


#: rough MuJoCo steps per second and thread for the pair (benchmarks/BENCHMARKS.md: RK4
#: 150-190 k steps/s on 2 threads; Euler and the implicit ones about 3 times as fast)
_STEPS_PER_S_PER_THREAD = {Integrator.RK4: 8.0e4}
_OTHER_STEPS_PER_S_PER_THREAD = 2.0e5


def estimated_wall_s(config: MonteCarloConfig) -> float:
    """Rough wall time of an ensemble [s] from the benchmarked throughput (a busy machine is
    slower)."""
    rate = _STEPS_PER_S_PER_THREAD.get(config.integrator, _OTHER_STEPS_PER_S_PER_THREAD)
    steps = config.rollouts * round(config.duration_s / config.timestep_s)
    return steps / (rate * min(config.n_threads, config.rollouts))


def wall_time_notice(config: MonteCarloConfig, *, over_s: float = 60.0) -> str | None:
    """The line printed before a run estimated to take longer than ``over_s`` seconds."""
    est = estimated_wall_s(config)
    if est <= over_s:
        return None
    if est < 3600:
        when = f"{est / 60:.0f} min"
    elif est < 86400 * 2:
        when = f"{est / 3600:.1f} h"
    else:
        days = est / 86400
        when = f"{days / 365.25:.3g} years" if days > 365 else f"{days:.0f} days"
    return (f"gearmj mc: estimated wall time about {when} ({config.rollouts} rollouts x "
            f"{config.duration_s:g} s at {config.timestep_s:.3g} s steps on "
            f"{min(config.n_threads, config.rollouts)} threads); Ctrl-C keeps the rollouts "
            "already finished")


def say_interrupted(run, *, requested: int) -> None:
    """One stderr line when Ctrl-C stopped ``run`` before its ``requested`` rollouts."""
    if run.interrupted:
        print(f"gearmj mc: interrupted; keeping {run.completed} of {requested} rollouts",
              file=sys.stderr)


def keep_and_write(run, result, *, requested: int, out_dir: str | None) -> None:
    """Say what an interrupt kept, and write ``result`` into ``out_dir`` (``--out``) if given."""
    say_interrupted(run, requested=requested)
    if out_dir:
        for path in write_result(result, out_dir):
            print(f"wrote {path}", file=sys.stderr)


def _announcing(bar, notice: str | None):
    """``bar`` that first prints ``notice`` on stderr: at the first progress report, i.e.
    once the run has passed every check and started."""
    if notice is None:
        return bar
    said = []

    def report(done: int, total: int) -> None:
        if not said:
            said.append(True)
            print(notice, file=sys.stderr)
        bar(done, total)

    return report


def auto_timestep(gm, system, spectrum, integrator: Integrator, *, bound: float) -> float:
    """The largest ``10 us / k`` within the stability limit whose predicted bias meets ``bound``.

    Announced on stderr when it is smaller than the default step.
    """
    from gearmj.sim.bias import choose_timestep
    from gearmj.sim.integrator import implicit_damping, stability_limit_s

    choice = choose_timestep(system, spectrum, integrator, max_timestep_s=DEFAULT_TIMESTEP_S,
                             bound=bound,
                             stability_limit_s=stability_limit_s(gm, system, integrator),
                             implicit_damping=implicit_damping(gm, system, integrator))
    if choice.timestep_s < DEFAULT_TIMESTEP_S:
        b = choice.bias
        print(f"gearmj: timestep {choice.timestep_s:.3g} s chosen so that the predicted "
              f"{integrator.value} bias stays within {bound:g} (largest: {b.worst_dof} "
              f"{b.relative[b.dofs.index(b.worst_dof)]:+.2g})", file=sys.stderr)
    return choice.timestep_s


def integrator_from(args: argparse.Namespace) -> Integrator:
    """The ``--integrator`` of the options.

    Raises
    ------
    InputError
        For a name that is no MuJoCo integrator.
    """
    try:
        return Integrator.parse(args.integrator)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def ensemble_config(args: argparse.Namespace, *, timestep_s: float,
                    integrator: Integrator) -> MonteCarloConfig:
    """The :class:`MonteCarloConfig` of ``gearmj mc``'s options (stationary and loaded runs),
    at step ``timestep_s`` [s]."""
    return MonteCarloConfig(
        rollouts=args.rollouts, duration_s=args.duration, transient_s=args.transient,
        timestep_s=timestep_s, integrator=integrator, threads=args.threads, seed=args.seed,
        chunk_steps=args.chunk, bias_bound=args.bias_bound,
        start=Start(args.start) if args.start is not None else None)
