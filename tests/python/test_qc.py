"""Quality checks: a real clip passes; each kind of corruption fails with a reason that names it."""
import numpy as np
import pytest

from tricmotion.data.qc import QCConfig, check_clip
from tricmotion.paths import FIXTURES


@pytest.fixture
def clip():
    return np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy").astype(np.float64)


def test_real_clip_passes(clip):
    reason, stats = check_clip(clip)
    assert reason is None, reason
    assert 1.4 < stats["height"] < 2.0


def test_too_short_and_non_finite(clip):
    assert "too short" in check_clip(clip[:10])[0]
    bad = clip.copy()
    bad[5, 3, 1] = np.nan
    assert "non-finite" in check_clip(bad)[0]
    assert "shape" in check_clip(clip[:, :21])[0]


def test_unstable_bone_fails(clip):
    bad = clip.copy()
    bad[::2, 20] += (bad[::2, 20] - bad[::2, 18]) * 0.5  # left forearm grows by half every other frame
    reason = check_clip(bad)[0]
    assert "unstable bone length" in reason and "l_elbow-l_wrist" in reason


def test_wrong_units_fail_on_height(clip):
    assert "implausible body height" in check_clip(clip * 0.01)[0]  # metres read as centimetres


def test_teleport_fails(clip):
    bad = clip.copy()
    bad[30:] += np.array([3.0, 0, 0])  # the whole body jumps 3 m sideways
    assert "implausible jump" in check_clip(bad)[0]


def test_floating_feet_fail(clip):
    bad = clip.copy()
    bad[5:, :, 1] += 0.6  # after frame 5 the whole body hovers 60 cm up
    assert "feet off the floor" in check_clip(bad)[0]


def test_thresholds_are_config(clip):
    assert check_clip(clip, QCConfig(min_height=1.95))[0].startswith("implausible body height")


def test_short_bone_stretching_a_centimetre_passes(clip):
    ok = clip.copy()
    bone = ok[:, 3] - ok[:, 0]  # pelvis -> spine1, ~11 cm: a bending spine moves interpolated joints
    ok[:, 3] += bone / np.linalg.norm(bone, axis=-1, keepdims=True) * 0.012 * np.sin(np.arange(len(ok)))[:, None]
    assert check_clip(ok)[0] is None
