"""Benchmark (issue 13): a 300-point production run-up, exact, against a sampling baseline.

Run with ``python benchmarks/bench_runup.py`` (options: ``--repeats``, ``--points``,
``--train FILE``, ``--baselines sampled dense threads floor previous``, ``--baseline-rev``,
``--rounds``, ``--out FILE``).

Task: Table 1 pair (or the train of ``--train``, e.g. ``examples/two_stage.toml``, with every
bearing and mesh force as well), class 7, production error model (defaults), driving speed
300-6000 rpm, mean and P95 of the per-gearbox RMS of every output at every speed.

* fast path: :func:`gearmj.analytic.population.runup.runup` (weights by block eigenvalues, Talbot
  inversion, all speeds at once); min of ``--repeats`` timed calls after a warm-up.  The model
  and the matrices are built once beforehand, as the command does before it calls ``runup``.
* baseline (same run): the obvious way, 10^4 gearboxes drawn per speed, the response of each
  from the FRF, sample mean and sample P95; timed at 10 speeds and scaled to the full grid.
  Its P95 carries a sampling error of about 1-2 %; the exact path has none.
* dense baseline (same run, with ``--baselines dense``): the same exact path with every
  large block solved as before, by the dense Gram of all its variables (padded in the
  common stack), one BLAS thread per chunk as the fast path; its largest relative
  deviation from the fast path is reported.
* threading (``--baselines threads``): the same exact path with the BLAS left at its own
  thread count, once with no pool (``threads=1``: the BLAS alone runs in parallel) and once
  with the pool of one chunk per CPU as well (both at once: oversubscribed).
* previous route (``--baselines previous``): the run-up of the library as it was at git
  revision ``--baseline-rev`` (default ``32f5db0``: before the rank-capped groups of
  :mod:`.blockweights` and the series nodes of ``E sqrt``), unpacked with ``git archive``
  into a temporary folder and imported from there in a subprocess (the train of
  ``--train``, or the default pair as the command builds it); the current route runs
  in a subprocess of its own, the two alternating (``--rounds``; every other round the previous
  route first), each timed as the fast
  path (min of ``--repeats`` after a warm-up).  Reports the ratio of the minima, wall and
  CPU time of the process (less sensitive to a shared machine's load), and the largest
  relative deviation of the mean and P95 between the two routes.
* floor (``--baselines floor``): LAPACK's ``eigvalsh`` alone on the fast path's reduced Gram
  matrices (those of 4 speeds, solved over and over to as many as the run-up solves), one
  thread and one thread per CPU: no exact route that needs these eigenvalues can be faster.

Prints a markdown table and writes ``benchmarks/results/runup.json`` (``runup_train.json``
with ``--train``; ``--out`` names another file).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.population.distribution import output_response
from gearmj.analytic.excitation.production import pair_gears, production_model
from gearmj.analytic.population.runup import runup, speed_grid
from gearmj.analytic.lti.system import eq11_system
from gearmj.analytic.lptv.threads import single_blas_thread
from gearmj.analytic.population import blockweights, distribution

RESULTS = Path(__file__).resolve().parent / "results" / "runup.json"
RESULTS_TRAIN = Path(__file__).resolve().parent / "results" / "runup_train.json"


def baseline(model, system, speeds: np.ndarray, n: int, seed: int,
             outputs=None) -> tuple[np.ndarray, np.ndarray]:
    """Sampled mean and P95 of every output at each speed (``n`` gearboxes a speed)."""
    rng = np.random.default_rng(seed)
    n_out = system.n + (len(outputs.names) if outputs is not None else 0)
    mean = np.empty((speeds.size, n_out))
    p95 = np.empty_like(mean)
    for i, s in enumerate(speeds):
        H = output_response(system, outputs, model.line_omega_rad_s(s))   # (nl, nm, nout)
        A = model.draw(rng, size=n)                                       # (n, nl, nm)
        rms = np.sqrt(0.5 * np.sum(np.abs(np.einsum("gnm,nmo->gno", A, H)) ** 2, axis=1))
        mean[i] = rms.mean(axis=0)
        p95[i] = np.quantile(rms, 0.95, axis=0)
    return mean, p95


def dense_route(model, system, speeds, outputs, repeats: int):
    """Min time and result of the run-up with every large block solved by its dense Gram."""
    saved = distribution.LARGE_BLOCK
    distribution.LARGE_BLOCK = 10 ** 9
    try:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = runup(model, system, speeds, outputs=outputs)
            times.append(time.perf_counter() - t0)
    finally:
        distribution.LARGE_BLOCK = saved
    return min(times), res


def threading_variants(model, system, speeds, outputs) -> dict:
    """Times of the run-up with the BLAS threaded: no pool, and the pool as well."""
    import contextlib

    from gearmj.analytic.population.distribution import population

    saved = distribution.single_blas_thread
    distribution.single_blas_thread = contextlib.nullcontext
    out = {}
    try:
        for label, threads in (("threaded_blas_no_pool_s", 1),
                               ("threaded_blas_and_pool_s", os.cpu_count())):
            t0 = time.perf_counter()
            population(model, system, speeds, percentiles=(95.0,), outputs=outputs,
                       keep_weights=False, threads=threads)
            out[label] = time.perf_counter() - t0
    finally:
        distribution.single_blas_thread = saved
    return out


def eig_floor(model, system, outputs, speeds: np.ndarray) -> dict:
    """Time of eigvalsh alone on the fast path's reduced Gram matrices (those of 4 speeds
    over the range, solved over and over to as many as the run-up solves), 1 and all
    threads."""
    from concurrent.futures import ThreadPoolExecutor

    w_unit = 2 * np.pi / 60.0 / model.denominator
    probe = np.linspace(speeds.min(), speeds.max(), 4)
    H = output_response(system, outputs, (probe[:, None] * w_unit * model.line_units).ravel())
    H = H.reshape(probe.size, model.line_units.size, model.n_mesh, -1)
    out = {}
    for b in model.blocks:
        if b.circular or b.coef.shape[2] <= blockweights.LARGE_BLOCK:
            continue
        gm = blockweights.GramMap.of(b)
        G = gm.solved_matrices(H)                       # (4 nout, size, size)
        n = speeds.size * H.shape[-1]
        batches = -(-n // G.shape[0])

        def solve(_):
            np.linalg.eigvalsh(G, UPLO="L")

        with single_blas_thread():
            for label, workers in (("1_thread", 1), (f"{os.cpu_count()}_threads", os.cpu_count())):
                t0 = time.perf_counter()
                with ThreadPoolExecutor(workers) as pool:
                    list(pool.map(solve, range(batches)))
                out[f"eigvalsh_{batches * G.shape[0]}x{gm.size}_{label}_s"] = time.perf_counter() - t0
    return out


REPO = Path(__file__).resolve().parents[1]

#: run in a subprocess: time the run-up of the package under ROOT (or the installed one)
_CHILD = r"""
import json, sys, time
args = json.loads(sys.argv[1])
if args["root"]:   # drop the editable finder of the installed package, import from root
    sys.meta_path[:] = [f for f in sys.meta_path if "__editable__" not in type(f).__module__]
    sys.path.insert(0, args["root"])
