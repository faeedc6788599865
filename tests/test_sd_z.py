"""The loaded MC's ``z`` of an SD against the LPTV reference."""

import math

from gearmj.cli.loaded_reference import sd_z


def test_z_from_the_interval_and_the_widened_reference():
    se = 0.1
    ci = (2.0 - 1.959963984540054 * se, 2.0 + 1.959963984540054 * se)
    # reference 1.9 widened by a +4 % variance bias: 1.9 sqrt(1.04)
    assert math.isclose(sd_z(2.0, ci, 1.9, 0.04), (2.0 - 1.9 * math.sqrt(1.04)) / se,
                        rel_tol=1e-12)


def test_no_z_without_scatter_beyond_round_off():
    """Rollouts without a random error are one orbit: their spread is round-off, and a z
    would divide a deterministic difference by it (it came out 5.9e14)."""
    v = 3.0e3
    assert math.isnan(sd_z(v, (v * (1 - 1e-15), v * (1 + 1e-15)), 2.9e3, 0.0))
    assert math.isnan(sd_z(v, (v, v), 2.9e3, 0.0))
    assert math.isnan(sd_z(v, (None, None), 2.9e3, 0.0))
    assert not math.isnan(sd_z(v, (v * 0.99, v * 1.01), 2.9e3, 0.0))
