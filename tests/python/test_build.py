"""`tricmotion data build` end to end on the trimmed fixture clips of every source."""
import json

import numpy as np
import pytest

from tricmotion import motion
from tricmotion.cli import main
from tricmotion.data import sources
from tricmotion.data.archive import pack_folder
from tricmotion.data.build import BuildConfig, build, build_version, windows
from tricmotion.data.version import ALIASES, canonical, same_data
from tricmotion.data.dataset import load_split
from tricmotion.paths import FIXTURES

MOCAP = FIXTURES / "mocap"


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    """The source archives, packed from the fixture clips."""
    data_dir = tmp_path_factory.mktemp("sources")
    for folder, source in (("bandai", "bandai"), ("hdm05", "hdm05"), ("cmu", "cmu")):
        pack_folder(MOCAP / folder, data_dir / sources.ARCHIVES[source])
    return data_dir


@pytest.fixture(scope="module")
def built(tmp_path_factory, data_dir):
    out = tmp_path_factory.mktemp("built") / "dataset"
    report = build(BuildConfig(), data_dir, out, workers=1)
    return out, report


def test_windows_cover_long_clips():
    assert windows(100, 197) == [(0, 100)]
    spans = windows(500, 197)
    assert len(spans) == 3 and spans[0][0] == 0 and spans[-1][1] == 500
    assert all(b - a == 197 for a, b in spans)


def test_layout_is_humanml3d_and_loads(built):
    out, report = built
    for name in ("Mean.npy", "Std.npy", "labels.json", "build_info.json", "dropped.csv", "LICENSES.md",
                 "train.txt", "val.txt", "test.txt"):
        assert (out / name).is_file(), name
    ids = [i for s in ("train", "val", "test") for i in (out / f"{s}.txt").read_text().split()]
    assert len(ids) == len(set(ids)) == report["clips"] > 0
    labels = json.loads((out / "labels.json").read_text())
    assert set(labels) == set(ids)
    for cid in ids:
        feats = np.load(out / "new_joint_vecs" / f"{cid}.npy")
        joints = np.load(out / "new_joints" / f"{cid}.npy")
        assert feats.shape[1] == 263 and joints.shape == (feats.shape[0], 22, 3)
        assert 20 <= feats.shape[0] <= 196
        np.testing.assert_allclose(motion.features_to_joints(feats), joints, atol=1e-5)
        assert len((out / "texts" / f"{cid}.txt").read_text().splitlines()) >= 3
    train = load_split(out, "train")
    assert train.mean.shape == (263,) and (train.std > 0).all()
    assert report["data_version"] == build_version(BuildConfig(), report_dir(report))[0]
    assert len(report["features_sha256"]) == 12 and len(report["archives_sha256"]) == 3
    assert report["captions"] >= 3 * report["clips"]


def test_every_clip_has_its_mirror_in_the_same_split(built):
    out, _ = built
    labels = json.loads((out / "labels.json").read_text())
    split_of = {i: s for s in ("train", "val", "test") for i in (out / f"{s}.txt").read_text().split()}
    for cid, lab in labels.items():
        if lab["mirror"]:
            assert cid.startswith("M") and split_of[cid] == split_of[cid[1:]]
            assert labels[cid[1:]]["base_id"] == lab["base_id"]


def test_mirrored_left_hand_clip_is_captioned_right(built):
    out, _ = built
    labels = json.loads((out / "labels.json").read_text())
    left = [c for c, lab in labels.items() if lab["content"] == "raise-up-left-hand" and not lab["mirror"]]
    assert left
    plain = (out / "texts" / f"{left[0]}.txt").read_text()
    mirrored = (out / "texts" / f"M{left[0]}.txt").read_text()
    assert "left" in plain and "right" not in plain
    assert "right" in mirrored and "left" not in mirrored
    assert labels["M" + left[0]]["content"] == "raise-up-right-hand"
    # the raised hand is the left wrist in the clip and the right wrist in its mirror
    j = np.load(out / "new_joints" / f"{left[0]}.npy")
    m = np.load(out / "new_joints" / f"M{left[0]}.npy")
    assert j[:, 20, 1].max() > j[:, 21, 1].max() and m[:, 21, 1].max() > m[:, 20, 1].max()


def test_dropped_clips_are_reported_with_reasons(built):
    out, report = built
    rows = (out / "dropped.csv").read_text().splitlines()
    assert rows[0] == "source,clip_id,stage,reason,member"
    assert len(rows) - 1 == report["dropped"]
    assert any("corrupt root" in r for r in rows[1:])  # the fixtures hold CMU 09_10


