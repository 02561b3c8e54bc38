"""Mocap readers (BVH, ASF/AMC), forward kinematics, retargeting to t2m and resampling to 20 fps.

Fixture clips (tests/fixtures/mocap, trimmed from the real archives) are packed into small .tar.xz
files laid out like the real ones, so the whole path from archive member to (T, 22, 3) is tested.
"""
import io
import tarfile

import numpy as np
import pytest

from tricmotion.data import sources
from tricmotion.data.archive import iter_members, list_members, pack_folder as pack
from tricmotion.data.asfamc import asf_positions, parse_amc, parse_asf
from tricmotion.data.bvh import bvh_positions, parse_bvh
from tricmotion.data.retarget import (ACCLAIM_UNIT, RIGS, apply_joint_map, is_t_pose, left_is_left,
                                      resampling, rule_nodes, snap_fps)
from tricmotion.paths import FIXTURES, shared_dir
from tricmotion.skeleton import JOINT_NAMES

MOCAP = FIXTURES / "mocap"
J = JOINT_NAMES.index

# ---- hand-made files with known answers -------------------------------------------------------

TINY_BVH = """HIERARCHY
ROOT hips
{
  OFFSET 0 5 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 0 0 0
0 0 0 0 0 0 0 90 0
0 0 0 90 90 0 0 0 0
"""

TINY_ASF = """:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name thigh
     direction 0 -1 0
     length 4
     axis 0 0 0 XYZ
     dof rx ry rz
  end
  begin
     id 2
     name shin
     direction 0 -2 0
     length 3
     axis 0 90 0 XYZ
     dof rx
  end
:hierarchy
  begin
    root thigh
    thigh shin
  end
"""

