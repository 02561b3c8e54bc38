"""BVH export (tricmotion.bvh_export): round trips through the project's own BVH reader, the rotation
solvers, Euler unwrapping, bad input. The rotation fit itself: test_rotation_fit.py."""
import numpy as np
import pytest

from tricmotion.bvh_export import best_rotation, bvh_with_fit, children_of, depth_first, euler_zxy, shortest_arc, to_bvh
from tricmotion.data.bvh import bvh_positions, parse_bvh
from tricmotion.data.kinematics import euler_matrices
from tricmotion.paths import FIXTURES
from tricmotion.quaternion import quat_to_matrix
from tricmotion.skeleton import FPS, JOINT_NAMES, PARENTS

TOL = 1e-4  # metres


def read_back(text: str) -> np.ndarray:
    """The 22 t2m joints (F, 22, 3) from the BVH's forward kinematics (project reader)."""
    bvh = parse_bvh(text)
    pos = bvh_positions(bvh)
    return pos[:, [bvh.skeleton.index(n) for n in JOINT_NAMES]]


def random_rotations(rng, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return quat_to_matrix(q)


@pytest.mark.parametrize("clip_id", ["000000", "012314"])
def test_round_trip_humanml3d_clip(clip_id):
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / f"{clip_id}.npy")
    text, max_error = to_bvh(joints, PARENTS, JOINT_NAMES, FPS)
    back = read_back(text)
    assert back.shape == joints.shape
    assert np.abs(back - joints).max() < TOL
    assert max_error < TOL
    bvh = parse_bvh(text)
    assert bvh.num_frames == len(joints) and bvh.frame_time == pytest.approx(1 / FPS)


def test_layout_matches_the_browser_conventions():
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:3]
    text, _ = to_bvh(joints, PARENTS, JOINT_NAMES, FPS)
    skel = parse_bvh(text).skeleton
    order = depth_first(children_of(PARENTS))
    joint_nodes = [n for n in skel.names if not n.endswith(".end")]
    assert joint_nodes == [JOINT_NAMES[j] for j in order]
    assert skel.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    assert all(skel.channels[skel.index(n)] == ("Zrotation", "Xrotation", "Yrotation") for n in joint_nodes[1:])
    # without a skeleton the offsets are frame 0's bone vectors (HumanML3D clips keep their bones, so the
    # mean arrangement at pelvis and spine3 is frame 0's); one End Site on each leaf, 5 cm along its bone
    for j, p in enumerate(PARENTS):
        if p >= 0:
            np.testing.assert_allclose(skel.offsets[skel.index(JOINT_NAMES[j])], joints[0, j] - joints[0, p], atol=1e-6)
    leaves = [JOINT_NAMES[j] for j in range(22) if not children_of(PARENTS)[j]]
    assert sorted(n[:-4] for n in skel.names if n.endswith(".end")) == sorted(leaves)
    assert all(np.linalg.norm(skel.offsets[skel.index(f"{n}.end")]) == pytest.approx(0.05, abs=1e-6) for n in leaves)
    assert "-0.000000" not in text and text.endswith("\n")


def test_changed_bone_lengths_keep_directions_and_report_the_error():
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy").astype(np.float64)
    stretched = joints.copy()
    # from frame 1 on the left shin is 3 cm longer: the foot (and its child) move along the bone
    shin = stretched[1:, 7] - stretched[1:, 4]
    shift = 0.03 * shin / np.linalg.norm(shin, axis=-1, keepdims=True)
    stretched[1:, [7, 10]] += shift[:, None]
    text, max_error = to_bvh(stretched, PARENTS, JOINT_NAMES, FPS)
    back = read_back(text)
    actual = np.linalg.norm(back - stretched, axis=-1)
    assert max_error == pytest.approx(actual.max(), abs=TOL)
    assert 0.02 < max_error < 0.04
    # every other joint is still where the clip has it, and the shin points where the clip's does
    others = [j for j in range(22) if j not in (7, 10)]
    assert actual[:, others].max() < TOL
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(unit(back[:, 7] - back[:, 4]), unit(joints[:, 7] - joints[:, 4]),
                               atol=1e-5)                                       # 6 decimals in the file


