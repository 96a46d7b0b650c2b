"""The pseudo-inverse rule of redundancy.linalg against numpy's SVD pseudo-inverse."""

from __future__ import annotations

import numpy as np
import pytest

from redundancy.kinematics.linalg import pseudo_inverse


@pytest.mark.parametrize("shape", [(2, 3), (3, 7), (6, 7)])
def test_away_from_singularities_it_is_moore_penrose(shape):
    rng = np.random.default_rng(sum(shape))
    J = rng.normal(size=shape)
    inv = pseudo_inverse(J, singular_threshold=1e-6, max_damping=1e-3)
    np.testing.assert_allclose(inv.pinv, np.linalg.pinv(J), atol=1e-12)
    N = inv.null_projector
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(N, N.T, atol=1e-12)
    assert inv.damping == 0.0
    assert inv.min_singular_value == pytest.approx(np.linalg.svd(J, compute_uv=False).min())


def test_near_a_singularity_it_is_damped_and_bounded():
    J = np.array([[1.0, 1.0, 1.0], [0.0, 1e-9, 0.0]])  # nearly rank 1
    inv = pseudo_inverse(J, singular_threshold=1e-2, max_damping=1e-1)
    assert inv.damping == pytest.approx((1 - (inv.min_singular_value / 1e-2) ** 2) * 1e-2)
    assert np.all(np.isfinite(inv.pinv)) and np.abs(inv.pinv).max() < 1e3
    expected = J.T @ np.linalg.inv(J @ J.T + inv.damping * np.eye(2))
    np.testing.assert_allclose(inv.pinv, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(inv.null_projector @ inv.null_projector, inv.null_projector, atol=1e-9)


def test_exactly_singular_without_damping_is_truncated():
    J = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    inv = pseudo_inverse(J, singular_threshold=0.0, max_damping=0.0)
    np.testing.assert_allclose(inv.pinv, np.linalg.pinv(J), atol=1e-12)
    assert inv.min_singular_value == 0.0


def test_the_fast_eigh_is_numpys_eigh():
    """linalg calls numpy's eigh kernel without its wrapper: it must give numpy's answer (this
    guards the private entry point against a numpy release that changes it)."""
    from redundancy.compat import eigh as _eigh

    rng = np.random.default_rng(7)
    for m in (2, 3, 6):
        B = rng.normal(size=(m, 7))
        G = B @ B.T
        w, U = _eigh(G)
        w_ref, U_ref = np.linalg.eigh(G)
        np.testing.assert_array_equal(w, w_ref)
        np.testing.assert_array_equal(np.abs(U), np.abs(U_ref))