TINY_AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 0 10 0 0 0 0
thigh 0 0 0
shin 0
2
root 0 10 0 0 0 0
thigh 90 0 0
shin 0
3
root 1 10 0 0 0 0
thigh 0 0 0
shin 90
4
root 0 10 0 90 0 90
thigh 0 0 0
shin 0
"""


def test_bvh_forward_kinematics_on_a_known_chain():
    bvh = parse_bvh(TINY_BVH)
    assert bvh.skeleton.names == ("hips", "knee", "knee.end")
    assert bvh.num_frames == 4 and bvh.fps == 2.0
    p = bvh_positions(bvh)
    # position channels replace the root's OFFSET
    np.testing.assert_allclose(p[0], [[0, 0, 0], [0, -10, 0], [0, -20, 0]], atol=1e-9)
    # root at (1,2,3) turned 90 deg about Z: the leg points along +X
    np.testing.assert_allclose(p[1], [[1, 2, 3], [11, 2, 3], [21, 2, 3]], atol=1e-9)
    # knee bent 90 deg about X: the shin points along -Z
    np.testing.assert_allclose(p[2], [[0, 0, 0], [0, -10, 0], [0, -10, -10]], atol=1e-9)
    # channels compose in the listed order: Zrotation Xrotation = Rz @ Rx (X acts first)
    np.testing.assert_allclose(p[3], [[0, 0, 0], [0, 0, -10], [0, 0, -20]], atol=1e-9)


def test_bvh_positions_of_chosen_frames_and_joints():
    bvh = parse_bvh(TINY_BVH)
    p = bvh_positions(bvh, frames=np.array([1, 3]), joints=["knee"])
    np.testing.assert_allclose(p[:, 1], [[11, 2, 3], [0, 0, -10]], atol=1e-9)
    assert np.isnan(p[:, 2]).all()  # not asked for, not computed


def test_asf_amc_forward_kinematics_on_a_known_chain():
    skel = parse_asf(TINY_ASF)
    assert skel.names == ("root", "thigh", "shin")
    assert skel.metres_per_unit == pytest.approx(ACCLAIM_UNIT)
    motion = parse_amc(TINY_AMC, skel)
    assert motion.shape == (4, 6 + 3 + 1)
    p = asf_positions(skel, motion)
    # bone ENDS; the direction is normalised, the length sets the size
    np.testing.assert_allclose(p[0], [[0, 10, 0], [0, 6, 0], [0, 3, 0]], atol=1e-9)
    # thigh rx 90: the leg swings to -Z
    np.testing.assert_allclose(p[1], [[0, 10, 0], [0, 10, -4], [0, 10, -7]], atol=1e-9)
    # shin rx 90 about its own axis frame C = Ry(90): local x is global -Z, so the shin turns to -X
    np.testing.assert_allclose(p[2], [[1, 10, 0], [1, 6, 0], [-2, 6, 0]], atol=1e-9)
    # root rx 90 then rz 90 (M = Rz @ Ry @ Rx): the leg ends along -Z
    np.testing.assert_allclose(p[3], [[0, 10, 0], [0, 10, -4], [0, 10, -7]], atol=1e-9)


# ---- corrupt input ----------------------------------------------------------------------------

@pytest.mark.parametrize("text, message", [
    (TINY_BVH[:TINY_BVH.index("MOTION")], "no MOTION"),
    (TINY_BVH[:TINY_BVH.index("JOINT knee") + 30], "no MOTION"),
    (TINY_BVH[:-12], "malformed"),                                   # last row cut mid-line
    (TINY_BVH.replace("Frames: 4", "Frames: 6"), "declares 6 frames but holds 4"),
    (TINY_BVH.replace("1 2 3 90", "1 2 x 90"), "malformed"),
    (TINY_BVH.replace("1 2 3 90", "1 2 nan 90"), "NaN"),
    (TINY_BVH.replace("Frame Time: 0.5", "Frame Time: 0"), "frame time"),
    (TINY_BVH.replace("OFFSET 0 -10 0\n    CHANNELS", "OFFSET 0 ten 0\n    CHANNELS"), "expected numbers"),
    ("garbage", "HIERARCHY"),
])
def test_corrupt_bvh_raises_a_clear_value_error(text, message):
    with pytest.raises(ValueError, match=message):
        parse_bvh(text)


@pytest.mark.parametrize("text, message", [
    (TINY_AMC[:-20], "whole number|values"),                       # truncated last frame
    (TINY_AMC.replace("thigh 90 0 0", "thigh 90 zero 0"), "malformed"),
    (TINY_AMC.replace("thigh 90 0 0", "thigh 90 0"), "do not fill|whole number"),
    (TINY_AMC.replace("shin 90", "ankle 90"), "same place|lacks"),
    (TINY_AMC.replace("\n3\n", "\n7\n"), "consecutive"),
])
def test_corrupt_amc_raises_a_clear_value_error(text, message):
    with pytest.raises(ValueError, match=message):
        parse_amc(text, parse_asf(TINY_ASF))


def test_corrupt_asf_raises_a_clear_value_error():
    with pytest.raises(ValueError, match="hierarchy"):
        parse_asf(TINY_ASF[:TINY_ASF.index(":hierarchy")])
    with pytest.raises(ValueError, match="unknown bone"):
        parse_asf(TINY_ASF.replace("thigh shin", "thigh calf"))


# ---- resampling -------------------------------------------------------------------------------

@pytest.mark.parametrize("fps_in, n_in, n_out", [(30.0, 55, 37), (120.0, 161, 27), (120.0, 7, 2), (20.0, 5, 5)])
def test_resampling_is_exact_on_a_linear_ramp(fps_in, n_in, n_out):
    t_in = np.arange(n_in) / fps_in
    values = np.stack([t_in, 2 * t_in + 1], axis=1)   # (n_in, 2), linear in time
    rs = resampling(n_in, fps_in, 20.0)
    out = rs.apply(values)
    assert out.shape == (n_out, 2)
    t_out = np.arange(n_out) / 20.0
    np.testing.assert_allclose(out, np.stack([t_out, 2 * t_out + 1], axis=1), atol=1e-12)
    # only the frames the output needs: every 6th at 120 fps
    np.testing.assert_allclose(rs.apply(values[rs.frames], rs.frames), out)
    if fps_in == 120.0:
        assert (rs.frames % 6 == 0).all()


def test_snap_fps_reads_rounded_frame_times():
    assert snap_fps(1 / 0.0333333) == 30.0
    assert snap_fps(1 / 0.00833333) == 120.0
    assert snap_fps(1 / 0.033333) == 30.0
    assert snap_fps(24.5) == 24.5


# ---- joint maps -------------------------------------------------------------------------------

@pytest.mark.parametrize("rig", sorted(RIGS))
def test_joint_maps_cover_t2m_and_keep_sides_apart(rig):
    joint_map = RIGS[rig].joint_map
    assert set(joint_map) == set(JOINT_NAMES)
    for j in JOINT_NAMES:
        if j.startswith("l_"):
            left, right = set(rule_nodes(joint_map[j])), set(rule_nodes(joint_map["r_" + j[2:]]))
            assert left.isdisjoint(right) or j.endswith("collar"), j   # HDM05 collars share the thorax
            assert len(left) == len(right), j


# ---- the fixture clips, through the archive ---------------------------------------------------

@pytest.fixture(scope="module")
def archives(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mocap")
    return {"bandai": pack(MOCAP / "bandai", tmp / "bandai.tar.xz"),
            "hdm05": pack(MOCAP / "hdm05", tmp / "hdm05.tar.xz"),
            "cmu": pack(MOCAP / "cmu", tmp / "cmu.tar.xz")}


@pytest.fixture(scope="module")
def clips(archives):
    out = {}
    for source in sources.SOURCES:
        archive = archives["cmu" if source.startswith("cmu") else source]
        for clip in sources.iter_source(source, archive):
            out[clip.clip_id] = clip
    return out


def test_parsers_on_the_fixture_files():
    bandai = parse_bvh((MOCAP / "bandai/dataset/Bandai-Namco-Research-Motiondataset-2/data/"
                        "dataset-2_raise-up-left-hand_normal_001.bvh").read_bytes())
    assert (bandai.num_frames, round(bandai.fps, 3), sum(1 for c in bandai.skeleton.channels if c)) == (55, 30.0, 22)
    cmu = parse_bvh((MOCAP / "cmu/cmu/bvh/07/07_03.bvh").read_bytes())
    assert (cmu.num_frames, round(cmu.fps, 3), sum(1 for c in cmu.skeleton.channels if c)) == (121, 120.0, 43)
    asf_rig = parse_bvh((MOCAP / "cmu/cmu/bvh/16/16_01.bvh").read_bytes())
    assert (asf_rig.num_frames, round(asf_rig.fps, 3), sum(1 for c in asf_rig.skeleton.channels if c)) == (45, 30.0, 31)
    skel = parse_asf((MOCAP / "hdm05/hdm05-cuts/train/6/HDM_bd.asf").read_bytes())
    assert len(skel.names) == 31
    motion = parse_amc((MOCAP / "hdm05/hdm05-cuts/train/6/HDM_bd_kickLFront1Reps_001_120.amc").read_bytes(), skel)
    assert motion.shape == (161, 62)


def test_fixture_clips_come_out_labelled(clips):
    assert sorted(clips) == ["bandai_2_raise-up-left-hand_normal_001", "cmu_07_03", "cmu_09_10", "cmu_16_01",
                             "cmu_dance_salsa_01", "hdm05_bd_kickLFront1Reps_001"]
    for clip in clips.values():
        if isinstance(clip, sources.RawClip):
            assert set(clip.labels) == {"source", "content", "style", "dataset", "description", "sentences"}
            assert clip.labels["source"] == clip.source
    assert clips["bandai_2_raise-up-left-hand_normal_001"].labels == sources.make_labels(
        "bandai", "raise-up-left-hand", "normal", "2")
    assert clips["hdm05_bd_kickLFront1Reps_001"].labels == sources.make_labels("hdm05", "kickLFront", dataset="bd")
    assert clips["cmu_07_03"].labels == sources.make_labels(
        "cmu", "walk", dataset="07", description="walk", sentences=["A person walks forward."])
    assert clips["cmu_dance_salsa_01"].labels == sources.make_labels("cmu-dance", "salsa")
    assert clips["cmu_dance_salsa_01"].source == "cmu-dance"


def test_corrupt_root_is_skipped_with_its_reason(clips):
    skipped = clips["cmu_09_10"]
    assert isinstance(skipped, sources.SkippedClip)
    assert "corrupt root" in skipped.reason and skipped.member == "cmu/bvh/09/09_10.bvh"


@pytest.mark.parametrize("clip_id, fps_in, frames_in", [
    ("bandai_2_raise-up-left-hand_normal_001", 30.0, 55),
    ("hdm05_bd_kickLFront1Reps_001", 120.0, 161),
    ("cmu_07_03", 120.0, 120),          # 121 frames, the first a T-pose, dropped
    ("cmu_16_01", 30.0, 45),
    ("cmu_dance_salsa_01", 120.0, 120),
])
def test_fixture_clips_are_t2m_at_20fps(clips, clip_id, fps_in, frames_in):
    clip = clips[clip_id]
    assert isinstance(clip, sources.RawClip), getattr(clip, "reason", "")
    assert clip.fps_in == fps_in
    assert clip.joints.dtype == np.float32
    assert clip.joints.shape == (int(np.floor((frames_in - 1) * 20 / fps_in + 1e-6)) + 1, 22, 3)


@pytest.mark.parametrize("clip_id", ["bandai_2_raise-up-left-hand_normal_001", "hdm05_bd_kickLFront1Reps_001",
                                     "cmu_07_03", "cmu_16_01", "cmu_dance_salsa_01"])
def test_fixture_clips_are_upright_human_sized_and_left_is_left(clips, clip_id):
    j = clips[clip_id].joints.astype(np.float64)
    y = j[..., 1]
    # Y up: head above pelvis above the standing foot, in every frame (a kick lifts the other one)
    assert (y[:, J("head")] > y[:, J("pelvis")]).all()
    assert (y[:, J("pelvis")] > np.minimum(y[:, J("l_ankle")], y[:, J("r_ankle")]) + 0.5).all()
    # height: floor to head joint plus the head above it (HumanML3D's head joint sits ~0.15 m
    # below the crown: 000000 spans 1.57 m of joints), metres
    height = (y.max(1) - y.min(1)).max() + 0.15
    assert 1.4 <= height <= 2.0, height
    # the subject's left is on its left: left x up points the way the feet point
    assert left_is_left(j).all()
    # t2m pelvis sits between the hips and a little above them (checked on the first, upright, pose)
    mid_hips = (j[0, J("l_hip")] + j[0, J("r_hip")]) / 2
    assert np.linalg.norm((j[0, J("pelvis")] - mid_hips)[[0, 2]]) < 0.03
    assert 0.02 < j[0, J("pelvis"), 1] - mid_hips[1] < 0.15
    # the toe joint is ahead of the ankle
    assert not is_t_pose(j[0])


def test_raised_left_hand_is_the_left_wrist(clips):
    j = clips["bandai_2_raise-up-left-hand_normal_001"].joints
    rise = j[:, :, 1].max(0) - j[0, :, 1]
    assert rise[J("l_wrist")] > 0.3 and rise[J("r_wrist")] < 0.05


def test_kick_with_the_left_leg_lifts_the_left_ankle(clips):
    j = clips["hdm05_bd_kickLFront1Reps_001"].joints
    lift = j[:, :, 1].max(0) - j[:, :, 1].min(0)
    assert lift[J("l_ankle")] > 2 * lift[J("r_ankle")]


def test_faces_like_humanml3d():
    """HumanML3D's frame 0 has left on +X and faces +Z: the same right-handedness test holds."""
    ref = np.load(FIXTURES / "humanml3d/new_joints/000000.npy")
    assert ref[0, J("l_hip"), 0] > ref[0, J("r_hip"), 0]
    assert left_is_left(ref).all()
    mirrored = ref * np.array([-1.0, 1.0, 1.0])
    assert not left_is_left(mirrored).any()


