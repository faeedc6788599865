"""Executors: a 2-process Dask LocalCluster gives the in-process numbers bit for bit.

The claim under test is exact equality (``np.array_equal``, JSON ``==``), not a tolerance:
rollout ``i`` draws from ``SeedSequence(seed).spawn(R)[i]`` wherever it runs, and the groups
are joined in rollout order.  The worker-kill test kills one worker process with SIGKILL
while the ensemble runs; Dask re-runs the lost task elsewhere and the result must still be
identical.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import importlib.util

import numpy as np
import pytest

from gearmj.analytic.errors import InputError
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.cli.main import main
from gearmj.execution.address import check_address
from gearmj.execution.dask_cluster import DaskMissing, connect, parse_local
from gearmj.sim.runner import InProcessExecutor, run_plans
from gearmj.sim.loaded import LoadedConfig, run_loaded
from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.sim.ensemble import MonteCarloConfig, plan_ensemble, run_ensemble

#: the test extra installs Dask; without it only the Dask-free tests below run
needs_dask = pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                                reason="dask[distributed] is not installed")

WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)
FIELDS = ("mean", "mean_square", "variance", "psd_m2_per_rad_s", "psd_freq_hz")
#: the Dask issue's command was 16 rollouts of 2 s; equality to the last bit does not depend on
#: the length, so the suite runs 16 rollouts (8 tasks of 2 on 2 workers) of 0.5 s
ACCEPTANCE = ["mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "16",
              "--duration", "0.5", "--seed", "7", "--json", "--quiet"]


def _assert_same(a, b):
    for field in FIELDS:
        assert np.array_equal(getattr(a.stats, field), getattr(b.stats, field)), field
    assert np.array_equal(a.trace, b.trace) and np.array_equal(a.trace_t_s, b.trace_t_s)
    assert a.completed == b.completed and not a.interrupted and not b.interrupted


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    with connect("local:2", rollouts_per_task=2) as executor:
        yield executor


def test_small_ensemble_identical_on_cluster_for_any_task_size(cluster):
    cfg = MonteCarloConfig(rollouts=5, duration_s=0.1, seed=7, trace_s=0.05, threads=2)
    ref = run_ensemble(WHITE, cfg)
    seen = []
    got = run_ensemble(WHITE, cfg, executor=cluster, progress=lambda d, t: seen.append((d, t)))
    _assert_same(ref, got)
    # progress follows finished tasks: 2 + 2 + 1 rollouts of 10000 steps, in some order
    assert seen[-1] == (50_000, 50_000) and len(seen) == 3
    assert all(d % 10_000 == 0 for d, _ in seen) and seen == sorted(seen)
    for size in (1, 4):
        cluster.rollouts_per_task = size
        try:
            _assert_same(ref, run_ensemble(WHITE, cfg, executor=cluster))
        finally:
            cluster.rollouts_per_task = 2


def test_loaded_and_backlash_runs_identical_on_cluster(cluster):
    rect = MeshStiffness.rectangular(GearParams())
    cfg = MonteCarloConfig(rollouts=3, duration_s=0.03, transient_s=0.01, seed=3,
                           trace_s=0.01, threads=1)
    for lc in (LoadedConfig(rect, input_torque_nm=200.0),
               LoadedConfig(rect, input_torque_nm=20.0, backlash_m=4e-5)):
        ref = run_loaded(band_limited_white(0.0, 200.0, sd_m=1e-5), cfg, lc)
        got = run_loaded(band_limited_white(0.0, 200.0, sd_m=1e-5), cfg, lc, executor=cluster)
        _assert_same(ref, got)
        assert np.array_equal(ref.contact_loss_per_rollout, got.contact_loss_per_rollout)
        assert ref.mean_acceleration_rad_s2 == got.mean_acceleration_rad_s2
        assert np.array_equal(ref.control_variance, got.control_variance)  # control variate
        assert np.array_equal(ref.control_expected, got.control_expected)
        assert ref.method == got.method
    assert ref.method == "mj_step+mjcb_passive"  # the last case took the backlash path


def test_runs_say_where_they_ran(cluster):
    """``execution`` (and the JSON's ``threads``) name the executor that ran the rollouts."""
    from gearmj.sim.results import summarise

    cfg = MonteCarloConfig(rollouts=2, duration_s=0.02, seed=2, threads=1)
    here = run_ensemble(WHITE, cfg)
    there = run_ensemble(WHITE, cfg, executor=cluster)
    assert here.execution == {"executor": "in_process", "threads": 1}
    assert there.execution == {"executor": "dask", "threads": 2, "workers": 2,
                               "threads_per_task": 1}
    js = summarise(there).to_json()
    assert js["threads"] == 2 and js["execution"]["executor"] == "dask"


def test_several_plans_submitted_together_come_back_in_order(cluster):
    p = GearParams()
    plans = [plan_ensemble(WHITE, MonteCarloConfig(rollouts=3, duration_s=0.05, seed=s,
                                                   threads=1),
                           model=p.replace(k_y1=k))
             for s, k in ((1, 1e8), (2, 3e8), (3, 1e9))]
    alone = [run_plans([pl])[0] for pl in plans]
    together = run_plans(plans, executor=cluster)
    in_process = run_plans(plans, executor=InProcessExecutor(threads=1))
    for a, b, c in zip(alone, together, in_process):
        _assert_same(a, b)
        _assert_same(a, c)
    # the three cases differ, so an order mix-up would show
    assert len({float(r.stats.mean_square[0, 0]) for r in together}) == 3


@needs_dask
def test_worker_killed_mid_ensemble_result_still_identical():
    cfg = MonteCarloConfig(rollouts=8, duration_s=0.3, seed=5, threads=1)
    ref = run_ensemble(WHITE, cfg)
    with connect("local:2", rollouts_per_task=1) as ex:
        client = ex.client
        pids = client.run(os.getpid)  # worker address -> pid
        killed = []

        def kill_one_busy_worker(done, total):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            if busy:
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(busy[0])

        got = run_ensemble(WHITE, cfg, executor=ex, progress=kill_one_busy_worker)
        assert killed, "no worker was busy when the first task finished"
        # the nanny restarted the killed worker: a new process took its place
        assert pids[killed[0]] not in client.run(os.getpid).values()
    _assert_same(ref, got)


def test_ctrl_c_on_cluster_keeps_finished_tasks(cluster):
    """KeyboardInterrupt at the first finished task: the rest is cancelled, nothing raised."""
    from gearmj.sim.runner import make_tasks

    plan = plan_ensemble(WHITE, MonteCarloConfig(rollouts=6, duration_s=0.1, seed=2, threads=1))
    ref = run_plans([plan], executor=InProcessExecutor(threads=1))[0]
    tasks = make_tasks([plan], cluster)

    def stop(done):
        raise KeyboardInterrupt

    outcome = cluster.execute(tasks, progress=stop)
    assert outcome.interrupted
    finished = [r for r in outcome.results if r is not None]
    assert 1 <= len(finished) <= len(tasks)
    for r in finished:  # whatever finished is the in-process numbers of those rollouts
        sl = slice(r.first, r.first + r.count)
        assert np.array_equal(r.stats.mean_square, ref.stats.mean_square[sl])
        assert np.array_equal(r.stats.psd_m2_per_rad_s, ref.stats.psd_m2_per_rad_s[sl])


@needs_dask
@pytest.mark.slow
def test_acceptance_ensemble_cli_identical_with_local_cluster(capsys):
    """The issue's done-when: the same statistics to the last bit, with and without Dask."""
    assert main(ACCEPTANCE) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(ACCEPTANCE + ["--scheduler", "local:2"]) == 0
    got = json.loads(capsys.readouterr().out)
    # where it ran differs, and says so; every number is identical
    timing = {"elapsed_s", "steps_per_second", "threads", "execution"}
    assert set(ref) == set(got)
    assert {k: v for k, v in ref.items() if k not in timing} == \
        {k: v for k, v in got.items() if k not in timing}
    assert ref["execution"]["executor"] == "in_process"
    assert got["execution"] == {"executor": "dask", "threads": 2, "workers": 2,
                                "threads_per_task": 1} and got["threads"] == 2
    assert ref["rollouts"] == 16 and ref["n_steps"] == 50_000


def test_missing_dask_is_one_line_with_install_hint(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    argv = ["mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2",
            "--duration", "0.05", "--quiet", "--scheduler", "local:2"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "pip install 'gearmj[dask]'" in err
    with pytest.raises(DaskMissing):
        with connect("local:1"):
            pass


def _cli(*argv: str, imports: str = "") -> tuple[subprocess.CompletedProcess, float]:
    """Run the CLI in a fresh interpreter (so exit-time output is seen); wall time [s]."""
    code = (f"import sys{imports}; from gearmj.cli.main import main; "
            f"sys.exit(main({list(argv)!r}))")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    return r, time.perf_counter() - t0


MC_SMALL = ("mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2",
            "--duration", "0.05", "--quiet")


@needs_dask
def test_unreachable_scheduler_fails_within_timeout_plus_a_small_margin():
    """A well-formed address where nothing listens: one line, exit 2, no traceback at exit,
    and no longer than the timeout beyond a run that imports the same modules and stops at
    the argument check (margin 3 s for building the model and the analytic reference)."""
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    timeout = 2.0
    base, t_base = _cli(*MC_SMALL, "--scheduler", "garbage", imports="; import distributed")
    assert base.returncode == 2
    r, t = _cli(*MC_SMALL, "--scheduler", f"tcp://127.0.0.1:{port}",
                "--scheduler-timeout", str(timeout))
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "within 2 s" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr
    assert t - t_base < timeout + 3.0, (t, t_base)


@needs_dask
@pytest.mark.parametrize("address", ["garbage", "tcp://", "", "inproc://x", "host:99999"])
def test_malformed_address_is_refused_at_once_in_one_line(address, capsys):
    """Refused while the arguments are parsed: no connection, no model built."""
    t0 = time.perf_counter()
    assert main([*MC_SMALL, "--scheduler", address, "--scheduler-timeout", "5"]) == 2
    assert time.perf_counter() - t0 < 2.0   # well under the 5 s timeout
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not a scheduler address" in err
    assert repr(address) in err


@needs_dask
def test_malformed_address_leaves_no_traceback_at_exit():
    r, _ = _cli(*MC_SMALL, "--scheduler", "garbage")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr


def test_quality_with_a_malformed_scheduler_does_not_exit_0(capsys):
    assert main(["quality", "--class", "7", "--scheduler", "garbage"]) == 2
    assert "not a scheduler address" in capsys.readouterr().err


def test_local_address_parsing():
    cpus = os.cpu_count() or 1
    assert parse_local("local:1") == 1
    assert parse_local(f"local:{cpus}") == cpus
    assert parse_local("local") == cpus
    assert parse_local("tcp://127.0.0.1:8786") is None
    for bad in ("local:0", "local:two", "local:-1", f"local:{cpus + 1}", "local:100000"):
        with pytest.raises(InputError, match="local:N"):
            parse_local(bad)
    for good in ("tcp://127.0.0.1:8786", "10.0.0.5:8786", "tls://node-3.lab:8786",
                 "tcp://[::1]:8786"):
        assert check_address(good) == good


def test_without_scheduler_dask_is_never_imported():
    code = ("import sys; from gearmj.cli.main import main; "
            "rc = main(['mc', '--error-sd', '1e-6', '--band', '0', '200', '--rollouts', '2', "
            "'--duration', '0.02', '--quiet', '--json']); "
            "bad = [m for m in ('dask', 'distributed') if m in sys.modules]; "
            "print(rc, bad, file=sys.stderr); sys.exit(1 if rc or bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_report_points_submitted_together_identical_on_cluster(cluster):
    from gearmj.reports.cases import PointCase, mc_point, mc_points

    p = GearParams()
    cases = [PointCase(p.replace(k_y1=k), WHITE, rollouts=3, duration_s=0.1, seed=9,
                       trace_s=0.02) for k in (1e8, 5e9)]
    together = mc_points(cases, executor=cluster)
    for case, got in zip(cases, together):
        ref = mc_point(case.params, case.spectrum, rollouts=case.rollouts,
                       duration_s=case.duration_s, seed=case.seed, trace_s=case.trace_s)
        _assert_same(ref.run, got.run)
        assert (ref.mc_rms, ref.ci95_lo, ref.ci95_hi, ref.z) == \
            (got.mc_rms, got.ci95_lo, got.ci95_hi, got.z)
    assert together[0].mc_rms != together[1].mc_rms  # an order mix-up would show


@needs_dask
def test_quality_confirm_identical_with_scheduler(capsys):
    argv = ["quality", "--class", "9", "--confirm", "9", "--confirm", "7", "--rollouts", "3",
            "--duration", "0.2", "--json"]
    assert main(argv) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(argv + ["--scheduler", "local:2", "--task-rollouts", "2"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert ref == got and len(got["mc_confirmation"]) == 2


def test_design_report_ensembles_identical_on_cluster(cluster):
    """What ``gearmj report --train`` submits (the train ensembles with every output, and the
    production ensemble), in one call: the same statistics to the last bit on the cluster as
    in this process, so ``--scheduler local:2`` gives the same ``results.json``."""
    from pathlib import Path

    from gearmj.analytic.description.files import load_train
    from gearmj.analytic.excitation.gearspeeds import train_gear_specs
    from gearmj.analytic.excitation.production import production_model
    from gearmj.analytic.lti.outputs import combine, dof_outputs
    from gearmj.sim.batchcheck import plan_production
    from gearmj.sim.ensemble import plan_ensemble
    from gearmj.sim.strategies import compiled_train
    from gearmj.model.template import Integrator
    from gearmj.analytic.lti.assembly import train_force_outputs

    train = load_train(Path(__file__).resolve().parents[1] / "examples" / "two_stage.toml")
    _, system = compiled_train(train, 1e-5, Integrator.RK4)
    forces = train_force_outputs(train, system)
    spectra = (band_limited_white(0.0, 400.0, sd_m=1e-6), band_limited_white(0.0, 300.0, sd_m=2e-6))
    plans = [plan_ensemble(spectra, MonteCarloConfig(rollouts=3, duration_s=0.03, seed=s,
                                                     threads=1),
                           model=train, outputs=combine(dof_outputs(system), forces))
             for s in (4, 5)]
    model = production_model(train_gear_specs(train), 7, n_mesh=len(train.meshes))
    plans.append(plan_production(model, 1800.0, train, rollouts=2, seed=6, outputs=forces,
                                 threads=1))
    here = run_plans(plans, executor=InProcessExecutor(threads=1))
    there = run_plans(plans, executor=cluster)
    for a, b in zip(here, there):
        for field in FIELDS:
            assert np.array_equal(getattr(a.stats, field), getattr(b.stats, field)), field
            assert np.array_equal(getattr(a.force_stats, field),
                                  getattr(b.force_stats, field)), field
        assert a.completed == b.completed and a.forces == b.forces and a.forces
    assert not np.array_equal(here[0].stats.mean_square, here[1].stats.mean_square)
