"""The sparse Gram route of a large real block against the dense eigen route, and its memory.

On the two-stage reducer g2 (49 teeth) and g3 (25 teeth) share the intermediate shaft, so
their lines form one real block of 171 lines, two meshes and 200 variables.  The sparse route
(:class:`GramMap`) works in a basis of the 176 variables that some line sees; its weights
must be the dense route's eigenvalues to LAPACK's round-off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gearmj.analytic.description.files import load_train
from gearmj.analytic.excitation.gearspeeds import train_gear_specs
from gearmj.analytic.excitation.production import production_model
from gearmj.analytic.lti.assembly import train_force_outputs, train_system
from gearmj.analytic.population import blockweights, distribution
from gearmj.analytic.population.blockweights import GramMap, _range_basis, stacked_weights
from gearmj.analytic.population.distribution import output_response, population

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: LAPACK's symmetric eigenvalues carry an absolute error of a few n eps ||G||: with n = 200
#: and eps = 2.2e-16 that is 4.4e-14 of the largest weight; 1e-13 allows a factor ~2
ROUND_OFF = 1e-13


@pytest.fixture(scope="module")
def reducer():
    train = load_train(EXAMPLES / "two_stage.toml")
    system = train_system(train)
    outputs = train_force_outputs(train, system)
    model = production_model(train_gear_specs(train), 7)
    large = [b for b in model.blocks if b.coef.shape[2] > blockweights.LARGE_BLOCK]
    return system, outputs, model, large


def _H(model, system, outputs, speeds):
    w = speeds[:, None] * 2 * np.pi / 60.0 / model.denominator * model.line_units[None, :]
    H = output_response(system, outputs, w.ravel())
    return H.reshape(speeds.size, model.line_units.size, model.n_mesh, -1)


def test_the_reducer_has_one_large_real_block(reducer):
    *_, large = reducer
    assert len(large) == 1 and not large[0].circular
    assert large[0].coef.shape == (171, 2, 200)


def test_range_basis_is_orthonormal_and_spans_what_the_lines_see(reducer):
    *_, large = reducer
    coef = large[0].coef
    q = _range_basis(coef)
    rc = np.concatenate([coef.real, coef.imag], axis=0).reshape(-1, coef.shape[2])
    s = np.linalg.svd(rc, compute_uv=False)
    rank = int(np.count_nonzero(s > max(rc.shape) * np.finfo(float).eps * s[0]))
    assert q.shape == (200, rank) and rank == 176
    assert np.allclose(q.T @ q, np.eye(rank), atol=1e-14, rtol=0)
    assert np.linalg.norm(rc - rc @ q @ q.T) <= 1e-13 * s[0]
    # most variables keep their own unit vector, so the coefficients stay sparse
    assert np.count_nonzero(np.isclose(np.abs(q).max(axis=0), 1.0)) >= rank - 20


def test_sparse_gram_weights_are_the_dense_eigenvalues(reducer):
    system, outputs, model, large = reducer
    speeds = np.array([300.0, 1317.0, 2864.0, 6000.0])
    H = _H(model, system, outputs, speeds)
    gm = GramMap.of(large[0])
    fast = -np.sort(-gm.weights(H), axis=-1)                        # (S, nout, 166)
    full = -np.sort(-stacked_weights(H, large, False), axis=-1)     # (S, nout, 200)
    top = full.max(axis=-1, keepdims=True)
    assert fast.shape[-1] == gm.size < gm.rank
    assert np.all(np.abs(fast - full[..., :gm.size]) <= ROUND_OFF * top)
    assert np.all(full[..., gm.size:] <= ROUND_OFF * top)   # what the bases leave out is 0
    assert np.all(fast.sum(-1) == pytest.approx(full.sum(-1), rel=ROUND_OFF))


def test_groups_capped_by_their_lines(reducer):
    """Five lines of the reducer each see four variables that no other line sees: each such
    group has rank 2 (the real and imaginary parts of one line), so the solved matrices
    have 176 - 5 x 2 = 166 rows; without the compression every case is solved at 176 and
    the ten extra weights are zeros to round-off."""
    system, outputs, model, large = reducer
    gm = GramMap.of(large[0])
    assert [(lines.size, c.shape[-1]) for lines, c in gm.groups] == [(1, 4)] * 5
    assert (gm.rank, gm.n_keep, gm.size) == (176, 156, 166)
    H = _H(model, system, outputs, np.array([300.0, 2500.0, 6000.0]))
    plain = GramMap.of(large[0], compress=False)
    assert plain.size == plain.rank == 176 and not plain.groups
    a = -np.sort(-plain.weights(H), axis=-1)
    b = -np.sort(-gm.weights(H), axis=-1)
    top = a[..., :1]
    assert np.all(np.abs(a[..., :166] - b) <= ROUND_OFF * top)
    assert np.all(a[..., 166:] <= ROUND_OFF * top)
    # the solved matrices are the Gram matrices in another orthonormal basis: same trace
    G, S = gm.gram_matrices(H), gm.solved_matrices(H)
    assert S.shape[1:] == (166, 166)
    assert np.allclose(np.trace(S, axis1=1, axis2=2), np.trace(G, axis1=1, axis2=2),
                       rtol=ROUND_OFF, atol=0)


def test_batches_do_not_change_the_weights(reducer, monkeypatch):
    system, outputs, model, large = reducer
    speeds = np.array([700.0, 2000.0, 4100.0])
    H = _H(model, system, outputs, speeds)
    gm = GramMap.of(large[0])
    one = gm.weights(H)
    monkeypatch.setattr(blockweights, "WORK_BYTES", 1)     # one case a batch
    assert np.array_equal(gm.weights(H), one)
    dense = stacked_weights(H, large, False)
    monkeypatch.setattr(blockweights, "WORK_BYTES", 10 ** 12)
    assert np.array_equal(stacked_weights(H, large, False), dense)


def test_percentiles_equal_the_dense_route(reducer, monkeypatch):
    """Mean and percentiles through the sparse route against the same statistics with the
    large block solved densely (padded in the common stack): equal within gchisq's stated
    quantile accuracy of 1e-9 relative."""
    system, outputs, model, _ = reducer
    speeds = np.array([450.0, 1800.0, 5200.0])
    fast = population(model, system, speeds, outputs=outputs, threads=1)
    monkeypatch.setattr(distribution, "LARGE_BLOCK", 10 ** 6)
    dense = population(model, system, speeds, outputs=outputs, threads=1)
    assert np.allclose(fast.mean_rms, dense.mean_rms, rtol=1e-9, atol=0)
    for p in fast.percentiles:
        assert np.allclose(fast.percentiles[p], dense.percentiles[p], rtol=1e-9, atol=0)


def test_a_chunk_costs_a_bounded_memory(reducer):
    """32 speeds of the reducer: the dense route's response array alone is 280 MB; the
    sparse route keeps its batches within WORK_BYTES (16 MiB), beside the responses of the
    chunk (32 speeds x 479 lines x 2 meshes x 16 outputs, 7.8 MB): the traced peak stays
    below 64 MB."""
    import tracemalloc

    system, outputs, model, _ = reducer
    speeds = np.linspace(300.0, 6000.0, distribution.CHUNK_SPEEDS)
    tracemalloc.start()
    try:
        lam, _ = distribution.population_weights(model, system, speeds, outputs=outputs)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert lam.shape[:2] == (speeds.size, 16)
    assert peak < 64e6, peak
