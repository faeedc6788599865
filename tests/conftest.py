"""Shared fixtures: Table 1 parameters, the compiled model, its matrices, and an installed wheel."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import venv
from pathlib import Path

# Under pytest-xdist the workers already fill the cores: a threaded BLAS in each of them
# would oversubscribe them, and OpenBLAS threads that wait on busy cores make the many
# small solves of the tests 10x slower (measured: test_signals' coverage test 14.5 s alone,
# 157 s in a 2-worker run).  Set before numpy is first imported; the numbers never depend
# on it.  The installed wheel's subprocesses inherit it.
# Each worker is also held to a core of its own (its MuJoCo threads and subprocesses too), so
# that the workers do not take turns on both.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
if _WORKER:
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")
    _CPUS = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    _COUNT = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0") or 0)
    if _WORKER[2:].isdigit() and len(_CPUS) == _COUNT > 1:
        os.sched_setaffinity(0, {_CPUS[int(_WORKER[2:])]})

import pytest  # noqa: E402

from gearmj.analytic.description.params import GearParams  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: a reviewed copy of the package's paper_reference.json (test_wheel checks they are identical)
REFERENCE = Path(__file__).resolve().parent / "data" / "reference.json"


@pytest.fixture(scope="session")
def reference() -> dict:
    """The paper's numbers, from the tests' reviewed copy of the packaged file."""
    return json.loads(REFERENCE.read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def table1() -> GearParams:
    return GearParams()


@pytest.fixture(scope="session")
def gear_model(table1):
    from gearmj.model.template import build_model

    return build_model(table1)


@pytest.fixture(scope="session")
def mj_system(gear_model):
    from gearmj.model.extract import extract_system

    return extract_system(gear_model)


@dataclasses.dataclass(frozen=True)
class InstalledWheel:
    """A wheel of the checkout installed into a fresh venv; commands run from an empty dir."""

    wheel: Path
    env_dir: Path
    workdir: Path

    def run(self, exe: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        bindir = self.env_dir / ("Scripts" if os.name == "nt" else "bin")
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        return subprocess.run([str(bindir / exe), *args], check=check, capture_output=True,
                              text=True, cwd=self.workdir, env=env)


@pytest.fixture(scope="session")
def installed_wheel(tmp_path_factory) -> InstalledWheel:
    """Build the wheel, install it in a new venv (no system packages), cd to an empty folder."""
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(ROOT)],
                   check=True, capture_output=True, cwd=base)
    wheel = next(dist.glob("gearmj-*.whl"))
    env_dir = base / "venv"
    venv.create(env_dir, with_pip=True)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    subprocess.run([str(bindir / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
                   check=True, capture_output=True, cwd=base)
    work = base / "empty"
    work.mkdir()
    return InstalledWheel(wheel, env_dir, work)


@pytest.fixture(scope="session")
def quick_report(installed_wheel):
    """``gearmj report --quick --out DIR`` run by the installed script: (dir, results, stdout)."""
    out = installed_wheel.workdir.parent / "report"
    r = installed_wheel.run("gearmj", "report", "--quick", "--out", str(out))
    return out, json.loads((out / "results.json").read_text(encoding="utf-8")), r.stdout


#: session fixtures that build and install the wheel: every test that uses one runs on one
#: pytest-xdist worker, so the wheel and the quick report are made once
_WHEEL_FIXTURES = frozenset({"installed_wheel", "quick_report"})


def pytest_collection_modifyitems(config, items):
    """Group the tests for ``--dist loadgroup``: a module's tests stay on one worker (its
    module-scoped fixtures are computed once), and the tests of the installed wheel form one
    group that is put first (its quick report is the longest single piece of the suite)."""
    def wheel(item) -> bool:
        return bool(_WHEEL_FIXTURES & set(getattr(item, "fixturenames", ())))

    for item in items:
        group = "installed-wheel" if wheel(item) else item.nodeid.split("::", 1)[0]
        item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda item: not wheel(item))
