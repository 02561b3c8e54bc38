"""Retargeting of each source rig onto HumanML3D's 22-joint t2m skeleton, and resampling to 20 fps.

A joint map takes every t2m joint (tricmotion.skeleton.JOINT_NAMES) to a rule on the source rig's
node positions (nodes as the readers name them: BVH joints, `<joint>.end` for BVH end sites, ASF
bone ENDS, "root" for the ASF root):
    "Name"                    that node's position;
    ("lerp", a, b, t)         a + t * (b - a), where a and b are names or rules themselves: for a
                              joint the rig lacks (a spine joint, a collar) on the segment between two
                              it has;
    ("site", "Name", (x,y,z)) a point fixed to the node, moving with its rotation (file units;
                              BVH: in the joint's local frame; ASF: in the rest frame, from the
                              bone's end): a virtual end site, for a head with no end point or a
                              pelvis centre the rig does not have.
Placement follows where SMPL/t2m puts its joints (checked on HumanML3D clip 000000): pelvis a little
above the hip joints; spine1/2/3 at ~0.12/0.26/0.32 m above it, spine3 below the collars; neck in
the middle of the neck, head inside the skull (about nose height), so neck->head carries the head's
own rotation; collars on the clavicle part-way from the sternum; l_foot at the ball of the foot
(or the toe end site where a rig has no toe joint). Rigs put their neck joint at the base of the
neck and their head joint at the top of the neck: hence the lerps there. The data build rescales
every bone to the t2m lengths afterwards, so bone DIRECTIONS matter more than lengths.

Every source here is Y up and right-handed with the subject's left on its own left, so the only
conversion is the unit: BVH files in centimetres, ASF/AMC (and the ASF-converted CMU BVH) in
Acclaim units of inch/0.45. `left_is_left` checks handedness on the result; `check_plausible`
rejects wrong units and corrupt roots.
"""
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np

from tricmotion.skeleton import FPS, JOINT_NAMES, NUM_JOINTS

Rule = Union[str, tuple]
ACCLAIM_UNIT = 0.0254 / 0.45  # metres per ASF length unit at `:units length 0.45`


def _sides(template: dict[str, Rule]) -> dict[str, Rule]:
    """Expand "{s}"/"{S}" (side letter, lower/upper case) in a one-sided template: l_* and r_*."""
    out: dict[str, Rule] = {}

    def fill(rule: Rule, side: str) -> Rule:
        if isinstance(rule, str):
            return rule.format(s=side, S=side.upper())
        return tuple(fill(r, side) if isinstance(r, (str, tuple)) else r for r in rule)

    for key, rule in template.items():
        if key.startswith("{s}_"):
            for side in ("l", "r"):
                out[key.format(s=side)] = fill(rule, side)
        else:
            out[key] = rule
    return out


# Bandai Namco BVH (21 joints + joint_Root, cm). Hips is only 2 cm above the hip joints: the pelvis
# is taken 7 cm up towards Spine. Toes_* is the ball of the foot. Neck is at the base of the neck,
# Head at its top with a zero end site: the head point is a site in the Head frame, 8 cm up its X
# axis (the bone direction: Neck->Head is +X in the rig's frames) and 3 cm forward (+Y; +Z is left).
BANDAI = _sides({
    "pelvis": ("lerp", "Hips", "Spine", 0.45),
    "{s}_hip": "UpperLeg_{S}", "{s}_knee": "LowerLeg_{S}", "{s}_ankle": "Foot_{S}", "{s}_foot": "Toes_{S}",
    "spine1": "Spine", "spine2": "Chest", "spine3": ("lerp", "Chest", "Neck", 0.4),
    "neck": ("lerp", "Neck", "Head", 0.5), "head": ("site", "Head", (8.0, 3.0, 0.0)),
    "{s}_collar": "Shoulder_{S}", "{s}_shoulder": "UpperArm_{S}", "{s}_elbow": "LowerArm_{S}",
    "{s}_wrist": "Hand_{S}",
})