def test_a_clip_that_turns_round_has_no_euler_jumps():
    base = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[0].astype(np.float64)
    yaw = np.linspace(0, 3 * 2 * np.pi, 120)                                   # three full turns about Y
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 2], R[:, 1, 1], R[:, 2, 0], R[:, 2, 2] = c, s, 1, -s, c
    joints = np.einsum("fab,jb->fja", R, base - base[0]) + base[0]
    text, max_error = to_bvh(joints, PARENTS, JOINT_NAMES, FPS)
    assert max_error < TOL and np.abs(read_back(text) - joints).max() < TOL
    bvh = parse_bvh(text)
    motion = bvh.motion[:, 3:]                                                 # all rotation channels, degrees
    assert np.abs(np.diff(motion, axis=0)).max() < 90                          # no 360-degree jumps
    yaw = bvh.skeleton.channels[0].index("Yrotation")                           # the root's, in its order
    assert abs(bvh.motion[-1, yaw] - bvh.motion[0, yaw]) == pytest.approx(3 * 360, abs=1e-3)   # winds on


def test_single_frame_clip():
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:1]
    text, max_error = to_bvh(joints, PARENTS, JOINT_NAMES, FPS)
    assert max_error < 1e-6 and np.abs(read_back(text) - joints).max() < TOL
    assert parse_bvh(text).num_frames == 1


def test_best_rotation_recovers_a_rotation():
    rng = np.random.default_rng(0)
    R = random_rotations(rng, 50)                                               # (50, 3, 3)
    rest = rng.normal(size=(3, 3))
    target = np.einsum("fab,cb->fca", R, rest)
    got = best_rotation(rest, target)
    np.testing.assert_allclose(got, R, atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)
    # a mirrored target set: still a rotation (det +1), never a reflection
    mirrored = target * np.array([-1.0, 1.0, 1.0])
    assert np.allclose(np.linalg.det(best_rotation(rest, mirrored)), 1.0)


def test_shortest_arc():
    rng = np.random.default_rng(1)
    rest = np.array([0.0, -0.4, 0.05])
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    for target in rng.normal(size=(30, 3)):
        m = shortest_arc(rest, target)
        np.testing.assert_allclose(unit(m @ rest), unit(target), atol=1e-10)
        # the shortest turn: its angle is the angle between the two directions (trace = 1 + 2 cos)
        assert np.trace(m) == pytest.approx(1 + 2 * unit(target) @ unit(rest), abs=1e-10)
    np.testing.assert_allclose(shortest_arc(rest, np.zeros(3)), np.eye(3))     # zero target: identity
    np.testing.assert_allclose(shortest_arc(rest, 3 * rest), np.eye(3), atol=1e-12)
    half = shortest_arc(rest, -2 * rest)                                        # opposite: a half turn
    assert np.trace(half) == pytest.approx(-1.0, abs=1e-10)
    np.testing.assert_allclose(unit(half @ rest), -unit(rest), atol=1e-10)


def test_euler_zxy_inverts_the_readers_matrices():
    rng = np.random.default_rng(2)
    deg = np.column_stack([rng.uniform(-180, 180, 200), rng.uniform(-89, 89, 200), rng.uniform(-180, 180, 200)])
    deg = np.concatenate([deg, [[30.0, 90.0, 0.0], [-45.0, -90.0, 0.0]]])     # gimbal lock: y = 0 by convention
    m = euler_matrices(deg, "ZXY")
    back = np.degrees(euler_zxy(m))
    np.testing.assert_allclose(euler_matrices(back, "ZXY"), m, atol=1e-9)
    np.testing.assert_allclose(back[:-2], deg[:-2], atol=1e-8)


@pytest.mark.parametrize("change, message", [
    (lambda j: j[:, :21], r"joints must be \(frames, 22, 3\)"),
    (lambda j: j[:0], "no frames"),
    (lambda j: np.where(np.arange(22)[None, :, None] == 3, np.nan, j), "non-finite"),
])
def test_bad_clips(change, message):
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:4]
    with pytest.raises(ValueError, match=message):
        to_bvh(change(joints), PARENTS, JOINT_NAMES, FPS)


