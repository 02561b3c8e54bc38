"""The exports' rotation fit (tricmotion.rotation_fit): continuous Euler channels through gimbal lock,
continuous swings past the point opposite the rest direction, the mean arrangement of several child
bones, continuous quaternion signs."""
import numpy as np
import pytest

from tricmotion.data.kinematics import euler_matrices
from tricmotion.motion import target_bone_lengths
from tricmotion.quaternion import quat_to_matrix
from tricmotion.rotation_fit import (continuous_quaternions, euler_zxy_continuous, fit_rotations, matrix_to_quat,
                                     mean_arrangement, nearest_euler, rest_offsets)
from tricmotion.skeleton import PARENTS, RAW_OFFSETS

SKELETON = RAW_OFFSETS * target_bone_lengths()[:, None]


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(np.shape(a) + (3, 3))
    m[..., 0, 0], m[..., 1, 1], m[..., 1, 2], m[..., 2, 1], m[..., 2, 2] = 1, c, -s, s, c
    return m


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(np.shape(a) + (3, 3))
    m[..., 2, 2], m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1] = 1, c, -s, s, c
    return m


def fk(local: np.ndarray, root: np.ndarray, offsets: np.ndarray = SKELETON) -> np.ndarray:
    """Joints (F, 22, 3) of local rotations (F, 22, 3, 3) on the offsets (22, 3)."""
    world = np.empty_like(local)
    pos = np.empty(local.shape[:2] + (3,))
    for j, p in enumerate(PARENTS):
        if p < 0:
            world[:, j], pos[:, j] = local[:, j], root
        else:
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ offsets[j]
    return pos


def test_euler_channels_stay_continuous_through_gimbal_lock():
    """A rotation about X from 0 to 180 degrees with a little Y and Z: x passes 90 degrees, where the
    plain decomposition jumps to the other triple (z and y by 180 degrees)."""
    F = 91
    deg = np.stack([np.linspace(0, 20, F), np.linspace(0, 180, F), np.linspace(0, -30, F)], -1)  # z, x, y
    m = euler_matrices(deg, "ZXY")                                                               # (F, 3, 3)
    got = euler_zxy_continuous(m[:, None])[:, 0]                                                 # (F, 3)
    np.testing.assert_allclose(euler_matrices(got, "ZXY"), m, atol=1e-9)                         # the same rotations
    steps = np.abs(np.diff(got, axis=0))
    assert steps.max() < 5, steps.max(axis=0)
    free = np.abs(deg[:, 1] - 90) > 1e-9                                       # at the lock itself y keeps the last value
    np.testing.assert_allclose(got[free], deg[free], atol=1e-6)                # elsewhere it unwinds to the input


def test_nearest_euler_picks_the_equivalent_triple_and_keeps_y_at_the_lock():
    rng = np.random.default_rng(4)
    deg = np.column_stack([rng.uniform(-170, 170, 50), rng.uniform(-80, 80, 50), rng.uniform(-170, 170, 50)])
    m = euler_matrices(deg, "ZXY")
    other = np.radians(deg) + np.array([np.pi, 0, np.pi]) + np.array([0, np.pi, 0]) - 2 * np.radians(deg) * [0, 1, 0]
    got = nearest_euler(m, other + 0.01)                                       # next to the other triple
    np.testing.assert_allclose(got, other, atol=1e-9)
    # exactly at the lock: y is the previous frame's and z makes up the rest
    lock = euler_matrices(np.array([[40.0, 90.0, 0.0], [40.0, -90.0, 0.0]]), "ZXY")
    got = np.degrees(nearest_euler(lock, np.radians([[0.0, 89.0, 25.0], [0.0, -89.0, 25.0]])))
    np.testing.assert_allclose(got[:, 2], 25.0, atol=1e-9)
    np.testing.assert_allclose(euler_matrices(got, "ZXY"), lock, atol=1e-9)


def test_an_arm_raised_over_the_head_swings_continuously():
    """The right shoulder turns 0 -> 220 degrees about Z: the arm passes straight up, opposite its rest
    direction, where the shortest turn from the rest flips; the fit follows the arm without a jump."""
    F = 45
    local = np.broadcast_to(np.eye(3), (F, 22, 3, 3)).copy()
    local[:, 17] = rot_z(np.radians(np.linspace(0, 220, F)))
    joints = fk(local, np.tile([0.0, 0.9, 0.0], (F, 1)))
    fit = fit_rotations(joints, PARENTS, SKELETON)
    assert fit.max_error < 1e-9
    q = matrix_to_quat(fit.local[:, 17])
    step = np.degrees(2 * np.arccos(np.clip(np.abs((q[1:] * q[:-1]).sum(-1)), 0, 1)))
    assert step.max() < 6, step.max()                                          # 5 degrees a frame, no flip
    degrees = euler_zxy_continuous(fit.local)
    assert np.abs(np.diff(degrees, axis=0)).max() < 6


