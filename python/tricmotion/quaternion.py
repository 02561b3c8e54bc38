"""Unit quaternions (w, x, y, z) and the continuous 6D rotation, vectorised numpy over any leading dims.

Conventions follow HumanML3D: Hamilton product, `qrot(q, v)` rotates v by q (q v q^-1), and the 6D
rotation of a matrix is its first two columns, concatenated.
"""
import numpy as np


def qmul(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Hamilton product q * r. (..., 4) x (..., 4) -> (..., 4), broadcasting."""
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    rw, rx, ry, rz = np.moveaxis(r, -1, 0)
    return np.stack((
        qw * rw - qx * rx - qy * ry - qz * rz,
        qw * rx + qx * rw + qy * rz - qz * ry,
        qw * ry - qx * rz + qy * rw + qz * rx,
        qw * rz + qx * ry - qy * rx + qz * rw,
    ), axis=-1)


def qinv(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion (its conjugate). (..., 4) -> (..., 4)"""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v by unit quaternions q. (..., 4), (..., 3) -> (..., 3), broadcasting."""
    w, u = q[..., :1], q[..., 1:]
    uv = np.cross(u, v)
    return v + 2.0 * (w * uv + np.cross(u, uv))


def qbetween(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The shortest-arc unit quaternion that turns direction u into direction v. (..., 3) x2 -> (..., 4)

    w >= 0 always. Opposite directions (undefined axis) get a half turn about an axis normal to u.
    """
    u, v = np.broadcast_arrays(u, v)
    w = np.sqrt((u * u).sum(-1) * (v * v).sum(-1)) + (u * v).sum(-1)
    q = np.concatenate([w[..., None], np.cross(u, v)], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    opposite = norm[..., 0] <= 1e-12 * np.maximum(np.linalg.norm(u, axis=-1), 1e-300)
    if opposite.any():
        # Half turn about u x (the basis axis least aligned with u).
        uo = u[opposite]
        helper = np.eye(3)[np.argmin(np.abs(uo), axis=-1)]
        axis = np.cross(uo, helper)
        q[opposite] = np.concatenate([np.zeros((len(uo), 1)), axis], axis=-1)
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / norm


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions (normalised first). (..., 4) -> (..., 3, 3)"""
    w, x, y, z = np.moveaxis(q, -1, 0)
    s = 2.0 / (q * q).sum(-1)
    m = np.stack((
        1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
        s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w),
        s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y),
    ), axis=-1)
    return m.reshape(q.shape[:-1] + (3, 3))


def matrix_to_cont6d(m: np.ndarray) -> np.ndarray:
    """The continuous 6D rotation: first column, then second column. (..., 3, 3) -> (..., 6)"""
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def cont6d_to_matrix(d: np.ndarray) -> np.ndarray:
    """Gram-Schmidt back to a rotation matrix (columns x, y, z). (..., 6) -> (..., 3, 3)"""
    x = d[..., 0:3] / np.linalg.norm(d[..., 0:3], axis=-1, keepdims=True)
    z = np.cross(x, d[..., 3:6])
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def quat_to_cont6d(q: np.ndarray) -> np.ndarray:
    """(..., 4) -> (..., 6)"""
    return matrix_to_cont6d(quat_to_matrix(q))
