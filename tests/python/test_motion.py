"""HumanML3D features: conformance with HumanML3D's own clips, the 2D layout, mirroring, bad input."""
import numpy as np
import pytest
import torch

from tricmotion import motion
from tricmotion.motion import (features_from_2d, features_to_2d, features_to_joints, features_to_joints_torch,
                               joints_to_features, mirror_joints, normalize_joints)
from tricmotion.paths import FIXTURES
from tricmotion.quaternion import qrot

HML = FIXTURES / "humanml3d"
# HumanML3D's own code on its own joints lands at 2e-4 and 1.3e-2 (the clips lack their last raw frame,
# which the smoothed facing of the last frames depends on).
JOINTS_TO_FEATURES_TOL = {"000000": 1e-3, "012314": 2e-2}


def load(cid: str) -> tuple[np.ndarray, np.ndarray]:
    return np.load(HML / "new_joints" / f"{cid}.npy"), np.load(HML / "new_joint_vecs" / f"{cid}.npy")


@pytest.fixture(scope="module")
def clip():
    return load("012314")[0].astype(np.float64)


# ------------------------------------------------------------------------------- conformance

@pytest.mark.parametrize("cid", sorted(JOINTS_TO_FEATURES_TOL))
def test_features_to_joints_reproduces_new_joints(cid):
    joints, features = load(cid)
    assert np.abs(features_to_joints(features) - joints).max() <= 1e-4


@pytest.mark.parametrize("cid", sorted(JOINTS_TO_FEATURES_TOL))
def test_joints_to_features_reproduces_new_joint_vecs(cid):
    joints, features = load(cid)
    ours = joints_to_features(joints)
    assert ours.shape == (len(joints) - 1, 263) and ours.dtype == np.float32
    err = np.abs(ours - features[:-1])
    assert err.max() <= JOINTS_TO_FEATURES_TOL[cid], {k: err[:, s].max() for k, s in motion.FEATURE_BLOCKS.items()}
    assert (ours[:, motion.CONTACT] == features[:-1, motion.CONTACT]).all()


def test_target_bones_file_is_frame_0_of_000000(tmp_path):
    regenerated = motion.write_target_bones(path=tmp_path / "bones.json")
    np.testing.assert_allclose(motion.target_bone_lengths(), regenerated, atol=1e-7)
    np.testing.assert_allclose(motion.bone_lengths(load("000000")[0][0].astype(np.float64)), regenerated, atol=1e-7)


# ------------------------------------------------------------------------------- normalisation

def moved(joints: np.ndarray) -> np.ndarray:
    """The same motion by a taller subject, elsewhere in the room, facing another way."""
    a = 2.1
    yaw = np.array([np.cos(a / 2), 0.0, np.sin(a / 2), 0.0])
    return 1.17 * qrot(yaw, joints) + np.array([3.0, 0.4, -1.5])


def test_normalisation(clip):
    out = normalize_joints(moved(clip))
    np.testing.assert_allclose(motion.bone_lengths(out), np.broadcast_to(motion.target_bone_lengths(), out.shape[:2]),
                               atol=1e-9)
    assert abs(out[..., 1].min()) < 1e-12
    np.testing.assert_allclose(out[0, 0, [0, 2]], 0.0, atol=1e-12)
    across = (out[0, 2] - out[0, 1]) + (out[0, 17] - out[0, 16])   # right minus left
    forward = np.cross([0.0, 1.0, 0.0], across)
    np.testing.assert_allclose(forward / np.linalg.norm(forward), [0, 0, 1], atol=1e-9)
    # HumanML3D's joints are already normalised.
    assert np.abs(normalize_joints(clip) - clip).max() < 1e-5


def test_features_ignore_placement_and_size(clip):
    np.testing.assert_allclose(joints_to_features(moved(clip)), joints_to_features(clip), atol=1e-4)


def test_features_recover_the_normalised_joints(clip):
    joints = moved(clip)
    recovered = features_to_joints(joints_to_features(joints))
    assert np.abs(recovered - normalize_joints(joints)[:-1]).max() < 1e-5


def test_feet_threshold():
    joints = load("000000")[0]
    assert joints_to_features(joints, feet_threshold=0.0)[:, motion.CONTACT].sum() == 0
    assert (joints_to_features(joints, feet_threshold=1e9)[:, motion.CONTACT] == 1).all()


# ------------------------------------------------------------------------------- mirroring

def test_mirror_twice_is_identity(clip):
    np.testing.assert_array_equal(mirror_joints(mirror_joints(clip)), clip)
    m = mirror_joints(clip)
    np.testing.assert_array_equal(m[:, 1, 0], -clip[:, 2, 0])   # l_hip <- mirrored r_hip
    np.testing.assert_array_equal(m[:, 0, 1:], clip[:, 0, 1:])