def test_bad_skeleton_and_fps():
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:4]
    with pytest.raises(ValueError, match="fps must be positive"):
        to_bvh(joints, PARENTS, JOINT_NAMES, 0)
    with pytest.raises(ValueError, match="joint names without spaces"):
        to_bvh(joints, PARENTS, ["left hip"] + list(JOINT_NAMES[1:]), FPS)
    bad = list(PARENTS)
    bad[3] = 5
    with pytest.raises(ValueError, match="parents must be -1 for joint 0"):
        to_bvh(joints, bad, JOINT_NAMES, FPS)


def test_the_golden_file_is_what_the_exporter_writes():
    """tests/golden/bvh.json (python -m tricmotion.goldens bvh) ties the page's exporter to this one."""
    from tricmotion.paths import REPO_ROOT
    import json

    golden = json.loads((REPO_ROOT / "tests" / "golden" / "bvh.json").read_text())
    for case in golden["cases"]:
        joints = np.float32(case["joints"]).astype(np.float64).reshape(case["frames"], 22, 3)
        offsets = None if case["offsets"] is None else np.reshape(case["offsets"], (22, 3))
        text, max_error = to_bvh(joints, case["parents"], case["joint_names"], case["fps"], offsets)
        assert text == case["bvh"], case["name"]
        assert max_error == pytest.approx(case["max_error"], abs=1e-12)
        back = read_back(text)
        assert np.linalg.norm(back - joints, axis=-1).max() < max_error + TOL   # the file's FK: the fit error


def test_a_model_skeleton_gives_the_offsets_and_the_error_is_reported():
    """With the skeleton's offsets the single-child bones are the skeleton's; the clip's joints are
    reproduced within the reported error."""
    from tricmotion.motion import fit_bones, target_bone_lengths
    from tricmotion.skeleton import RAW_OFFSETS

    skeleton = RAW_OFFSETS * target_bone_lengths()[:, None]
    joints = fit_bones(np.load(FIXTURES / "humanml3d" / "new_joints" / "012314.npy")[:40], skeleton).astype(np.float64)
    text, max_error = to_bvh(joints, PARENTS, JOINT_NAMES, FPS, skeleton)
    skel = parse_bvh(text).skeleton
    for j in (4, 7, 16, 18, 20):                                                # knee, ankle, shoulder, elbow, wrist
        np.testing.assert_allclose(skel.offsets[skel.index(JOINT_NAMES[j])], skeleton[j], atol=1e-6)
    error = np.linalg.norm(read_back(text) - joints, axis=-1)
    assert error.max() == pytest.approx(max_error, abs=TOL)
    assert max_error < 0.03                                                     # mocap: pelvis/spine3 nearly rigid
    with pytest.raises(ValueError, match=r"offsets must be \(22, 3\)"):
        to_bvh(joints, PARENTS, JOINT_NAMES, FPS, skeleton[:5])


def test_a_root_pitching_through_90_degrees_takes_another_channel_order_and_stays_smooth():
    """ZXY locks at 90 degrees about X (a body lying down); the exporter gives such a joint an order
    away from its lock (rotation_fit.euler_orders) and the file still reads back exactly."""
    from tricmotion.goldens.bvh import SKELETON, synthetic
    from tricmotion.rotation_fit import euler_continuous, euler_zxy_continuous

    joints = synthetic()                       # root pitch 0 -> 160 degrees about X, yaw 0 -> 90
    text, fit = bvh_with_fit(joints, PARENTS, JOINT_NAMES, 20, SKELETON)
    skel = parse_bvh(text).skeleton
    orders = ["".join(c[0] for c in skel.channels[skel.index(n)][-3:]) for n in JOINT_NAMES]
    assert orders[0] != "ZXY" and orders.count("ZXY") >= 18
    step = lambda e: np.abs(np.diff(e[:, 0], axis=0)).max()                                    # noqa: E731
    assert step(euler_zxy_continuous(fit.local)) > 80 > 30 > step(euler_continuous(fit.local, orders))
    assert np.abs(read_back(text) - fit.fk).max() < 1e-5


def moved_hip_clip() -> np.ndarray:
    """HumanML3D 000000 with the left leg (hip, knee, ankle, foot) 8 cm further from the pelvis over
    the second half: no rigid skeleton has that, as a generated lie-down's hips."""
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:40].astype(np.float64)
    joints[20:, [1, 4, 7, 10], 0] += 0.08
    return joints