# CMU "Daz-friendly" BVH (hip, abdomen, chest, neck, head, eyes, collars, ..., cm). hip sits at the
# level of the hip joints (*Thigh; *Buttock are helpers): the pelvis is 9 cm up towards abdomen.
# No toe joint: the foot's end site is the ball/toe. The head point is halfway to the eyes.
# *Collar joints are 3 cm off the midline: the t2m collar is a third of the way to the shoulder.
CMU_DAZ = _sides({
    "pelvis": ("lerp", "hip", "abdomen", 0.45),
    "{s}_hip": "{s}Thigh", "{s}_knee": "{s}Shin", "{s}_ankle": "{s}Foot", "{s}_foot": "{s}Foot.end",
    "spine1": "abdomen", "spine2": "chest", "spine3": ("lerp", "chest", "neck", 0.35),
    "neck": ("lerp", "neck", "head", 0.5),
    "head": ("lerp", "head", ("lerp", "leftEye", "rightEye", 0.5), 0.5),
    "{s}_collar": ("lerp", "{s}Collar", "{s}Shldr", 0.35), "{s}_shoulder": "{s}Shldr",
    "{s}_elbow": "{s}ForeArm", "{s}_wrist": "{s}Hand",
})

# CMU BVH converted from ASF/AMC (16_01, 16_02: hip, lhipjoint, lfemur, ..., Acclaim units). Each
# BVH joint sits at the START of the ASF bone it is named after. Its thorax bone has zero length
# (lowerneck == thorax), so spine3 is taken below it, on upperback->thorax. Its root, like
# HDM05's, sits behind the hip joints: the pelvis is a site 0.73 units ahead (the hips' offset).
CMU_ASF = _sides({
    "pelvis": ("site", "hip", (0.0, 0.0, 0.73)),
    "{s}_hip": "{s}femur", "{s}_knee": "{s}tibia", "{s}_ankle": "{s}foot", "{s}_foot": "{s}toes",
    "spine1": ("lerp", "hip", "upperback", 0.5), "spine2": "upperback",
    "spine3": ("lerp", "upperback", "thorax", 0.5),
    "neck": "upperneck", "head": ("site", "head", (0.0, 0.35, 0.9)),
    "{s}_collar": ("lerp", "{s}clavicle", "{s}humerus", 0.35), "{s}_shoulder": "{s}humerus",
    "{s}_elbow": "{s}radius", "{s}_wrist": "{s}wrist",
})

# HDM05 ASF/AMC (31 bones, Acclaim units). Names are bone ENDS: lhipjoint's end is the hip joint,
# lfemur's the knee, ltibia's the ankle, lfoot's the ball of the foot, lradius's the wrist; thorax's
# end is where the clavicles start, lowerneck's is mid-neck, upperneck's the skull base, head's the
# crown (the head point is a site 8 cm below it and 5 cm forward). The Vicon root sits 3 cm behind
# the hip joints: the pelvis is a site 0.58 units ahead of it, above the hips' midpoint.
HDM05 = _sides({
    "pelvis": ("site", "root", (0.0, 0.0, 0.58)),
    "{s}_hip": "{s}hipjoint", "{s}_knee": "{s}femur", "{s}_ankle": "{s}tibia", "{s}_foot": "{s}foot",
    "spine1": "lowerback", "spine2": "upperback", "spine3": ("lerp", "upperback", "thorax", 0.5),
    "neck": "lowerneck", "head": ("site", "head", (0.0, -1.4, 0.9)),
    "{s}_collar": ("lerp", "thorax", "{s}clavicle", 0.35), "{s}_shoulder": "{s}clavicle",
    "{s}_elbow": "{s}humerus", "{s}_wrist": "{s}radius",
})


@dataclass(frozen=True)
class Rig:
    name: str
    joint_map: dict[str, Rule]
    metres_per_unit: float

    def __post_init__(self):
        missing = set(JOINT_NAMES) - set(self.joint_map)
        extra = set(self.joint_map) - set(JOINT_NAMES)
        if missing or extra:
            raise ValueError(f"joint map {self.name}: missing {sorted(missing)}, unknown {sorted(extra)}")

    @property
    def nodes(self) -> list[str]:
        """Source nodes the map reads (sites excluded: see `sites`)."""
        return sorted({n for rule in self.joint_map.values() for n in rule_nodes(rule)})

    @property
    def sites(self) -> dict[str, tuple[str, tuple[float, float, float]]]:
        """Virtual end sites the map needs: name -> (parent node, offset in its frame)."""
        return {site_name(r): (r[1], tuple(r[2])) for rule in self.joint_map.values() for r in _sites(rule)}


