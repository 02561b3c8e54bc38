"""tricmotion.edit and `tricmotion edit`: masks, windows, re-anchoring of the root, edits on the stand-in
model (kept parts kept, chains past 60 s), and bad input through the CLI's one error path."""
import json

import numpy as np
import pytest

from tricmotion import edit
from tricmotion.cli import main
from tricmotion.limits import LIMITS
from tricmotion.paths import FIXTURES
from tricmotion.pipeline import joints_of
from tricmotion.rng import GaussianRNG
from tricmotion.runtime import onnx_model
from tricmotion.skeleton import JOINT_NAMES

REAL_CLIP = FIXTURES / "web" / "motion-000000.json"


@pytest.fixture(scope="module")
def model(model_dir):
    return onnx_model.OnnxModel(model_dir, 1)


# ---- masks and windows -----------------------------------------------------------------------------

def test_masks_and_their_errors():
    m = edit.between_mask(10, 3, 6)
    assert m.shape == (10, 22, 12) and not m[3:6].any() and m[:3].all() and m[6:].all()
    for args, words in [((10, 4, 4), "empty"), ((10, 2, 11), "past the clip"), ((10, 0, 10), "nothing is kept"),
                        ((10, 11, 12), "outside")]:
        with pytest.raises(ValueError, match=words):
            edit.between_mask(*args)
    p = edit.part_mask(4, "upper", JOINT_NAMES)
    assert not p[:, JOINT_NAMES.index("head")].any() and p[:, 0].all() and p[:, JOINT_NAMES.index("l_foot")].all()
    assert set(edit.part_rows("lower", JOINT_NAMES)) | set(edit.part_rows("upper", JOINT_NAMES)) == set(range(22))
    with pytest.raises(ValueError, match="unknown body part 'tail'"):
        edit.part_mask(4, "tail", JOINT_NAMES)
    x, mask = edit.extended(np.ones((5, 22, 12)), 3)
    assert x.shape == (8, 22, 12) and mask[:5].all() and not mask[5:].any() and not x[5:].any()


def test_edit_windows_cover_every_unknown_frame_with_overlap():
    unknown = np.zeros(500, bool)
    unknown[150:] = True
    w = edit.edit_windows(unknown, 196, 40)
    assert w[0] == (110, 306) and all(b - a <= 196 for a, b in w) and w[-1][1] == 500
    assert all(w[k + 1][0] == w[k][1] - 40 for k in range(len(w) - 1))           # each seam inpainted
    assert edit.edit_windows(np.zeros(9, bool), 196, 40) == []
    assert edit.edit_windows(np.ones(30, bool), 196, 40) == [(0, 30)]


# ---- the root path ---------------------------------------------------------------------------------

def _walk_features(F=80, seed=0):
    """Denormalised features with a turning, walking root (only the root channels matter here)."""
    rng = np.random.default_rng(seed)
    f = np.zeros((F, 263))
    f[:, 0] = 0.02 + 0.01 * rng.standard_normal(F)
    f[:, 2] = 0.06 + 0.01 * rng.standard_normal(F)
    f[:, 3] = 0.9
    return f


def test_reanchor_puts_a_kept_range_back_and_leaves_kept_frames_alone():
    source = _walk_features()
    generated = source.copy()
    generated[20:50, :3] = _walk_features(30, seed=1)[:, :3] * np.array([3.0, 1.0, -2.0])   # another path
    root_known = np.ones(80, bool)
    root_known[20:50] = False
    before = edit.kept_offset(generated, source, root_known)
    assert before["metres"] > 0.5 and before["degrees"] > 5                      # it landed elsewhere
    fixed = edit.reanchor(generated, source, root_known)
    after = edit.kept_offset(fixed, source, root_known)
    assert after["metres"] < 1e-9 and after["degrees"] < 1e-7
    np.testing.assert_array_equal(fixed[root_known], generated[root_known])
    yaw, xz = edit.root_path(fixed)
    yaw_s, xz_s = edit.root_path(source)
    np.testing.assert_allclose(xz[50:], xz_s[50:], atol=1e-9)
    # a kept start only (extend): nothing to move
    tail = np.ones(80, bool)
    tail[60:] = False
    assert edit.kept_offset(generated, source, tail) == {"metres": 0.0, "degrees": 0.0}
    np.testing.assert_array_equal(edit.reanchor(generated, source, tail), generated)


