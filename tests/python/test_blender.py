"""The BVH and GLB exports in real Blender (tricmotion.blender_check has the checks and their why).

Six generated clips (walk, raised arm, turn, lie-down, roll, get-up; the shipped ONNX model, seed 1, 4 s) are
exported and imported into Blender (the PyPI `bpy`, Python 3.13, in .venv-blender or
$TRICMOTION_BLENDER_PYTHON) the way the README says; Blender's joints must be the project's within the
fit error at whole frames, near the neighbouring frames' midpoint at half frames (no flips), at the
clip's frame rate and frame count. Without that Python the test is skipped, unless
TRICMOTION_REQUIRE_BLENDER=1 (CI: .ci/run makes .venv-blender). The same Blender run renders the walk
with Workbench; TRICMOTION_WRITE_DOCS=1 writes it to docs/blender.png (docs/blender.md's picture).
"""
import os
import shutil

import pytest

from tricmotion import blender_check as bc
from tricmotion.paths import REPO_ROOT

REQUIRED = os.environ.get("TRICMOTION_REQUIRE_BLENDER") == "1"
RENDER_FRAMES = [0, 16, 32, 48, 64, 79]


@pytest.fixture(scope="module")
def blender(tmp_path_factory):
    python = bc.blender_python()
    if not python.is_file():
        message = (f"no Blender Python at {python} (python3.13 -m venv .venv-blender && .venv-blender/bin/pip "
                   f"install bpy, or set TRICMOTION_BLENDER_PYTHON)")
        if REQUIRED:
            pytest.fail(message + " and TRICMOTION_REQUIRE_BLENDER=1")
        pytest.skip(message)
    if not (REPO_ROOT / "public" / "models" / "meta.json").is_file():
        pytest.skip("no shipped model in public/models")
    folder = tmp_path_factory.mktemp("blender")
    clips = bc.generate_clips()
    files = [bc.write_exports(c, folder) for c in clips]
    png = folder / "blender.png"
    seen = bc.run_probe(clips, files, folder, render={"clip": "walk", "png": str(png), "frames": RENDER_FRAMES})
    if os.environ.get("TRICMOTION_WRITE_DOCS") == "1":
        shutil.copyfile(png, REPO_ROOT / "docs" / "blender.png")
    return {c.name: (c, f) for c, f in zip(clips, files)}, seen, png


@pytest.mark.parametrize("fmt", ["bvh", "glb"])
@pytest.mark.parametrize("name", [n for n, _ in bc.CLIPS])
def test_blender_reads_the_motion(blender, name, fmt):
    clips, seen, _ = blender
    clip, files = clips[name]
    glb = open(files["glb"], "rb").read() if fmt == "glb" else None
    r = bc.compare(clip, seen[name][fmt], files[f"{fmt}_fit"][0], glb)
    assert r["fps"] == pytest.approx(clip.fps) and r["frames"] == len(clip.joints), r
    assert r["whole_max"] <= r["fit_max"] + bc.TOLERANCE, r
    assert r["smooth_steps"] >= 0.5 * r["steps"], r                            # the half-frame check has steps to check
    assert r["half_max_smooth"] <= bc.HALF_FRAME_LIMIT, r
    if fmt == "glb":
        assert r["half_vs_slerp"] <= bc.TOLERANCE, r                           # glTF's own interpolation, every step


def test_blender_renders_the_walk(blender):
    _, seen, png = blender
    assert seen["render"] == str(png) and png.stat().st_size > 10_000
    assert png.read_bytes()[1:4] == b"PNG"