def test_a_clip_no_rigid_skeleton_fits_is_stretched_and_reads_back_exactly():
    """Where the rigid fit misses by more than STRETCH_TOLERANCE, the children of the pelvis and
    spine3 get position channels at a zero OFFSET (Blender replaces a joint's OFFSET by them, three's
    BVHLoader adds them to it: with a zero OFFSET both read the same, and so does the project's reader)."""
    from tricmotion.rotation_fit import STRETCH_TOLERANCE, fit_rotations, rest_offsets, stretchable

    joints = moved_hip_clip()
    rigid = fit_rotations(joints, PARENTS, rest_offsets(joints, PARENTS))
    assert rigid.max_error > STRETCH_TOLERANCE
    text, fit = bvh_with_fit(joints, PARENTS, JOINT_NAMES, FPS)
    assert fit.stretched == stretchable(PARENTS) and sorted(fit.stretched) == [1, 2, 3, 12, 13, 14]
    assert fit.max_error < 1e-6
    skel = parse_bvh(text).skeleton
    for j in fit.stretched:
        name = JOINT_NAMES[j]
        assert skel.channels[skel.index(name)][:3] == ("Xposition", "Yposition", "Zposition")
        assert np.all(skel.offsets[skel.index(name)] == 0)
    assert sum(len(c) == 6 for c in skel.channels) == 7
    assert np.abs(read_back(text) - joints).max() < 1e-5
    # a clip the rigid skeleton fits keeps the standard file: position channels on the root only
    plain, fit = bvh_with_fit(joints[:20], PARENTS, JOINT_NAMES, FPS)
    assert fit.stretched == () and sum(len(c) == 6 for c in parse_bvh(plain).skeleton.channels) == 1


def test_blender_bone_frames_turn_y_onto_each_bone():
    from tricmotion.rotation_fit import blender_bone_frames

    parents = [-1, 0, 1, 0]
    offsets = np.array([[0, 0, 0], [0, 0.3, 0], [0.0, 0.0, 0.0], [-0.2, 0, 0]], dtype=np.float64)
    ends = np.array([[0, 0, 0], [0, 0, 0], [0, -0.05, 0], [-0.05, 0, 0]], dtype=np.float64)
    B = blender_bone_frames(parents, offsets, ends)
    bone = lambda j: B[j] @ np.array([0.0, 1.0, 0.0])                                          # noqa: E731
    np.testing.assert_allclose(bone(0), np.array([-0.1, 0.15, 0]) / np.hypot(0.1, 0.15), atol=1e-12)  # to the mean of two children
    np.testing.assert_allclose(B[1], np.eye(3), atol=1e-12)                                 # up to a zero-length child: lengthened along Y
    np.testing.assert_allclose(bone(2), [0, -1, 0], atol=1e-12)                             # an End Site straight down
    np.testing.assert_allclose(bone(3), [-1, 0, 0], atol=1e-12)
    assert all(np.linalg.det(b) == pytest.approx(1) for b in B)


def test_the_channel_order_also_keeps_away_from_the_lock_of_the_angles_blender_interpolates():
    """Blender rewrites a joint's rotation R in its bone's rest frame B (B^T R B, in the reversed
    order) and interpolates those angles. On the golden synthetic root (pitching through 90 degrees
    while it turns) and a bone frame an eighth of a turn about Y, the order chosen from the file's
    angles alone swings Blender's by 90 degrees in one step; the one chosen from both keeps both small."""
    from tricmotion.goldens.bvh import SKELETON, rot, synthetic
    from tricmotion.rotation_fit import euler_orders, euler_zxy_continuous, largest_step, relabelled

    _, fit = bvh_with_fit(synthetic(), PARENTS, JOINT_NAMES, 20, SKELETON)
    local = fit.local[:, :1]                                                                     # the root (F, 1, 3, 3)
    B = rot(1, np.radians(np.array([45.0])))
    seen = np.einsum("jba,fjbc,jcd->fjad", B, local, B)
    step = lambda m, order: largest_step(euler_zxy_continuous(relabelled(m, order)))[0]      # noqa: E731
    alone, both = euler_orders(local)[0], euler_orders(local, B)[0]
    assert step(local, alone) < 30 and step(seen, alone[::-1]) > 80
    assert step(local, both) < 40 and step(seen, both[::-1]) < 40