def test_clip_round_trip_keeps_joints_even_past_180_degrees(model):
    """joints -> normalised 2D -> joints lands within 0.1 mm (JSON rounding), also for a clip that turns
    around (HumanML3D's angular velocity flips sign there: clip_to_x2d takes the unflipped turn)."""
    spec = model.spec
    t = np.arange(120) / 20
    clip = np.array(json.loads(REAL_CLIP.read_text())["joints"], np.float64)[:1].repeat(120, 0)
    angle = np.pi * 1.6 * t / t[-1]                                                # turns 288 degrees
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    rel = clip - clip[:, :1]
    turned = np.stack([rel[..., 0] * c + rel[..., 2] * s, rel[..., 1], -rel[..., 0] * s + rel[..., 2] * c], -1)
    turned += clip[:, :1] + np.stack([t * 0.3, 0 * t, t * 0.1], -1)[:, None]
    back = joints_of(edit.clip_to_x2d(turned, spec), spec, plant=False).astype(np.float64)
    theta, shift = edit.world_transform(back, turned)
    err = np.linalg.norm(edit.turn_y(back, theta) + shift - turned, axis=-1).max()
    assert err < 1e-4, err


# ---- edits on the stand-in model -------------------------------------------------------------------

def test_run_edit_keeps_the_known_part_and_chains_past_60_seconds(model):
    spec = model.spec
    ids = model.tokenize("a person walks forward").ids
    x2d = GaussianRNG(3).normal((100, 22, 12)).astype(np.float64) * 0.3
    mask = edit.part_mask(100, "upper", JOINT_NAMES)
    out = edit.run_edit(model, ids, x2d, mask, "dpm", 4, 4.0, 1)
    np.testing.assert_array_equal(out["x2d"][mask], x2d[mask])
    assert not np.array_equal(out["x2d"][~mask], x2d[~mask])
    chain = out["x2d"]
    while len(chain) < 60 * spec.fps:
        x, m = edit.extended(chain, round(LIMITS["extend_seconds"]["max"] * spec.fps))
        res = edit.run_edit(model, ids, x, m, "dpm", 2, 4.0, 7)
        np.testing.assert_array_equal(res["x2d"][: len(chain)], chain)               # the chain so far is kept
        chain = res["x2d"]
    assert len(chain) >= 1200 and np.isfinite(joints_of(chain, spec)).all()
    between = edit.between_mask(len(chain), 100, 1100)                               # past 9.8 s: windows
    res = edit.run_edit(model, ids, chain, between, "dpm", 2, 4.0, 9)
    assert len(res["windows"]) > 1 and res["offset_after"]["metres"] < 1e-6
    np.testing.assert_array_equal(res["x2d"][between], chain[between])


# ---- the command -----------------------------------------------------------------------------------

def _clip(tmp_path, segments=None):
    raw = json.loads(REAL_CLIP.read_text())
    raw = {"title": "walk", "fps": raw["fps"], "skeleton": raw["skeleton"], "joints": raw["joints"][:60]}
    if segments is not None:
        raw["segments"] = segments
    path = tmp_path / "in.json"
    path.write_text(json.dumps(raw))
    return path


