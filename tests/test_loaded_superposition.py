"""The loaded run is linear in the error and the load, so the periodic x random cross term of
each rollout's variance is odd in the error and has mean zero.

A rollout's window variance is ``Var(p + r) = Var(p) + Var(r) + 2 Cov(p, r)``: ``p`` the
periodic orbit under the load, ``r`` the random response to the error.  The reference of
``z_sd`` has the first two (the LPTV periodic and random parts, widened by their predicted
biases).  The third is zero on average only if ``r`` flips sign with the error, i.e. if the
run is linear in it; it is then scatter, which the control variate (the constant-stiffness
random response, no periodic part) does not take out: it is most of ``y1``'s interval at the
README case.  The check: with the same seed (the same lines, the amplitudes scaled), the
error-free run gives ``p``, the unloaded run ``r``, and the loaded runs at error ``s`` and
``2 s`` must give ``P + R + C`` and ``P + 4 R + 2 C`` with one ``C``.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

from gearmj.cli.main import main

#: the loaded case: the README's operating point, one step for all runs (mesh period / 153)
CASE = ["--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--band", "0", "200",
        "--rollouts", "2", "--duration", "0.16", "--seed", "12",
        "--timestep", "7.5125835774923e-06", "--bias-bound", "0.05", "--quiet"]


def _variances(tmp_path, name: str, torque: float, sd: float) -> np.ndarray:
    out = tmp_path / name
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(["mc", *CASE, "--input-torque", str(torque), "--error-sd", str(sd),
                     "--out", str(out)])
    assert code == 0
    with np.load(out / "mc_result.npz") as f:
        return np.concatenate([f["rollout_variance"], f["rollout_force_mean_square"]
                               - f["rollout_force_mean"] ** 2], axis=1)


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("superposition")
    return (_variances(tmp, "p", 200.0, 0.0), _variances(tmp, "r", 0.0, 1e-6),
            _variances(tmp, "f1", 200.0, 1e-6), _variances(tmp, "f2", 200.0, 2e-6))


def test_the_cross_term_is_odd_in_the_error(parts):
    """``C`` from the run at ``s`` and at ``2 s`` agree to round-off (measured: within
    1.7e-11 of each output's variance; the bound is 1e-9); a term even in the error (a stiffness that read the state, a
    clipped force) would leave a mean in the cross term and break this at its own size."""
    p, r, f1, f2 = parts
    c1 = f1 - p - r
    c2 = f2 - p - 4.0 * r
    off = np.abs(c2 - 2.0 * c1) / f2
    assert np.all(off < 1e-9), off
    # the cross term is there to be checked: at least 1e-5 of the variance of y1 and F_mesh
    assert np.all(np.abs(c1[:, [0, -1]]) > 1e-5 * f1[:, [0, -1]]), c1 / f1