import numpy as np
import gearmj.analytic
if args["root"]:
    assert gearmj.analytic.__file__.startswith(args["root"]), gearmj.analytic.__file__
from gearmj.analytic.excitation.production import production_model
from gearmj.analytic.population.runup import runup, speed_grid
if args["train"]:
    from gearmj.analytic.description.files import load_train
    from gearmj.analytic.excitation.gearspeeds import train_gear_specs
    from gearmj.analytic.lti.assembly import train_force_outputs, train_system
    train = load_train(args["train"])
    system = train_system(train)
    outputs = train_force_outputs(train, system)
    model = production_model(train_gear_specs(train), 7)
else:   # the default pair, as the command builds it without --train
    from gearmj.analytic.description.params import GearParams
    from gearmj.analytic.excitation.production import pair_gears
    from gearmj.analytic.lti.system import eq11_system
    params = GearParams()
    system, outputs = eq11_system(params), None
    model = production_model(pair_gears(params), 7)
speeds = speed_grid(300.0, 6000.0, args["points"])
runup(model, system, speeds[:8], outputs=outputs)
times, cpu = [], []
for _ in range(args["repeats"]):
    t0, c0 = time.perf_counter(), time.process_time()
    res = runup(model, system, speeds, outputs=outputs)
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
json.dump({"times": times, "cpu": cpu, "mean": res.mean_rms.tolist(),
           "p95": res.p95_rms.tolist(), "module": gearmj.analytic.__file__}, sys.stdout)
