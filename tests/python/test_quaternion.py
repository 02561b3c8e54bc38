"""Quaternion and 6D helpers against rotation matrices and known values."""
import numpy as np
import pytest

from tricmotion.quaternion import (cont6d_to_matrix, qbetween, qinv, qmul, qrot, quat_to_cont6d,
                                   quat_to_matrix)


@pytest.fixture
def quats():
    q = np.random.default_rng(0).normal(size=(5, 7, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_known_rotation():
    # 90 degrees about +Y takes +X to -Z and +Z to +X (right-handed, Y up).
    q = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])
    np.testing.assert_allclose(qrot(q, np.array([1.0, 0.0, 0.0])), [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(qrot(q, np.array([0.0, 0.0, 1.0])), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)


def test_qrot_and_qmul_match_matrices(quats):
    v = np.random.default_rng(1).normal(size=(5, 7, 3))
    m = quat_to_matrix(quats)
    np.testing.assert_allclose(qrot(quats, v), np.einsum("...ij,...j->...i", m, v), atol=1e-12)
    r = np.roll(quats, 1, axis=0)
    np.testing.assert_allclose(quat_to_matrix(qmul(quats, r)), m @ quat_to_matrix(r), atol=1e-12)
    np.testing.assert_allclose(qmul(quats, qinv(quats)), np.broadcast_to([1.0, 0, 0, 0], quats.shape),
                               atol=1e-12)
    np.testing.assert_allclose(m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-12)


def test_qbetween_turns_u_onto_v():
    rng = np.random.default_rng(2)
    u, v = rng.normal(size=(50, 3)), rng.normal(size=(50, 3)) * 3.0
    q = qbetween(u, v)
    assert (q[:, 0] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)
    np.testing.assert_allclose(qrot(q, unit(u)), unit(v), atol=1e-12)
    # Broadcast one rest direction over many, and the undefined opposite case.
    np.testing.assert_allclose(qrot(qbetween(np.array([0, -1.0, 0]), v), [0, -1, 0]), unit(v), atol=1e-12)
    opp = qbetween(np.array([[0.0, 0.0, 1.0], [1.0, 2.0, 3.0]]), np.array([[0.0, 0.0, -2.0], [-1.0, -2.0, -3.0]]))
    assert np.isfinite(opp).all()
    np.testing.assert_allclose(qrot(opp, [[0, 0, 1.0], [1.0, 2.0, 3.0]]), [[0, 0, -1.0], [-1.0, -2.0, -3.0]],
                               atol=1e-12)


def test_cont6d_is_first_two_columns_and_inverts(quats):
    m = quat_to_matrix(quats)
    d = quat_to_cont6d(quats)
    np.testing.assert_array_equal(d[..., :3], m[..., :, 0])
    np.testing.assert_array_equal(d[..., 3:], m[..., :, 1])
    np.testing.assert_allclose(cont6d_to_matrix(d), m, atol=1e-12)