RIGS = {
    "bandai": Rig("bandai", BANDAI, 0.01),
    "cmu-daz": Rig("cmu-daz", CMU_DAZ, 0.01),
    "cmu-asf": Rig("cmu-asf", CMU_ASF, ACCLAIM_UNIT),
    "hdm05": Rig("hdm05", HDM05, ACCLAIM_UNIT),
}


def site_name(rule: tuple) -> str:
    return f"{rule[1]}@site{tuple(float(v) for v in rule[2])}"


def rule_nodes(rule: Rule) -> list[str]:
    """The source nodes a rule reads (a site counts as its own node)."""
    if isinstance(rule, str):
        return [rule]
    if rule[0] == "lerp":
        return rule_nodes(rule[1]) + rule_nodes(rule[2])
    if rule[0] == "site":
        return [site_name(rule)]
    raise ValueError(f"unknown joint-map rule {rule!r}")


def _sites(rule: Rule) -> list[tuple]:
    if isinstance(rule, str):
        return []
    if rule[0] == "lerp":
        return _sites(rule[1]) + _sites(rule[2])
    return [rule] if rule[0] == "site" else []


def _evaluate(rule: Rule, positions: np.ndarray, index: dict[str, int]) -> np.ndarray:
    if isinstance(rule, str):
        return positions[:, index[rule]]
    if rule[0] == "lerp":
        a, b = _evaluate(rule[1], positions, index), _evaluate(rule[2], positions, index)
        return a + rule[3] * (b - a)
    return positions[:, index[site_name(rule)]]


def apply_joint_map(positions: np.ndarray, names: Sequence[str], rig: Rig) -> np.ndarray:
    """Source node positions (F, J, 3) named `names`, file units -> t2m joints (F, 22, 3) in metres."""
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in rig.nodes if n not in index]
    if missing:
        raise ValueError(f"rig {rig.name}: the skeleton lacks {missing}")
    out = np.stack([_evaluate(rig.joint_map[j], positions, index) for j in JOINT_NAMES], axis=1)
    if not np.isfinite(out).all():
        raise ValueError(f"rig {rig.name}: non-finite joint positions after retargeting")
    return out * rig.metres_per_unit


