"""glTF binary export (tricmotion.glb_export): the container, the document, and the animation's forward
kinematics against the clip. (three's GLTFLoader reads it in tests/web/exports-golden.test.ts, Blender
in test_blender.py.)"""
import struct

import numpy as np
import pytest

from tricmotion.blender_check import half_frame_fk, smooth_steps
from tricmotion.glb_export import glb_with_fit, read_glb
from tricmotion.motion import fit_bones, target_bone_lengths
from tricmotion.paths import FIXTURES
from tricmotion.skeleton import FPS, JOINT_NAMES, PARENTS, RAW_OFFSETS

SKELETON = RAW_OFFSETS * target_bone_lengths()[:, None]


@pytest.fixture(scope="module")
def clip():
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:30]
    return fit_bones(joints, SKELETON).astype(np.float64)


def test_the_container_and_the_document(clip):
    data, fit = glb_with_fit(clip, PARENTS, JOINT_NAMES, FPS, "a title", SKELETON)
    magic, version, total = struct.unpack_from("<III", data)
    assert (magic, version, total) == (0x46546C67, 2, len(data)) and len(data) % 4 == 0
    doc, binary = read_glb(data)
    assert doc["asset"]["version"] == "2.0" and doc["asset"]["extras"]["title"] == "a title"
    assert doc["asset"]["extras"]["fit_error_m"]["max"] == pytest.approx(fit.max_error, abs=1e-6)
    assert [n["name"] for n in doc["nodes"]] == list(JOINT_NAMES)
    assert doc["scenes"][0]["nodes"] == [0] and doc["skins"][0]["joints"] == list(range(22))
    for j, p in enumerate(PARENTS):                                            # the hierarchy is the skeleton's
        if p >= 0:
            assert j in doc["nodes"][p]["children"]
    assert all(v["byteOffset"] % 4 == 0 and v["byteOffset"] + v["byteLength"] <= len(binary) for v in doc["bufferViews"])
    anim = doc["animations"][0]
    targets = {(c["target"]["node"], c["target"]["path"]) for c in anim["channels"]}
    with_children = {p for p in PARENTS if p >= 0}
    assert targets == {(0, "translation")} | {(j, "rotation") for j in with_children}
    times = doc["accessors"][anim["samplers"][0]["input"]]
    assert times["count"] == 30 and times["min"] == [0.0] and times["max"][0] == pytest.approx(29 / FPS)
    assert {s["interpolation"] for s in anim["samplers"]} == {"LINEAR"}


def test_whole_and_half_frames(clip):
    data, fit = glb_with_fit(clip, PARENTS, JOINT_NAMES, FPS, "", SKELETON)
    assert fit.max_error < 0.03                                                # a mocap clip: nearly rigid pelvis/spine3
    half = half_frame_fk(data)                                                 # (F-1, 22, 3)
    midpoint = (fit.fk[1:] + fit.fk[:-1]) / 2
    smooth = smooth_steps(clip, PARENTS)
    assert smooth.sum() > 20
    assert np.linalg.norm(half - midpoint, axis=-1)[smooth].max() < 0.02      # where it moves smoothly: near the chord


def test_bad_input(clip):
    with pytest.raises(ValueError, match="fps must be positive"):
        glb_with_fit(clip, PARENTS, JOINT_NAMES, 0)
    with pytest.raises(ValueError, match="non-finite"):
        glb_with_fit(clip * np.nan, PARENTS, JOINT_NAMES, FPS)
    with pytest.raises(ValueError, match=r"offsets must be \(22, 3\)"):
        glb_with_fit(clip, PARENTS, JOINT_NAMES, FPS, offsets=SKELETON[:3])
    with pytest.raises(ValueError, match="not a glTF 2 binary"):
        read_glb(b"glTF" + bytes(20))


def test_a_stretched_fit_animates_the_translations_of_the_pelvis_and_spine3_children():
    """A clip no rigid skeleton fits (the left leg 8 cm off the pelvis over its second half): the six
    children of pelvis and spine3 get translation channels, and glTF's interpolation stays on the chord."""
    joints = np.load(FIXTURES / "humanml3d" / "new_joints" / "000000.npy")[:40].astype(np.float64)
    joints[20:, [1, 4, 7, 10], 0] += 0.08
    data, fit = glb_with_fit(joints, PARENTS, JOINT_NAMES, FPS)
    assert sorted(fit.stretched) == [1, 2, 3, 12, 13, 14] and fit.max_error < 1e-6
    doc, _ = read_glb(data)
    targets = {(c["target"]["node"], c["target"]["path"]) for c in doc["animations"][0]["channels"]}
    assert {j for j, path in targets if path == "translation"} == {0, 1, 2, 3, 12, 13, 14}
    half = half_frame_fk(data)
    smooth = smooth_steps(joints, PARENTS)
    assert np.linalg.norm(half - (fit.fk[1:] + fit.fk[:-1]) / 2, axis=-1)[smooth].max() < 0.02