def test_contact_sheets_are_drawn(built):
    out, report = built
    assert report["contact_sheets"]
    for path in report["contact_sheets"]:
        assert path.endswith(".png") and (out / path.split("/")[-1]).stat().st_size > 10_000


def test_missing_sources_give_a_clear_message(tmp_path, capsys):
    assert main(["data", "build", "--data-dir", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "missing source archives" in err and "bandai-namco-research-motion.tar.xz" in err
    assert main(["data", "build", "--data-dir", str(tmp_path / "nowhere")]) == 2
    assert "no source data" in capsys.readouterr().err


def report_dir(report):
    from pathlib import Path
    return Path(report["data_dir"])


def test_the_data_version_names_the_inputs_not_the_bytes_written(built, tmp_path):
    """Built from the same archives and config, the version is the same whatever the CPU makes of
    the floats (data/version.py); another archive byte, config or split file gives another."""
    _, report = built
    data_dir = report_dir(report)
    version = report["data_version"]
    assert version.startswith("tricmotion-data-f1-in-") and len(version) == len("tricmotion-data-f1-in-") + 12
    assert build_version(BuildConfig(), data_dir)[0] == version
    assert build_version(BuildConfig(limit=3), data_dir)[0] != version
    assert build_version(BuildConfig(sources=("bandai", "hdm05")), data_dir)[0] != version
    changed = tmp_path / "sources"
    changed.mkdir()
    for name in report["archives_sha256"]:
        (changed / name).write_bytes((data_dir / name).read_bytes())
    archive = changed / sources.ARCHIVES["hdm05"]
    archive.write_bytes(archive.read_bytes() + b"\0")
    assert build_version(BuildConfig(), changed)[0] != version


def test_same_data_reads_the_first_form_names_through_their_aliases():
    old, new = next(iter(ALIASES.items()))
    assert canonical(old) == new and canonical(new) == new
    assert same_data(old, new) and same_data(new, old) and same_data(new, new)
    assert not same_data(old, "tricmotion-data-f1-in-000000000000")
    assert not same_data(None, None) and not same_data(new, None)


# ---- what --out may be: the build replaces only a dataset it made --------------------------------

def quick_build(data_dir, out, *extra):
    return main(["data", "build", "--data-dir", str(data_dir), "--out", str(out), "--sources", "hdm05",
                 "--limit", "2", "--no-sheet", "--workers", "1", *extra])


def snapshot(folder):
    """Every file under `folder` -> its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_build_refuses_a_folder_it_did_not_make(data_dir, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my own notes")
    assert quick_build(data_dir, out) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("tricmotion data: error: --out ")
    assert "not part of a dataset" in err and "notes.txt" in err
    assert snapshot(out) == {"notes.txt": b"my own notes"}
    # only layout names, but no build_info.json: not made by the build either
    (out / "notes.txt").unlink()
    (out / "train.txt").write_text("my split\n")
    assert quick_build(data_dir, out) == 2
    assert "has no build_info.json" in capsys.readouterr().err
    assert snapshot(out) == {"train.txt": b"my split\n"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]      # no temp folder left beside it


def test_build_refuses_its_source_folder_and_the_folders_around_it(data_dir, tmp_path, capsys):
    archives = snapshot(data_dir)
    assert quick_build(data_dir, data_dir) == 2
    assert f"--out {data_dir} is the --data-dir {data_dir}" in capsys.readouterr().err
    assert quick_build(data_dir, data_dir.parent) == 2
    assert f"--out {data_dir.parent} contains the --data-dir {data_dir}" in capsys.readouterr().err
    assert snapshot(data_dir) == archives


def test_a_rebuild_keeps_the_old_dataset_until_the_new_one_is_complete(data_dir, tmp_path, monkeypatch, capsys):
    from tricmotion.data import build as build_module

    out = tmp_path / "dataset"
    out.mkdir()                                   # an empty folder may be used
    assert quick_build(data_dir, out) == 0
    before = snapshot(out)
    assert "build_info.json" in before

    def broken(*args):
        raise RuntimeError("disk full")
    monkeypatch.setattr(build_module, "hml3d_mean_std", broken)    # fails after the clips were written
    assert quick_build(data_dir, out, "--limit", "1") == 1
    assert "disk full" in capsys.readouterr().err
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset"]
    monkeypatch.undo()
    assert quick_build(data_dir, out, "--sources", "bandai") == 0     # its own dataset: replaced whole
    labels = json.loads((out / "labels.json").read_text())
    assert labels and {lab["source"] for lab in labels.values()} == {"bandai"}
    assert sorted(p.stem for p in (out / "new_joint_vecs").iterdir()) == sorted(labels)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset"]
