"""The one dataset loader, on a tiny copy of HumanML3D's standard layout built from the fixtures."""
import json
import shutil

import numpy as np
import pytest

from tricmotion.data.dataset import MotionDataset, collate, load_split, parse_caption_line
from tricmotion.paths import FIXTURES

HML = FIXTURES / "humanml3d"


@pytest.fixture
def layout(tmp_path):
    """HumanML3D layout: 000000 in train (its real captions), 012314 in test with a from/to caption."""
    for sub in ("new_joint_vecs", "new_joints", "texts"):
        (tmp_path / sub).mkdir()
    for cid in ("000000", "012314"):
        shutil.copy(HML / "new_joint_vecs" / f"{cid}.npy", tmp_path / "new_joint_vecs")
        shutil.copy(HML / "new_joints" / f"{cid}.npy", tmp_path / "new_joints")
    shutil.copy(HML / "texts" / "000000.txt", tmp_path / "texts")
    (tmp_path / "texts" / "012314.txt").write_text(
        "a person walks.#a/DET person/NOUN walk/VERB#0.0#0.0\n"
        "then the person waves.#then/ADV person/NOUN wave/VERB#1.0#2.5\n")
    shutil.copy(HML / "Mean.npy", tmp_path)
    shutil.copy(HML / "Std.npy", tmp_path)
    (tmp_path / "train.txt").write_text("000000\n")
    (tmp_path / "val.txt").write_text("000000\n")
    (tmp_path / "test.txt").write_text("012314\nmissing_clip\n")
    return tmp_path


def test_parse_caption_line():
    assert parse_caption_line("a man kicks.#a/DET man/NOUN#0.0#0.0") == ("a man kicks.", 0.0, 0.0)
    assert parse_caption_line("waves#w/VERB#1.5#3.0") == ("waves", 1.5, 3.0)
    assert parse_caption_line("   ") is None
    assert parse_caption_line("no tags at all") == ("no tags at all", 0.0, 0.0)


def test_loads_real_humanml3d_clip_with_its_captions(layout):
    data = load_split(layout, "train")
    assert len(data.clips) == 1
    clip = data.clips[0]
    expected = np.load(HML / "new_joint_vecs" / "000000.npy")
    np.testing.assert_array_equal(clip.features, expected.astype(np.float32))
    assert clip.captions[0] == "a man kicks something or someone with his left leg."
    assert len(clip.captions) == 4
    assert clip.group == "000000"  # no labels.json: every clip is its own group


def test_from_to_captions_become_subclips_and_missing_files_are_reported(layout):
    data = load_split(layout, "test")
    ids = [c.clip_id for c in data.clips]
    assert ids == ["012314", "012314#0"]
    sub = data.clips[1]
    assert sub.captions == ["then the person waves."]
    full = np.load(HML / "new_joint_vecs" / "012314.npy")
    np.testing.assert_array_equal(sub.features, full[20:50].astype(np.float32))
    assert data.skipped == [("missing_clip", "missing features or texts file")]


def test_labels_json_gives_groups(layout):
    (layout / "labels.json").write_text(json.dumps({"000000": {"group": "kick/left", "source": "x"}}))
    assert load_split(layout, "train").clips[0].group == "kick/left"


def test_corrupt_features_are_skipped_with_reason(layout):
    (layout / "new_joint_vecs" / "000000.npy").write_bytes(b"not a numpy file")
    with pytest.raises(ValueError, match="no usable clip"):
        load_split(layout, "train")


def test_missing_layout_gives_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="Mean.npy"):
        load_split(tmp_path, "train")
    with pytest.raises(ValueError, match="split must be"):
        load_split(tmp_path, "training")


def test_dataset_items_are_normalised_crops_and_collate_pads(layout):
    data = load_split(layout, "test")
    ds = MotionDataset(data, max_frames=40, seed=0)
    item = ds[0]
    assert item["motion"].shape == (40, 263) and item["length"] == 40
    batch = collate([ds[0], ds[1]], multiple=7)
    assert batch["motion"].shape == (2, 42, 263)
    assert batch["mask"].sum(1).tolist() == [40, 30]
    assert (batch["motion"][1, 30:] == 0).all()
    raw = data.clips[1].features
    np.testing.assert_allclose(batch["motion"][1, :30], (raw - data.mean) / data.std, rtol=1e-5, atol=1e-5)