@dataclass(frozen=True)
class Resampling:
    """Linear resampling from fps_in to fps_out: output frame k = (1-w) src[i0] + w src[i1]."""
    i0: np.ndarray      # (T_out,)
    i1: np.ndarray      # (T_out,)
    w: np.ndarray       # (T_out,)

    @property
    def frames(self) -> np.ndarray:
        """The source frames the output needs (sorted, unique): compute only these."""
        return np.unique(np.concatenate([self.i0, self.i1]))

    def apply(self, values: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
        """values (F', ...) at source `frames` (all source frames when None) -> (T_out, ...)."""
        if frames is None:
            a, b = values[self.i0], values[self.i1]
        else:
            a, b = values[np.searchsorted(frames, self.i0)], values[np.searchsorted(frames, self.i1)]
        w = self.w.reshape((-1,) + (1,) * (values.ndim - 1))
        return (1.0 - w) * a + w * b


def resampling(num_frames: int, fps_in: float, fps_out: float = FPS) -> Resampling:
    """Output times k / fps_out for every k with k / fps_out <= (num_frames - 1) / fps_in."""
    if num_frames < 1:
        raise ValueError("cannot resample an empty clip")
    if not (fps_in > 0 and fps_out > 0):
        raise ValueError(f"frame rates must be positive, got {fps_in} -> {fps_out}")
    ratio = fps_in / fps_out
    # snap source positions that are integers up to float error (fps 120.00005 -> exact frames)
    count = int(np.floor((num_frames - 1) / ratio + 1e-6)) + 1
    src = np.arange(count) * ratio
    snapped = np.round(src)
    src = np.where(np.abs(src - snapped) < 1e-4, snapped, src)
    i0 = np.minimum(np.floor(src).astype(np.int64), num_frames - 1)
    w = src - i0
    i1 = np.where(w > 0, np.minimum(i0 + 1, num_frames - 1), i0)   # exact frames need no neighbour
    w = np.where(i1 > i0, w, 0.0)
    return Resampling(i0, i1, w)


def snap_fps(fps: float) -> float:
    """Frame rates as files write them (1 / 0.0333333 = 30.00003) -> the nominal rate (30)."""
    nominal = round(fps)
    return float(nominal) if abs(fps - nominal) < 1e-3 * fps else fps


def left_is_left(joints: np.ndarray) -> np.ndarray:
    """Per frame, whether the body is right-handed: (left x up) points the way the body faces.

    joints (T, 22, 3) Y up -> (T,) bool. The way it faces is read from three cues that need no
    rig knowledge: the feet (ankle -> toe), the knees (they bend forward) and the head (ahead of
    the neck). With left on +X and up +Y, forward must be +Z (HumanML3D); a rig with its sides
    swapped, or a mirrored world, fails on (nearly) every frame.
    """
    j = {n: joints[:, i] for i, n in enumerate(JOINT_NAMES)}
    left = (j["l_hip"] - j["r_hip"]) + (j["l_shoulder"] - j["r_shoulder"])
    facing = np.cross(left, np.array([0.0, 1.0, 0.0]))
    cues = (j["l_foot"] - j["l_ankle"]) + (j["r_foot"] - j["r_ankle"]) + (j["head"] - j["neck"])
    for s in ("l", "r"):
        cues = cues + j[f"{s}_knee"] - (j[f"{s}_hip"] + j[f"{s}_ankle"]) / 2
    return (facing[:, [0, 2]] * cues[:, [0, 2]]).sum(-1) > 0


def body_size(joints: np.ndarray) -> float:
    """Pose-independent standing-height proxy (m): median lengths along head..pelvis..left ankle.

    HumanML3D 000000 gives 1.52; a rig in the wrong units or with a broken hierarchy lands far away.
    """
    chain = ["head", "neck", "spine3", "spine2", "spine1", "pelvis", "l_hip", "l_knee", "l_ankle"]
    idx = [JOINT_NAMES.index(n) for n in chain]
    seg = np.linalg.norm(np.diff(joints[:, idx], axis=1), axis=-1)   # (T, 8)
    return float(np.median(seg, axis=0).sum())


def check_plausible(joints: np.ndarray, fps: float = FPS, size_range=(1.2, 2.2),
                    max_root_speed: float = 15.0) -> None:
    """Raise ValueError when the retargeted clip cannot be a human in metres: wrong size (units,
    broken rig) or a root that jumps faster than any person moves (a corrupt root channel)."""
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"expected (T, {NUM_JOINTS}, 3) joints, got {joints.shape}")
    size = body_size(joints)
    if not size_range[0] <= size <= size_range[1]:
        raise ValueError(f"implausible body size {size:.2f} m (expected {size_range[0]}-{size_range[1]} m): "
                         "wrong units or a broken skeleton")
    if len(joints) > 1:
        speed = np.linalg.norm(np.diff(joints[:, 0], axis=0), axis=-1) * fps
        k = int(np.argmax(speed))
        if speed[k] > max_root_speed:
            raise ValueError(f"corrupt root: the pelvis jumps {speed[k] / fps:.2f} m between output frames "
                             f"{k} and {k + 1} ({speed[k]:.0f} m/s)")


def is_t_pose(pose: np.ndarray) -> bool:
    """Whether one pose (22, 3) holds both arms out sideways at shoulder height (a rig's T-pose)."""
    j = {n: pose[i] for i, n in enumerate(JOINT_NAMES)}
    for side in ("l", "r"):
        shoulder, elbow, wrist = j[f"{side}_shoulder"], j[f"{side}_elbow"], j[f"{side}_wrist"]
        reach = np.linalg.norm(elbow - shoulder) + np.linalg.norm(wrist - elbow)
        out = wrist - shoulder
        if abs(out[1]) > 0.15 * reach or np.linalg.norm(out[[0, 2]]) < 0.85 * reach:
            return False
    return True
