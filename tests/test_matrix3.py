"""Closed-form 3 x 3 determinants and solves: analytic answers, agreement with LAPACK, and the same
bits whatever the arrays' addresses."""
import numpy as np
import pytest

from curlsculpt.core.flow.motion import rotation_matrix
from curlsculpt.core.geometry.matrix3 import det3, solve3


def _well_conditioned(k, seed=0):
    rng = np.random.default_rng(seed)
    return np.eye(3)[None] * 2.0 + rng.uniform(-0.5, 0.5, (k, 3, 3))


def test_det3_of_diagonal_triangular_and_rotation_matrices_is_analytic():
    diag = np.zeros((2, 3, 3))
    diag[0][np.diag_indices(3)] = [2.0, 3.0, 5.0]
    diag[1][np.diag_indices(3)] = [-0.5, 4.0, 0.25]
    assert det3(diag).tolist() == [30.0, -0.5]                       # exact: one product survives
    upper = np.triu(np.arange(1.0, 10.0).reshape(3, 3))[None]
    assert det3(upper).tolist() == [1.0 * 5.0 * 9.0]
    rot = np.stack([rotation_matrix(a, t) for a, t in (((0, 0, 1), 0.3), ((1, 2, 3), 2.0))])
    assert det3(rot) == pytest.approx([1.0, 1.0], abs=4e-16)
    swapped = np.eye(3)[[1, 0, 2]][None]
    assert det3(swapped).tolist() == [-1.0]


def test_det3_and_solve3_agree_with_lapack():
    m = _well_conditioned(500)
    b = np.random.default_rng(1).normal(size=(500, 3))
    assert np.allclose(det3(m), np.linalg.det(m), rtol=1e-13, atol=0)
    x = solve3(m, b)
    assert np.abs(x - np.linalg.solve(m, b[:, :, None])[:, :, 0]).max() <= 1e-13
    assert np.abs(np.einsum("kij,kj->ki", m, x) - b).max() <= 1e-13   # the residual itself


def test_solve3_of_a_singular_matrix_gives_non_finite_rows_only_there():
    m = _well_conditioned(3)
    m[1] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = solve3(m, np.ones((3, 3)))
    assert np.isfinite(x[[0, 2]]).all() and not np.isfinite(x[1]).any()


@pytest.mark.parametrize("shift", [1, 3, 5, 7])
def test_det3_and_solve3_give_the_same_bits_at_any_address(shift):
    """The suspected bug: LAPACK's kernels for some CPUs may round with the buffer's address, so one solve
    could differ from the next (in CI a drag scene played to two meshes in one process).  Here the same
    numbers at another offset in memory give the same bits."""
    m = _well_conditioned(64, seed=2)
    b = np.random.default_rng(3).normal(size=(64, 3))
    buf_m = np.empty(m.size + 8)
    buf_b = np.empty(b.size + 8)
    m2 = buf_m[shift:shift + m.size].reshape(m.shape)
    b2 = buf_b[shift:shift + b.size].reshape(b.shape)
    m2[...], b2[...] = m, b
    assert np.array_equal(det3(m2), det3(m)) and np.array_equal(solve3(m2, b2), solve3(m, b))


@pytest.mark.parametrize("m, b, message", [
    (np.zeros((4, 3)), np.zeros((4, 3)), r"matrices must have shape \(k, 3, 3\), got \(4, 3\)"),
    (np.zeros((4, 3, 3)), np.zeros((3, 3)), r"vectors must have shape \(4, 3\).*got \(3, 3\)"),
])
def test_wrong_shapes_are_refused(m, b, message):
    with pytest.raises(ValueError, match=message):
        solve3(m, b)