def test_t_pose_frame_detected_and_dropped():
    bvh = parse_bvh((MOCAP / "cmu/cmu/bvh/07/07_03.bvh").read_bytes())
    rig = RIGS["cmu-daz"]
    first = apply_joint_map(bvh_positions(bvh, np.array([0, 1]), rig.nodes), bvh.skeleton.names, rig)
    assert is_t_pose(first[0]) and not is_t_pose(first[1])


def test_unreadable_member_becomes_a_skipped_clip(tmp_path):
    good = MOCAP / "bandai"
    folder = tmp_path / "bandai"
    for path in good.rglob("*"):
        if path.is_file():
            target = folder / path.relative_to(good)
            target.parent.mkdir(parents=True, exist_ok=True)
            data = path.read_bytes()
            if path.suffix == ".bvh":
                data = data[: len(data) // 2]   # truncated mid-motion
            target.write_bytes(data)
    out = list(sources.iter_source("bandai", pack(folder, tmp_path / "b.tar.xz")))
    assert len(out) == 1 and isinstance(out[0], sources.SkippedClip)
    assert "malformed" in out[0].reason or "truncated" in out[0].reason


def test_label_json_must_agree_with_the_file_name(tmp_path):
    good = MOCAP / "bandai"
    folder = tmp_path / "bandai"
    for path in good.rglob("*"):
        if path.is_file():
            target = folder / path.relative_to(good)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(b'{"content": 0, "style": 5}' if path.suffix == ".json" else path.read_bytes())
    (clip,) = sources.iter_source("bandai", pack(folder, tmp_path / "b.tar.xz"))
    assert isinstance(clip, sources.SkippedClip) and "label JSON" in clip.reason


def test_archive_members_and_cached_listing(tmp_path, monkeypatch):
    monkeypatch.setenv("TRICMOTION_CACHE", str(tmp_path / "cache"))
    archive = tmp_path / "a.tar.xz"
    with tarfile.open(archive, "w:xz") as tar:
        for name, data in [("x/a.bvh", b"A"), ("x/b.txt", b"BB"), ("x/c.bvh", b"CCC")]:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    assert list(iter_members(archive, lambda n: n.endswith(".bvh"))) == [("x/a.bvh", b"A"), ("x/c.bvh", b"CCC")]
    assert list_members(archive) == ["x/a.bvh", "x/b.txt", "x/c.bvh"]
    assert len(list((tmp_path / "cache").rglob("*.txt"))) == 1
    assert list_members(archive) == ["x/a.bvh", "x/b.txt", "x/c.bvh"]   # from the cache


def test_count_clips_and_limit(archives, tmp_path, monkeypatch):
    monkeypatch.setenv("TRICMOTION_CACHE", str(tmp_path / "cache"))
    assert sources.count_clips("cmu", archives["cmu"]) == 3
    assert sources.count_clips("cmu-dance", archives["cmu"]) == 1
    assert sources.count_clips("hdm05", archives["hdm05"]) == 1
    assert len(list(sources.iter_source("cmu", archives["cmu"], limit=2))) == 2
    with pytest.raises(ValueError, match="unknown source"):
        sources.count_clips("kit", archives["cmu"])
    with pytest.raises(ValueError, match="not found"):
        list(sources.iter_source("cmu", tmp_path / "missing.tar.xz"))


# ---- the full archives (CI has ../shared/data) ------------------------------------------------

DATA = shared_dir() / "data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"no {DATA}")


@pytest.mark.fulldata
@needs_data
def test_full_archives_clip_counts():
    counts = {s: sources.count_clips(s, DATA / sources.ARCHIVES[s]) for s in sources.SOURCES}
    assert counts == {"bandai": 3076, "hdm05": 288, "cmu": 58, "cmu-dance": 43}


@pytest.mark.fulldata
@pytest.mark.slow
@needs_data
@pytest.mark.parametrize("source", sources.SOURCES)
def test_full_sources_read_and_retarget(source):
    expected_skips = {"cmu": {"cmu_09_10", "cmu_07_12"}}.get(source, set())
    read, skipped, ids = 0, {}, set()
    for clip in sources.iter_source(source, DATA / sources.ARCHIVES[source]):
        assert clip.clip_id not in ids
        ids.add(clip.clip_id)
        if isinstance(clip, sources.SkippedClip):
            skipped[clip.clip_id] = clip.reason
            continue
        read += 1
        j = clip.joints
        assert j.dtype == np.float32 and j.shape[1:] == (22, 3) and len(j) >= 2
        assert clip.labels["content"]
        # upright when it starts (later frames may bend to the floor or lie down); right-handed on
        # most frames (a sound clip passes on nearly all, a mirrored one on nearly none)
        y0 = j[0, :, 1]
        assert y0[J("head")] > y0[J("pelvis")] > min(y0[J("l_ankle")], y0[J("r_ankle")]), clip.clip_id
        assert left_is_left(j).mean() > 0.5, clip.clip_id
    assert set(skipped) == expected_skips, skipped
    assert all("corrupt root" in r for r in skipped.values())
    assert read + len(skipped) == sources.count_clips(source, DATA / sources.ARCHIVES[source])
