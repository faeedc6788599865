"""The built wheel installs into a fresh venv and finds its MJCF there (marked slow)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_in_fresh_venv(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(ROOT)],
                   check=True, capture_output=True, cwd=tmp_path)
    wheel = next(dist.glob("gearmj-*.whl"))
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(wheel)], check=True,
                   capture_output=True, cwd=tmp_path)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    out = subprocess.run([str(bindir / "gearmj"), "matrices", "--json"], check=True,
                         capture_output=True, text=True, cwd=tmp_path, env=env).stdout
    data = json.loads(out)
    assert data["dofs"][0] == "y1" and len(data["K"]) == 6
    where = subprocess.run(
        [str(py), "-c", "import gearmj.model as m; print(m.mjcf_path())"],
        check=True, capture_output=True, text=True, cwd=tmp_path, env=env).stdout.strip()
    assert Path(where).is_file()
    assert str(env_dir) in where  # read from the installed wheel, not from the checkout