def test_the_mean_arrangement_fits_several_children_better_than_the_skeletons():
    """Hips and spine1 of a clip whose pelvis bones sit at other angles than the skeleton's rest: the
    Procrustes mean reproduces them (up to the noise); the skeleton's T-pose arrangement does not."""
    rng = np.random.default_rng(5)
    F = 30
    bent = SKELETON[[1, 2, 3]] @ rot_x(0.4).T + np.array([0.0, -0.03, 0.0])    # another rigid arrangement
    lengths = np.linalg.norm(SKELETON[[1, 2, 3]], axis=-1)
    bent = bent / np.linalg.norm(bent, axis=-1, keepdims=True) * lengths[:, None]
    turns = quat_to_matrix(rng.normal(size=(F, 4)) / 2 + [2, 0, 0, 0])        # (F, 3, 3) random-ish turns
    vectors = np.einsum("fab,cb->fca", turns, bent) + 0.002 * rng.normal(size=(F, 3, 3))
    mean = mean_arrangement(vectors, lengths)
    gram = lambda a: a @ a.T  # noqa: E731  (the arrangement up to a rotation)
    np.testing.assert_allclose(gram(mean), gram(bent), atol=2e-4)
    np.testing.assert_allclose(np.linalg.norm(mean, axis=-1), lengths, atol=1e-12)
    # on a whole clip whose pelvis bones sit at those angles: fitted on rest_offsets it is (nearly)
    # exact, on the skeleton's arrangement it is not
    local = np.broadcast_to(np.eye(3), (F, 22, 3, 3)).copy()
    local[:, 0] = turns
    offsets = SKELETON.copy()
    offsets[[1, 2, 3]] = bent
    joints = fk(local, np.zeros((F, 3)), offsets)
    on_skeleton = fit_rotations(joints, PARENTS, SKELETON)
    on_rest = fit_rotations(joints, PARENTS, rest_offsets(joints, PARENTS, SKELETON))
    assert on_skeleton.max_error > 0.02
    assert on_rest.max_error < 1e-9, on_rest.max_error


def test_quaternions_have_no_sign_flips_and_match_the_matrices():
    rng = np.random.default_rng(6)
    q = rng.normal(size=(40, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    m = quat_to_matrix(q)
    np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(m)), m, atol=1e-12)
    small = np.cumsum(0.05 * rng.normal(size=(40, 3, 4)), axis=0) + [1, 0, 0, 0]
    small /= np.linalg.norm(small, axis=-1, keepdims=True)
    small *= np.where(rng.random((40, 3, 1)) < 0.5, -1, 1)                    # random signs
    got = continuous_quaternions(quat_to_matrix(small))
    assert ((got[1:] * got[:-1]).sum(-1) > 0).all() and (got[0, :, 0] >= 0).all()
    np.testing.assert_allclose(quat_to_matrix(got), quat_to_matrix(small), atol=1e-12)


def test_fit_is_exact_on_the_skeleton():
    """Any pose made by forward kinematics on the skeleton's offsets is reproduced exactly."""
    rng = np.random.default_rng(7)
    F = 12
    q = rng.normal(size=(F, 22, 4)) / 3 + [1, 0, 0, 0]
    local = quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))
    joints = fk(local, rng.normal(size=(F, 3)))
    fit = fit_rotations(joints, PARENTS, rest_offsets(joints, PARENTS, SKELETON))
    assert fit.max_error < 1e-9 and fit.mean_error <= fit.max_error
    np.testing.assert_allclose(fit.fk, joints, atol=1e-9)
    assert pytest.approx(0.0, abs=1e-12) == rest_offsets(joints, PARENTS, SKELETON)[0].max()


def test_a_several_children_joint_is_held_where_its_least_squares_rotation_swings():
    """The golden lie-down (the Blender check's clip, first 16 frames; tests/golden/bvh.json): a
    generated pelvis whose hips sit behind it. Where the plain least-squares rotation of a pelvis or
    spine3 turns more than PRIOR_GAIN beyond the held one, the fit takes the held one, and that
    frame's turn shrinks; everywhere else the fit is the plain one (test_fit_is_exact_on_the_skeleton)."""
    import json

    from tricmotion import rotation_fit as rf
    from tricmotion.paths import REPO_ROOT

    case = next(c for c in json.loads((REPO_ROOT / "tests" / "golden" / "bvh.json").read_text())["cases"]
                if c["name"] == "lie-down")
    joints = np.reshape(case["joints"], (case["frames"], 22, 3))
    rest = np.reshape(case["rest"], (22, 3))
    taken = []
    plain = rf.held

    def spy(best, previous, r, t):
        out = plain(best, previous, r, t)
        if out is not best:
            taken.append((rf.turn_angle(previous, best), rf.turn_angle(previous, out)))
        return out

    rf.held = spy
    try:
        fit_rotations(joints, case["parents"], rest)
    finally:
        rf.held = plain
    assert taken, "the golden lie-down no longer exercises the held fit"
    for swing, kept in taken:
        assert kept < swing - rf.PRIOR_GAIN and kept < 45, (swing, kept)
