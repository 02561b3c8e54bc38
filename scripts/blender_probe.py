"""Import BVH and GLB exports into real Blender and read back where the joints are. Runs inside
Blender's Python (the PyPI `bpy` module, Python 3.13; tests/python/test_blender.py and
scripts/measure_exports.py start it), standalone: only bpy and the standard library.

    .venv-blender/bin/python scripts/blender_probe.py JOB.json OUT.json

JOB.json: {"clips": [{"name", "bvh": path, "glb": path, "fps", "joint_names": [...]}],
           "render": null | {"clip": name, "png": path, "frames": [k, ...]}}
Each file is imported the way the README tells an animator to:
  - BVH: File > Import > Motion Capture (.bvh), Forward -Z, Up Y, Scale FPS off, Update Scene FPS on
    (keys land on frames 1..F);
  - GLB: the scene set to the clip's frame rate first, then File > Import > glTF 2.0 (glTF keys are
    in seconds; Blender puts them at the scene's rate: frames 0..F-1).
OUT.json, per clip and format: {"fps": the scene's frame rate after the import, "frames": keyed frames
(the action's frame range), "whole": bone heads at every keyed frame (F, J, 3), "half": at every
half frame between (F-1, J, 3)}, in the project's axes (Y up, metres: Blender's (X, Y, Z) is the
project's (x, -z, y)). "render": a Workbench picture of the clip's BVH in Blender (the skeleton at a
few frames, drawn as sticks), for docs/blender.md.
"""
import json
import sys

import bpy
from mathutils import Vector


def reset() -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)


def armature():
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        raise RuntimeError(f"expected one armature after the import, got {[o.name for o in arms]}")
    return arms[0]


def to_project(v) -> list:
    return [v.x, v.z, -v.y]


def heads(ob, names, frame: int, subframe: float = 0.0) -> list:
    """World positions of the named bones' heads at a (sub)frame. (J, 3)"""
    bpy.context.scene.frame_set(frame, subframe=subframe)
    missing = [n for n in names if n not in ob.pose.bones]
    if missing:
        raise RuntimeError(f"the armature has no bones {missing}")
    return [to_project(ob.matrix_world @ ob.pose.bones[n].head) for n in names]


def sample(ob, names, first: int) -> dict:
    action = ob.animation_data.action if ob.animation_data else None
    if action is None:
        raise RuntimeError("the imported armature has no action")
    start, end = (round(f) for f in action.frame_range)
    scene = bpy.context.scene
    out = {"fps": scene.render.fps / scene.render.fps_base, "frames": end - start + 1, "first": start}
    if start != first:
        raise RuntimeError(f"the action starts at frame {start}, expected {first}")
    out["whole"] = [heads(ob, names, f) for f in range(start, end + 1)]
    out["half"] = [heads(ob, names, f, 0.5) for f in range(start, end)]
    return out


def import_bvh(path: str):
    bpy.ops.import_anim.bvh(filepath=path, axis_forward="-Z", axis_up="Y", use_fps_scale=False,
                            update_scene_fps=True, update_scene_duration=True)
    return armature()


def import_glb(path: str, fps: float):
    bpy.context.scene.render.fps, bpy.context.scene.render.fps_base = round(fps), round(fps) / fps
    bpy.ops.import_scene.gltf(filepath=path)
    return armature()


def stick(name: str, a: Vector, b: Vector, radius: float, material) -> None:
    """A cylinder from a to b."""
    d = b - a
    if d.length < 1e-6:
        return
    bpy.ops.mesh.primitive_cylinder_add(vertices=12, radius=radius, depth=d.length, location=(a + b) / 2)
    ob = bpy.context.active_object
    ob.name = name
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = Vector((0, 0, 1)).rotation_difference(d)
    ob.data.materials.append(material)


def render(clip: dict, spec: dict) -> None:
    """The clip's BVH in Blender, its skeleton at a few frames as sticks (later frames darker), on a
    floor, rendered by Workbench."""
    reset()
    ob = import_bvh(clip["bvh"])
    scene = bpy.context.scene
    frames = spec["frames"]
    poses = []
    for k in frames:
        scene.frame_set(k + 1)
        poses.append({pb.name: (ob.matrix_world @ pb.head, ob.matrix_world @ pb.tail, pb.parent is not None)
                      for pb in ob.pose.bones})
    ob.hide_render = True
    for i, pose in enumerate(poses):
        shade = 0.75 - 0.55 * i / max(1, len(poses) - 1)
        mat = bpy.data.materials.new(f"pose{i}")
        mat.diffuse_color = (shade * 0.45, shade * 0.7, shade, 1.0)
        for name, (head, tail, has_parent) in pose.items():
            parent = ob.pose.bones[name].parent
            if parent is not None:
                stick(f"{name}.{i}", pose[parent.name][0], head, 0.018, mat)
            if not ob.pose.bones[name].children:
                stick(f"{name}.end.{i}", head, tail, 0.012, mat)
            bpy.ops.mesh.primitive_uv_sphere_add(segments=12, ring_count=6, radius=0.026, location=head)
            bpy.context.active_object.data.materials.append(mat)
    bpy.ops.mesh.primitive_plane_add(size=12, location=(0, 0, 0))
    floor = bpy.data.materials.new("floor")
    floor.diffuse_color = (0.85, 0.85, 0.82, 1.0)
    bpy.context.active_object.data.materials.append(floor)
    # camera from the side, looking at the middle of the poses
    points = [h for pose in poses for h, _, _ in pose.values()]
    centre = sum(points, Vector()) / len(points)
    bpy.ops.object.camera_add(location=centre + Vector((4.2, -5.2, 1.2)))
    cam = bpy.context.active_object
    cam.rotation_mode = "QUATERNION"
    cam.rotation_quaternion = (centre - cam.location).to_track_quat("-Z", "Y")
    cam.data.lens = 40
    scene.camera = cam
    scene.world = bpy.data.worlds.new("sky")
    scene.world.color = (0.93, 0.94, 0.96)
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "MATERIAL"
    scene.display.shading.show_shadows = True
    scene.display.shading.show_cavity = True
    scene.render.resolution_x, scene.render.resolution_y = spec.get("size", (640, 360))
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.compression = 100
    scene.render.filepath = spec["png"]
    bpy.ops.render.render(write_still=True)


def main(job_path: str, out_path: str) -> None:
    with open(job_path) as f:
        job = json.load(f)
    out = {"blender": bpy.app.version_string}
    for clip in job["clips"]:
        names = clip["joint_names"]
        result = {}
        if clip.get("bvh"):
            reset()
            result["bvh"] = sample(import_bvh(clip["bvh"]), names, first=1)
        if clip.get("glb"):
            reset()
            result["glb"] = sample(import_glb(clip["glb"], clip["fps"]), names, first=0)
        out[clip["name"]] = result
    if job.get("render"):
        spec = job["render"]
        render(next(c for c in job["clips"] if c["name"] == spec["clip"]), spec)
        out["render"] = spec["png"]
    with open(out_path, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    if len(args) != 2:
        sys.exit("usage: blender_probe.py JOB.json OUT.json")
    main(*args)
