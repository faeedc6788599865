"""Cost of streaming the force outputs beside the DOFs in the Monte Carlo kernel.

For the paper's pair and for ``examples/two_stage.toml``, the same plan is run with its
force outputs (what ``gearmj mc`` does) and with ``outputs=None`` (DOFs only, as before
issue 11 part 3), interleaved, ``--repeat`` times each; the ratio of the minima of the process CPU time is printed
and written to ``benchmarks/results/outputs.json``.

    python benchmarks/bench_outputs.py [--rollouts 4] [--duration 0.2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.description.files import load_train
from gearmj.sim.runner import run_plans
from gearmj.sim.ensemble import MonteCarloConfig, plan_ensemble
from gearmj.io.output import atomic_write_text

HERE = Path(__file__).resolve().parent
WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)


def _cpu(plan) -> float:
    """CPU time of this process (all threads) for one run [s]: less sensitive than the wall
    time to other jobs on a shared machine."""
    t0 = time.process_time()
    run_plans([plan])
    return time.process_time() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=4)
    ap.add_argument("--duration", type=float, default=0.2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    cfg = MonteCarloConfig(rollouts=a.rollouts, duration_s=a.duration, seed=1,
                           threads=a.threads)
    train = load_train(HERE.parent / "examples" / "two_stage.toml")
    cases = {"pair": plan_ensemble(WHITE, cfg),
             "two_stage": plan_ensemble((WHITE, WHITE), cfg, model=train)}
    out = {}
    for name, plan in cases.items():
        bare = dataclasses.replace(plan, outputs=None)
        _cpu(dataclasses.replace(bare, config=dataclasses.replace(cfg, rollouts=1)))  # warm
        with_f, without = [], []
        for _ in range(a.repeat):
            with_f.append(_cpu(plan))
            without.append(_cpu(bare))
        out[name] = {"with_outputs_cpu_s": min(with_f), "dofs_only_cpu_s": min(without),
                     "ratio": min(with_f) / min(without),
                     "outputs": len(plan.outputs.names), "dofs": len(plan.dofs)}
        print(f"{name}: CPU with outputs {min(with_f):.3f} s, DOFs only {min(without):.3f} s, "
              f"ratio {out[name]['ratio']:.3f}")
    out["config"] = {"rollouts": a.rollouts, "duration_s": a.duration, "repeat": a.repeat,
                     "threads": a.threads, "timestep_s": cfg.timestep_s}
    (HERE / "results").mkdir(exist_ok=True)
    atomic_write_text(HERE / "results" / "outputs.json", json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