def test_cli_edit_writes_the_chain_and_keeps_the_kept_joints(tmp_path, model_dir, capsys):
    src = _clip(tmp_path)
    out = tmp_path / "out.json"
    assert main(["edit", str(src), "a person turns left", "--extend", "2", "--out", str(out), "--model",
                 str(model_dir), "--steps", "3", "--threads", "1"]) == 0
    written = json.loads(out.read_text())
    assert written["frames"] == 100 and [s["kind"] for s in written["segments"]] == ["clip", "extend"]
    err = capsys.readouterr().err
    kept_mm = float(err.split("kept joints within ")[1].split(" mm")[0])
    assert kept_mm < 0.1, err
    original = np.array(json.loads(src.read_text())["joints"])
    moved = np.array(written["joints"])[:60]
    assert np.abs((moved - moved[:, :1]) - (original - original[:, :1])).max() < 1e-4
    bvh = tmp_path / "out.bvh"
    assert main(["edit", str(out), "a person waves", "--part", "right_arm", "--out", str(bvh), "--model",
                 str(model_dir), "--steps", "3", "--threads", "1"]) == 0
    assert "Frames: 100" in bvh.read_text()


@pytest.mark.parametrize("args, words", [
    (["--between", "2:2"], "--between 2:2: END must come after START"),
    (["--between", "nan:3"], "--between needs finite numbers"),
    (["--between", "2:2.01"], "holds no whole frame"),
    (["--between", "1:9"], "runs past the clip"),
    (["--between", "0:"], "nothing is kept"),
    (["--between", "two"], "START:END"),
    (["--part", "tail"], "unknown body part"),
    (["--extend", "0.2"], "--extend must be in"),
    (["--extend", "2", "--part", "upper"], "choose one edit"),
    ([], "choose one edit"),
])
def test_cli_edit_bad_input_is_one_line_and_exit_2(tmp_path, model_dir, capsys, args, words):
    src = _clip(tmp_path)
    rc = main(["edit", str(src), "x", *args, "--out", str(tmp_path / "o.json"), "--model", str(model_dir)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("tricmotion edit: error: ") and words in err and "\n" not in err


def test_cli_edit_refuses_too_many_segments_and_too_long_chains(tmp_path, model_dir, capsys):
    seg = lambda k: {"kind": "extend", "prompt": "x", "seconds": 1, "seed": k}      # noqa: E731
    most = LIMITS["chain_segments"]["max"]
    rc = main(["edit", str(_clip(tmp_path, [seg(k) for k in range(most)])), "x", "--extend", "2", "--out",
               str(tmp_path / "o.json"), "--model", str(model_dir)])
    assert rc == 2 and f"has {most} segments already; a motion has at most {most}" in capsys.readouterr().err
    rc = main(["edit", str(_clip(tmp_path, [seg(k) for k in range(200)])), "x", "--extend", "2", "--out",
               str(tmp_path / "o.json"), "--model", str(model_dir)])
    assert rc == 2 and f"segments must be a list of at most {most} edits" in capsys.readouterr().err
    assert main(["edit", str(tmp_path / "nope.json"), "x", "--extend", "2", "--out", str(tmp_path / "o.json")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text('{"fps": 20}')
    assert main(["edit", str(bad), "x", "--extend", "2", "--out", str(tmp_path / "o.json")]) == 2
    assert f"{bad}: clip: skeleton is missing" in capsys.readouterr().err


SHIPPED = FIXTURES.parents[1] / "public" / "models"
LEG_JOINTS = [0, 1, 2, 4, 5, 7, 8, 10, 11]     # the pelvis and both legs (body_parts.json "lower")


def _joints(path):
    return np.array(json.loads(path.read_text())["joints"])


@pytest.mark.parametrize("plant", [True, False], ids=["planted feet (the default)", "--no-plant-feet"])
def test_every_edit_keeps_what_it_keeps_in_the_world_alone_and_in_a_chain(tmp_path, capsys, plant):
    """The shipped model, as a user runs it: what an edit keeps stays within 1 cm of its input in world
    coordinates (not only relative to the root), with the feet planted and without."""
    feet = [] if plant else ["--no-plant-feet"]

    def run(*args):
        assert main([*args, "--model", str(SHIPPED), "--seed", "42", "--threads", "1", *feet]) == 0, capsys.readouterr().err

    walk, between, upper, longer, inner = (tmp_path / f"{n}.json" for n in ("walk", "between", "upper", "longer", "inner"))
    run("sample", "a person walks forward", "--seconds", "6", "--out", str(walk))
    w = _joints(walk)
    run("edit", str(walk), "a person jumps", "--between", "2:4", "--out", str(between))
    b = _joints(between)
    assert np.linalg.norm(b[:40] - w[:40], axis=-1).max() < 0.01
    assert np.linalg.norm(b[80:] - w[80:], axis=-1).max() < 0.01
    assert np.linalg.norm(b[40:80] - w[40:80], axis=-1).max() > 0.05            # and the middle is new
    run("edit", str(walk), "a person waves both hands", "--part", "upper", "--out", str(upper))
    assert np.linalg.norm(_joints(upper)[:, LEG_JOINTS] - w[:, LEG_JOINTS], axis=-1).max() < 0.01
    run("edit", str(walk), "a person turns left", "--extend", "4", "--out", str(longer))
    x = _joints(longer)
    assert len(x) == 200 and np.linalg.norm(x[:120] - w, axis=-1).max() < 0.01
    run("edit", str(longer), "a person jumps", "--between", "5:7", "--out", str(inner))   # inside a chain
    y = _joints(inner)
    assert np.linalg.norm(y[:100] - x[:100], axis=-1).max() < 0.01
    assert np.linalg.norm(y[140:] - x[140:], axis=-1).max() < 0.01


# every rule of the clip JSON has its case in tests/golden/clip-cases.json (tests/python/test_clip_schema.py);
# these run a few through the command: one line naming the file and the field, exit 2, before any work
@pytest.mark.parametrize("change, words", [
    (lambda c: {**c, "joints": [[[1e150, 0, 0]] * 22] * 3}, "clip: joints[0][0][0] = 1e+150 lies more than 1000 m from the origin"),
    (lambda c: {**c, "fps": "20"}, 'clip: fps must be a number in (0, 1000] (frames per second), got "20"'),
    (lambda c: {**c, "fps": 0}, "clip: fps must be a number in (0, 1000] (frames per second), got 0"),
    (lambda c: {**c, "units": "centimetres"}, 'clip: units must be "metres, Y up" (or left out), got "centimetres"'),
    (lambda c: {**c, "skeleton": {**c["skeleton"], "joint_names": c["skeleton"]["joint_names"][::-1]}},
     'clip: skeleton.joint_names[0] must be "pelvis" (the t2m skeleton\'s order)'),
    (lambda c: {**c, "joints": c["joints"] * 50}, "a clip is at most 120 s (2400 frames), the longest chain the tools make"),
    (lambda c: {**c, "frames": 7}, "clip: frames must equal the joints' length 60, got 7"),
    (lambda c: {**c, "title": 5}, "clip: title must be a string, got 5"),
    (lambda c: {**c, "segments": [{"kind": "extend"}]}, "clip: segments[0].prompt must be a string, got nothing"),
    (lambda c: {**c, "segments": "x"}, "clip: segments must be a list of at most 24 edits"),
])
def test_cli_edit_refuses_a_clip_it_cannot_trust_before_any_work(tmp_path, model_dir, capsys, change, words):
    src = _clip(tmp_path)
    clip = json.loads(src.read_text())
    src.write_text(json.dumps(change({**clip, "frames": len(clip["joints"]), "units": "metres, Y up"})))
    rc = main(["edit", str(src), "x", "--extend", "2", "--out", str(tmp_path / "o.json"), "--model", str(model_dir)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith(f"tricmotion edit: error: {src}: clip: ") and words in err and "\n" not in err
    assert not (tmp_path / "o.json").exists()