"""


def _child(root: str, train: str | None, points: int, repeats: int) -> dict:
    arg = json.dumps({"root": root, "train": str(Path(train).resolve()) if train else None,
                      "points": points, "repeats": repeats})
    run = subprocess.run([sys.executable, "-c", _CHILD, arg], capture_output=True, text=True,
                         check=True, cwd=tempfile.gettempdir())
    return json.loads(run.stdout)


def previous_route(rev: str, train: str | None, points: int, repeats: int, rounds: int) -> dict:
    """Same-run times of the run-up at git revision ``rev`` and of the current tree, each in
    its own subprocess, alternating ``rounds`` times; min over all their repeats (``train``
    None: the default pair)."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "gearmj", "analytic"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        Path(tmp, "analytic").rename(Path(tmp, "gearmj", "analytic"))
        cur, old = [], []
        for i in range(rounds):     # ABBA: neither route always runs first
            for root in ("", tmp)[::(-1) ** i]:
                (old if root else cur).append(_child(root, train, points, repeats))
    t_cur = min(t for c in cur for t in c["times"])
    t_old = min(t for c in old for t in c["times"])
    dev = {k: float(np.max(np.abs(np.array(cur[0][k]) / np.array(old[0][k]) - 1)))
           for k in ("mean", "p95")}
    c_cur = min(t for c in cur for t in c["cpu"])
    c_old = min(t for c in old for t in c["cpu"])
    return {"rev": rev, "current_s": [t for c in cur for t in c["times"]],
            "previous_s": [t for c in old for t in c["times"]], "current_min_s": t_cur,
            "previous_min_s": t_old, "speed_up": t_old / t_cur, "max_rel_dev": dev,
            "current_cpu_min_s": c_cur, "previous_cpu_min_s": c_old,
            "cpu_ratio": c_old / c_cur, "previous_module": old[0]["module"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--points", type=int, default=300)
    ap.add_argument("--train", default=None, help="train description (default: the pair)")
    ap.add_argument("--baselines", nargs="+",
                    choices=("sampled", "dense", "threads", "floor", "previous"),
                    default=["sampled"], help="same-run baselines (default: sampled)")
    ap.add_argument("--baseline-rev", default="32f5db0",
                    help="git revision of the previous route (default: 32f5db0)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="alternating subprocess pairs of the previous route (default: 2)")
    ap.add_argument("--out", default=None,
                    help="result file (default: benchmarks/results/runup.json, or "
                         "runup_train.json with --train)")
    args = ap.parse_args()
    outputs = None
    if args.train is None:
        params = GearParams()
        system = eq11_system(params)
        model = production_model(pair_gears(params), 7)
    else:
        from gearmj.analytic.description.files import load_train
        from gearmj.analytic.excitation.gearspeeds import train_gear_specs
        from gearmj.analytic.lti.assembly import train_force_outputs, train_system

        train = load_train(args.train)
        system = train_system(train)
        outputs = train_force_outputs(train, system)
        model = production_model(train_gear_specs(train), 7)
    speeds = speed_grid(300.0, 6000.0, args.points)
    runup(model, system, speeds[:8], outputs=outputs)  # warm-up (imports, caches)
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        result = runup(model, system, speeds, outputs=outputs)
        times.append(time.perf_counter() - t0)
    out = {
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}",
        "load_average": os.getloadavg(), "python": platform.python_version(),
        "numpy": np.__version__, "scipy": scipy.__version__, "points": speeds.size,
        "model": args.train or "the pair", "fast_s": times, "fast_min_s": min(times),
    }
    rows = [("run-up, exact (min of %d)" % args.repeats, min(times), "")]
    if "sampled" in args.baselines:
        sub = speeds[:: max(1, speeds.size // 10)][:10]
        t0 = time.perf_counter()
        b_mean, b_p95 = baseline(model, system, sub, 10_000, 1, outputs)
        t_base = (time.perf_counter() - t0) / sub.size * speeds.size
        idx = [int(np.argmin(abs(speeds - s))) for s in sub]
        out.update(baseline_s_scaled=t_base, speed_up=t_base / min(times),
                   baseline_p95_max_rel_dev=np.abs(b_p95 / result.p95_rms[idx] - 1).max(),
                   baseline_mean_max_rel_dev=np.abs(b_mean / result.mean_rms[idx] - 1).max())
        rows.append(("sampled, 1e4 gearboxes a speed (scaled)", t_base,
                     f"P95 {100 * out['baseline_p95_max_rel_dev']:.2f} %, mean "
                     f"{100 * out['baseline_mean_max_rel_dev']:.2f} % (sampling)"))
    if "dense" in args.baselines:
        t_dense, dense = dense_route(model, system, speeds, outputs, max(1, args.repeats // 2))
        dev = {k: float(np.max(np.abs(getattr(dense, k) / getattr(result, k) - 1)))
               for k in ("mean_rms", "p95_rms")}
        out.update(dense_s=t_dense, dense_speed_up=t_dense / min(times), dense_max_rel_dev=dev)
        rows.append(("dense Gram of every large block", t_dense,
                     f"mean {dev['mean_rms']:.1e}, P95 {dev['p95_rms']:.1e} (relative)"))
    if "threads" in args.baselines:
        variants = threading_variants(model, system, speeds, outputs)
        out["threading_s"] = variants
        rows += [(k, v, "") for k, v in variants.items()]
    if "floor" in args.baselines:
        floor = eig_floor(model, system, outputs, speeds)
        out["floor_s"] = floor
        rows += [(k, v, "") for k, v in floor.items()]
    if "previous" in args.baselines:
        prev = previous_route(args.baseline_rev, args.train, speeds.size, args.repeats,
                              args.rounds)
        out["previous"] = prev
        rows += [(f"current route, subprocess (min of {len(prev['current_s'])})",
                  prev["current_min_s"], "same run, alternating with the next row"),
                 (f"route at {prev['rev']}, subprocess (min of {len(prev['previous_s'])})",
                  prev["previous_min_s"],
                  f"{prev['speed_up']:.2f}x the current (CPU time {prev['previous_cpu_min_s']:.2f} "
                  f"s vs {prev['current_cpu_min_s']:.2f} s: {prev['cpu_ratio']:.2f}x); mean "
                  f"{prev['max_rel_dev']['mean']:.1e}, P95 {prev['max_rel_dev']['p95']:.1e} "
                  "(relative)")]
    path = Path(args.out) if args.out else RESULTS if args.train is None else RESULTS_TRAIN
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"{out['model']}, {speeds.size} speeds")
    print("| run | time [s] | ratio to the exact run-up | deviation |")
    print("|---|---|---|---|")
    for label, t, note in rows:
        print(f"| {label} | {t:.3f} | {t / min(times):.2f}x | {note} |")
    print(f"all runs [s]: {', '.join(f'{t:.3f}' for t in times)}; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
