"""Integrator convergence study: bias of the Monte Carlo mean square vs integrator and timestep.

Run from the repository root::

    python benchmarks/integrator_study.py            # full study (a few minutes on 2 cores)
    python benchmarks/integrator_study.py --quick    # small grid, for debugging

For every (integrator, timestep) pair the script runs :func:`gearmj.montecarlo.run_ensemble`
with a band-limited white error and compares each rollout's mean square with references
computed for *the same error realisation* at *the same sample times*, so no Monte Carlo
sampling error enters the comparison.  Four references are used; the bias against each of
them isolates one part of the error:

``ss``    exact continuous-time steady-state response (``gearmj.reference.line_response``),
          the yardstick of ``tests/test_montecarlo.py``.  ``bias`` = MC vs ``ss``: the total
          bias the tests see (integration + start-up transient residue).
``rest``  exact continuous-time response *from rest* (``ss`` plus the free response that
          starts the simulation from zero state).  ``rest`` vs ``ss`` = the residue of the
          start-up transient left after the discarded ``transient_s``.
``zoh``   exact solution of the ODE driven by the force that MuJoCo actually sees: held
          constant over each step at its step-midpoint value (zero-order hold), from rest.
          ``zoh`` vs ``rest`` = error of sampling/holding the input; MC vs ``zoh`` = error of
          MuJoCo's discretisation of the ODE itself.

Results go to ``benchmarks/results/integrator_study.json`` and the figure to
``docs/integrator_convergence.png`` (``--quick`` writes ``*_quick`` files under
``benchmarks/results`` instead, so a debugging run never overwrites the study).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
import scipy.signal  # noqa: E402

from analytic.frf import frequency_response  # noqa: E402
from analytic.modes import elastic_basis, modes  # noqa: E402
from analytic.spectra import band_limited_white  # noqa: E402
from analytic.system import LinearSystem  # noqa: E402
from gearmj.extract import extract_system  # noqa: E402
from gearmj.integrator import DEFAULT_TIMESTEP_S, stability_limit_s  # noqa: E402
from gearmj.model import Integrator, build_model  # noqa: E402
from gearmj.montecarlo import MonteCarloConfig, MonteCarloRun, realisation, run_ensemble  # noqa: E402
from gearmj.reference import line_response  # noqa: E402
from gearmj.signals import ErrorSignal  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REPORTED = ("y1", "y2", "theta_1", "theta_2")
#: MuJoCo stability limits measured by bisection on real runs (gearmj/integrator.py docstring)
MEASURED_LIMIT_S = {Integrator.EULER: 4.868e-6, Integrator.RK4: 13.365e-6,
                    Integrator.IMPLICITFAST: 19.06e-6}
FULL_GRID_US = {
    Integrator.EULER: (1.0, 2.0, 3.0, 4.5),
    Integrator.RK4: (1.0, 2.5, 5.0, 7.5, 10.0, 12.5),
    Integrator.IMPLICITFAST: (1.0, 2.5, 5.0, 10.0, 15.0, 18.0),
}
QUICK_GRID_US = {
    Integrator.EULER: (2.0, 4.5),
    Integrator.RK4: (5.0, 10.0),
    Integrator.IMPLICITFAST: (5.0, 18.0),
}
COLOURS = {Integrator.EULER: "tab:red", Integrator.RK4: "tab:blue",
           Integrator.IMPLICITFAST: "tab:green"}
MARKERS = {Integrator.EULER: "s", Integrator.RK4: "o", Integrator.IMPLICITFAST: "^"}
TEST_BOUND = 2e-3  # tests/test_montecarlo.py: |bias| <= 2e-3 relative at the default


# --------------------------------------------------------------------------- references
class ModalModel:
    """First-order modal form of the elastic part of the system (rigid mode removed).

    ``z = [q, q']`` with ``x = T q`` (``T``: orthonormal basis of the M-orthogonal complement
    of the rigid mode); ``z' = A z + b s(t)`` for the scalar mesh force ``s = -(k_t e + c_t
    e')`` (generalised force ``s J``).  ``A = V diag(lam) V^-1``.
    """

    def __init__(self, system: LinearSystem) -> None:
        _, T = elastic_basis(system)
        Mr, Cr, Kr = (T.T @ X @ T for X in (system.M, system.C, system.K))
        m = Mr.shape[0]
        self.A = np.block([[np.zeros((m, m)), np.eye(m)],
                           [-np.linalg.solve(Mr, Kr), -np.linalg.solve(Mr, Cr)]])
        self.b = np.concatenate([np.zeros(m), np.linalg.solve(Mr, T.T @ system.J)])
        self.lam, self.V = np.linalg.eig(self.A)
        self.Vinv = np.linalg.inv(self.V)
        self.T, self.m = T, m
        self.system = system
        # displacement read-out of the modal coordinates, (2m,) -> (n,)
        self.out = T @ self.V[:m, :]
        self._self_check()

    def _self_check(self) -> None:
        """The eigen-decomposition must reproduce expm(A t) (guards against defective A)."""
        z0 = np.linspace(1.0, 2.0, 2 * self.m)
        for t in (1e-5, 3e-3):
            ref = scipy.linalg.expm(self.A * t) @ z0
            got = np.real(self.V @ (np.exp(self.lam * t) * (self.Vinv @ z0)))
            err = np.linalg.norm(got - ref) / np.linalg.norm(ref)
            if err > 1e-9:
                raise RuntimeError(f"modal decomposition inaccurate ({err:.2e}) at t = {t:g} s")

    def free_response(self, z0: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        """Displacements (nt, n) of the free response from state ``z0`` at times ``t_s``."""
        c = self.Vinv @ z0
        out = np.empty((t_s.size, self.system.n))
        for s in range(0, t_s.size, 65536):
            ph = np.exp(np.outer(t_s[s:s + 65536], self.lam)) * c[None, :]
            out[s:s + 65536] = np.real(ph @ self.out.T)
        return out

    def zoh_response(self, s: np.ndarray, dt: float) -> np.ndarray:
        """Exact response from rest to ``s[n]`` held over step ``n``; row ``n`` is t=(n+1) dt."""
        beta = self.Vinv @ self.b
        mu = np.exp(self.lam * dt)
        gain = (mu - 1.0) / self.lam * beta
        eta = np.empty((s.size, self.lam.size), complex)
        for k in range(self.lam.size):
            eta[:, k] = scipy.signal.lfilter([gain[k]], [1.0, -mu[k]], s.astype(complex))
        return np.real(eta @ self.out.T)


def steady_state_initial(system: LinearSystem, modal: ModalModel, sig: ErrorSignal) -> np.ndarray:
    """Modal-basis state ``[q, q']`` of the steady-state response at t = 0."""
    H = frequency_response(system, sig.line_omega_rad_s).H  # (K, n)
    c = H * sig.line_amplitude_m[:, None]
    x0 = np.real(c.sum(axis=0))
    v0 = np.real((1j * sig.line_omega_rad_s[:, None] * c).sum(axis=0))
    q0, qd0 = modal.T.T @ x0, modal.T.T @ v0
    if np.linalg.norm(modal.T @ q0 - x0) > 1e-9 * np.linalg.norm(x0):
        raise RuntimeError("steady-state response has a rigid-body component")
    return np.concatenate([q0, qd0])


def reference_mean_squares(system: LinearSystem, modal: ModalModel, spectrum,
                           run: MonteCarloRun) -> dict[str, np.ndarray]:
    """Per-rollout mean squares (R, n) of the three references at the run's sample times."""
    cfg = run.config
    dt = cfg.timestep_s
    n_kept = run.stats.samples
    first = run.n_steps - n_kept          # state index of the first kept sample
    t = (first + 1 + np.arange(n_kept)) * dt  # as tests/test_montecarlo.py::_exact_rollout_ms
    ss, rest, zoh = [], [], []
    for i in range(run.completed):
        sig = realisation(spectrum, cfg, i)
        x_ss = line_response(system, sig, t)
        x_free = modal.free_response(-steady_state_initial(system, modal, sig), t)
        e, ed = sig.sample(0, run.n_steps)  # exactly the midpoint samples MuJoCo was fed
        x_zoh = modal.zoh_response(-(system.k_t * e + system.c_t * ed), dt)[first:]
        ss.append(np.mean(x_ss ** 2, axis=0))
        rest.append(np.mean((x_ss + x_free) ** 2, axis=0))
        zoh.append(np.mean(x_zoh ** 2, axis=0))
    return {"ss": np.array(ss), "rest": np.array(rest), "zoh": np.array(zoh)}


# --------------------------------------------------------------------------- study
def rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-rollout relative difference (R, n)."""
    return (a - b) / b


def one_case(spectrum, integ: Integrator, dt: float, args, system, modal, dofs) -> dict:
    cfg = MonteCarloConfig(rollouts=args.rollouts, duration_s=args.duration, timestep_s=dt,
                           integrator=integ, threads=args.threads, seed=args.seed,
                           check_stability=True)
    run = run_ensemble(spectrum, cfg)
    # the bias is deterministic (fixed seed); only the timing is repeated, and the fastest
    # repeat is kept, because other jobs on the machine can only slow a run down
    elapsed = [run.elapsed_s]
    for _ in range(args.repeats - 1):
        again = run_ensemble(spectrum, cfg)
        if not np.array_equal(again.stats.mean_square, run.stats.mean_square):
            raise RuntimeError("a repeated run gave different numbers")
        elapsed.append(again.elapsed_s)
    t0 = time.perf_counter()
    ref = reference_mean_squares(system, modal, spectrum, run)
    t_ref = time.perf_counter() - t0
    ms = run.stats.mean_square
    parts = {
        "bias": rel(ms, ref["ss"]),                      # what the tests measure
        "transient_residue": rel(ref["rest"], ref["ss"]),
        "input_hold": rel(ref["zoh"], ref["rest"]),
        "discretisation": rel(ms, ref["zoh"]),
        "integration": rel(ms, ref["rest"]),             # bias with the transient removed
    }
    sps = run.steps_per_second * run.elapsed_s / min(elapsed)
    rec = {
        "integrator": integ.value, "timestep_s": dt, "timestep_us": dt * 1e6,
        "rollouts": run.completed, "n_steps": run.n_steps, "samples": run.stats.samples,
        "transient_s": run.config.transient_s,
        "elapsed_s": min(elapsed), "elapsed_repeats_s": elapsed, "reference_s": t_ref,
        "steps_per_second": sps,
        # wall seconds to simulate one second of one rollout (all threads)
        "wall_s_per_simulated_s": 1.0 / (sps * dt),
    }
    for name, val in parts.items():
        rec[name] = {d: float(val[:, dofs.index(d)].mean()) for d in REPORTED}
        rec[name + "_sd_between_rollouts"] = {d: float(val[:, dofs.index(d)].std(ddof=1))
                                              for d in REPORTED} if run.completed > 1 else None
    rec["mean_square_exact_m2"] = {d: float(ref["ss"][:, dofs.index(d)].mean()) for d in REPORTED}
    return rec


def fit_order(dts: list[float], vals: list[float], floor: float = 0.0) -> float | None:
    """Least-squares slope of log|v| vs log dt over points with |v| > floor."""
    pts = [(math.log(h), math.log(abs(v))) for h, v in zip(dts, vals) if abs(v) > floor]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def orders(cases: list[dict]) -> dict:
    """Convergence order per integrator and DOF, for the total bias and its parts."""
    out: dict = {}
    for integ in sorted({c["integrator"] for c in cases}):
        cs = sorted((c for c in cases if c["integrator"] == integ), key=lambda c: c["timestep_s"])
        dts = [c["timestep_s"] for c in cs]
        o: dict = {}
        for part in ("integration", "discretisation", "input_hold"):
            o[part] = {d: fit_order(dts, [c[part][d] for c in cs], 1e-11) for d in REPORTED}
        # the total bias, fitted only where it stands 10x above the transient residue
        o["bias"] = {}
        for d in REPORTED:
            floor = 10 * max(abs(c["transient_residue"][d]) for c in cs)
            o["bias"][d] = fit_order(dts, [c["bias"][d] for c in cs], floor)
        o["local_slope_integration_y1"] = [
            float(math.log(abs(b["integration"]["y1"] / a["integration"]["y1"]))
                  / math.log(b["timestep_s"] / a["timestep_s"]))
            for a, b in zip(cs[:-1], cs[1:])]
        out[integ] = o
    return out


# --------------------------------------------------------------------------- figure
def figure(cases: list[dict], limits: dict, path: Path, title: str) -> None:
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12.5, 5.2), constrained_layout=True)
    for integ in (Integrator.EULER, Integrator.RK4, Integrator.IMPLICITFAST):
        cs = sorted((c for c in cases if c["integrator"] == integ.value),
                    key=lambda c: c["timestep_s"])
        if not cs:
            continue
        h = np.array([c["timestep_us"] for c in cs])
        b = np.array([abs(c["bias"]["y1"]) for c in cs])
        bi = np.array([abs(c["integration"]["y1"]) for c in cs])
        w = np.array([c["wall_s_per_simulated_s"] for c in cs])
        col, mk = COLOURS[integ], MARKERS[integ]
        ax.loglog(h, b, "-", marker=mk, color=col, lw=2, ms=7, label=f"{integ.value}")
        ax.loglog(h, bi, ":", marker=mk, color=col, lw=1.2, ms=4, mfc="none",
                  label=f"{integ.value}, transient removed")
        lim = limits[integ.value]["computed_s"] * 1e6
        ax.axvline(lim, color=col, ls="--", lw=1.2)
        ax.annotate(f"{integ.value} limit\n{lim:.2f} µs", (lim, 0.02), xytext=(-4, 0),
                    textcoords="offset points", rotation=90, ha="right", va="top",
                    color=col, fontsize=8.5, xycoords=("data", "axes fraction"))
        ax2.loglog(w, b, "-", marker=mk, color=col, lw=2, ms=7, label=integ.value)
        for c, x, y in zip(cs, w, b):
            ax2.annotate(f"{c['timestep_us']:g}", (x, y), xytext=(4, 3),
                         textcoords="offset points", fontsize=8, color=col)
    tr = max(abs(c["transient_residue"]["y1"]) for c in cases)
    for a in (ax, ax2):
        a.axhline(TEST_BOUND, color="k", lw=1, ls="-.")
        a.axhline(tr, color="grey", lw=1, ls=(0, (1, 3)))
        a.grid(True, which="both", alpha=0.3)
    ax.text(1.02, TEST_BOUND * 1.15, "test bound 2e-3", fontsize=8.5, transform=ax.get_yaxis_transform())
    ax.text(1.02, tr * 1.15, "start-up transient residue", fontsize=8.5, color="grey",
            transform=ax.get_yaxis_transform())
    ax.set_xlabel("timestep  dt  [µs]")
    ax.set_ylabel("|relative bias| of mean square of y1  [-]")
    ax.set_title("Integrator bias vs timestep (dashed: stability limits)")
    ax.legend(fontsize=8.5, loc="lower right")
    ax2.set_xlabel("wall time per simulated second of one rollout  [s]  (2 threads)")
    ax2.set_ylabel("|relative bias| of mean square of y1  [-]")
    ax2.set_title("Accuracy vs cost (labels: dt in µs)")
    ax2.legend(fontsize=9)
    fig.suptitle(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


# --------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small grid for debugging")
    ap.add_argument("--rollouts", type=int, default=None)
    ap.add_argument("--duration", type=float, default=None, help="seconds per rollout")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--repeats", type=int, default=None,
                    help="timing repeats per case, fastest kept (default 2; 1 with --quick)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    quick = args.quick
    args.rollouts = args.rollouts or (2 if quick else 4)
    args.duration = args.duration or (0.3 if quick else 0.6)
    args.repeats = args.repeats or (1 if quick else 2)
    res = ROOT / "benchmarks" / "results"
    json_path = args.json or (res / ("integrator_study_quick.json" if quick else "integrator_study.json"))
    fig_path = args.figure or (res / "integrator_convergence_quick.png" if quick
                               else ROOT / "docs" / "integrator_convergence.png")
    grid = QUICK_GRID_US if quick else FULL_GRID_US

    spectrum = band_limited_white(0.0, 200.0, sd_m=1e-6)
    system = extract_system(build_model())
    modal = ModalModel(system)
    dofs = list(system.dofs)
    limits = {}
    for integ in grid:
        gm = build_model(integrator=integ)
        limits[integ.value] = {"computed_s": stability_limit_s(gm, extract_system(gm), integ),
                               "measured_mujoco_s": MEASURED_LIMIT_S[integ]}

    cases = []
    t_start = time.perf_counter()
    for integ, dts_us in grid.items():
        for h_us in dts_us:
            dt = h_us * 1e-6
            if dt > limits[integ.value]["computed_s"]:
                print(f"skip {integ.value} {h_us} us: beyond stability limit", flush=True)
                continue
            rec = one_case(spectrum, integ, dt, args, system, modal, dofs)
            cases.append(rec)
            b = rec["bias"]
            print(f"{integ.value:>12} dt={h_us:5.2f} us  bias y1={b['y1']:+.3e} y2={b['y2']:+.3e} "
                  f"th1={b['theta_1']:+.3e} th2={b['theta_2']:+.3e}  "
                  f"(transient {rec['transient_residue']['y1']:+.1e})  "
                  f"{rec['steps_per_second']:.3g} steps/s  "
                  f"{rec['wall_s_per_simulated_s']:.3g} s/sim-s  "
                  f"[mc {rec['elapsed_s']:.1f} s, ref {rec['reference_s']:.1f} s]", flush=True)
    wall = time.perf_counter() - t_start
    ords = orders(cases)
    for integ, o in ords.items():
        print(f"order {integ:>12}: total bias {o['bias']}  integration {o['integration']}")

    r = modes(system)
    out = {
        "description": ("Relative bias of the per-rollout mean square vs exact references for "
                        "the same realisation; see benchmarks/integrator_study.py docstring."),
        "command": "python benchmarks/integrator_study.py" + (" --quick" if quick else ""),
        "quick": quick,
        "spectrum": {"kind": "band_limited_white", "f_lo_hz": 0.0, "f_hi_hz": 200.0, "sd_m": 1e-6},
        "rollouts": args.rollouts, "duration_s": args.duration, "threads": args.threads,
        "seed": args.seed, "timing_repeats": args.repeats,
        "load_average_at_end": list(os.getloadavg()), "default_timestep_s": DEFAULT_TIMESTEP_S, "test_bound": TEST_BOUND,
        "highest_natural_frequency_hz": float(r.natural_frequencies_hz[-1]),
        "stability_limits": limits,
        "cases": cases,
        "orders": ords,
        "wall_time_s": wall,
        "environment": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                        "numpy": np.__version__, "machine": platform.machine(),
                        "cpus": os.cpu_count()},
    }
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(out, indent=1) + "\n")
    figure(cases, limits, fig_path,
           f"Table 1 gear pair, band-limited white error 0-200 Hz, {args.rollouts} rollouts x "
           f"{args.duration:g} s, seed {args.seed}; bias = MC mean square vs exact response to "
           f"the same realisation")
    print(f"wrote {json_path} and {fig_path} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