def test_mirrored_features_recover_the_mirrored_joints(clip):
    mirrored = mirror_joints(clip)
    recovered = features_to_joints(joints_to_features(mirrored))
    assert np.abs(recovered - normalize_joints(mirrored)[:-1]).max() < 1e-5
    # The target skeleton is not quite symmetric (left/right bones differ by up to 9 mm), so the
    # normalised mirror is the mirror up to a few cm, and far from the unmirrored clip.
    assert np.abs(recovered - mirrored[:-1]).max() < 0.06
    assert np.abs(recovered - clip[:-1]).max() > 0.5


# ------------------------------------------------------------------------------- torch recovery

def test_torch_recovery_matches_numpy_batched():
    feats = np.stack([load(cid)[1][:116] for cid in ("000000", "012314")]).astype(np.float32)  # (2, 116, 263)
    out = features_to_joints_torch(torch.from_numpy(feats))
    assert out.shape == (2, 116, 22, 3)
    for b in range(2):
        np.testing.assert_allclose(out[b].numpy(), features_to_joints(feats[b]), atol=2e-5)


def test_torch_recovery_is_differentiable():
    feats = torch.from_numpy(load("012314")[1][:4].astype(np.float64))[None].requires_grad_()
    assert torch.autograd.gradcheck(features_to_joints_torch, (feats,))


# ------------------------------------------------------------------------------- 2D layout

def test_2d_layout_and_round_trip():
    feats = np.stack([load(cid)[1][:100] for cid in ("000000", "012314")])[None]    # (1, 2, 100, 263)
    x = features_to_2d(feats)
    assert x.shape == (1, 2, 100, 22, 12)
    np.testing.assert_array_equal(x[..., 0, 0:4], feats[..., 0:4])
    np.testing.assert_array_equal(x[..., 0, 4:8], feats[..., 259:263])
    np.testing.assert_array_equal(x[..., 0, 8], 0.0)
    np.testing.assert_array_equal(x[..., 1:, 0:3], feats[..., 4:67].reshape(1, 2, 100, 21, 3))
    np.testing.assert_array_equal(x[..., 1:, 3:9], feats[..., 67:193].reshape(1, 2, 100, 21, 6))
    np.testing.assert_array_equal(x[..., :, 9:12], feats[..., 193:259].reshape(1, 2, 100, 22, 3))
    assert np.abs(features_from_2d(x) - feats).max() <= 1e-6
    t = torch.from_numpy(feats)
    assert torch.equal(features_from_2d(features_to_2d(t)), t)
    assert torch.equal(features_to_2d(t), torch.from_numpy(x))


# ------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("joints, message", [
    (np.zeros((10, 21, 3)), "must be"),
    (np.zeros((10, 22)), "must be"),
    (np.zeros((1, 22, 3)), "at least 2 frames"),
    (np.full((10, 22, 3), np.nan), "NaN"),
    (np.zeros((10, 22, 3)), "degenerate"),
])
def test_bad_joints(joints, message):
    with pytest.raises(ValueError, match=message):
        joints_to_features(joints)


def test_bad_features_and_layout():
    with pytest.raises(ValueError, match="263"):
        features_to_joints(np.zeros((10, 262)))
    with pytest.raises(ValueError, match="NaN"):
        features_to_joints(np.full((10, 263), np.inf))
    with pytest.raises(ValueError, match="263"):
        features_to_joints_torch(torch.zeros(2, 10, 264))
    with pytest.raises(ValueError, match="263"):
        features_to_2d(np.zeros((10, 260)))
    with pytest.raises(ValueError, match="22, 12"):
        features_from_2d(np.zeros((10, 21, 12)))
    with pytest.raises(ValueError, match="must be"):
        mirror_joints(np.zeros((10, 22, 2)))


def test_yaw_velocity_quirk_is_kept():
    """HumanML3D stores arcsin of the yaw step's y part; the yaw quaternions have w >= 0, so the step
    where the (smoothed) facing crosses 180 degrees flips sign and recovery drifts by twice that step."""
    clip = load("000000")[0].astype(np.float64)
    clip = np.concatenate([clip, clip[::-1], clip, clip[::-1]])[:400]
    a = np.linspace(0.0, 2 * np.pi, len(clip))                   # one slow full turn on the spot
    yaw = np.stack([np.cos(a / 2), 0 * a, np.sin(a / 2), 0 * a], axis=-1)[:, None]
    root = clip[:, :1] * np.array([1.0, 0.0, 1.0])
    joints = qrot(yaw, clip - root) + root
    features = joints_to_features(joints)
    err = np.abs(features_to_joints(features) - normalize_joints(joints)[:-1]).max(axis=(1, 2))
    k = int(np.argmax(err > 1e-4))                               # first frame that drifts
    assert 0 < k and err[:k].max() < 1e-5 and err[k:].min() > 1e-3
    step = features[:, 0]                                        # step k-1 takes frame k-1 to k
    assert np.sign(step[k - 1]) == -np.sign(step[k - 2]) == -np.sign(step[k])
