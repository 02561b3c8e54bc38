"""HumanML3D's motion representation: joints <-> 263-dim features, and the MoGenTS (22, 12) layout.

`joints_to_features` follows HumanML3D's `process_file` (motion_representation.py) step by step,
written anew and vectorised over frames and joints:
  1. uniform skeleton: every bone rescaled to the target length along its own direction, the root
     path scaled by the ratio of the (right) leg lengths, target = frame 0 of HumanML3D 000000;
  2. floor at y = 0 (lowest joint of the whole clip), root of frame 0 at x = z = 0;
  3. the whole clip turned about Y so that frame 0 faces +Z;
  4. per frame: root yaw from the facing direction (Gaussian-smoothed over time), then
     root angular velocity (1), root linear velocity in XZ (2), root height (1), root-relative
     positions of joints 1..21 in the root's frame (63), local 6D rotations of joints 1..21 (126),
     velocities of all 22 joints in the root's frame (66), foot contacts (4).
A clip of T joint frames gives T-1 feature frames. Its quirks are kept on purpose (they are what
every HumanML3D-trained model and evaluator expects):
  - the per-frame facing uses (l_hip - r_hip) + (r_shoulder - l_shoulder), unlike step 3, which
    uses (r_hip - l_hip) + (r_shoulder - l_shoulder); the root yaw of frame 0 is the identity;
  - the root linear velocity between frames t and t+1 is expressed in the frame of t+1, the joint
    velocities in the frame of t; the angular velocity is arcsin of the y part of the yaw delta
    quaternion (half the yaw step, with a sign flip when the facing crosses 180 degrees).
`features_to_joints` is HumanML3D's `recover_from_ric`.
"""
import functools
import json
from pathlib import Path

import numpy as np

from .quaternion import qbetween, qinv, qmul, qrot, quat_to_cont6d
from .skeleton import (FACE_JOINTS, FOOT_LEFT, FOOT_RIGHT, KINEMATIC_CHAIN, MIRROR_PERM, NUM_JOINTS,
                       PARENTS, RAW_OFFSETS)

FEATURE_DIM = 263
TARGET_BONES_PATH = Path(__file__).with_name("t2m_target_bones.json")
LEG_JOINTS = (5, 8)          # r_knee, r_ankle: their bones set the scale of the root path
FACING_SMOOTH_SIGMA = 20.0   # frames, Gaussian smoothing of the per-frame facing direction
CONTACT_STEP2 = 0.002        # m^2: HumanML3D's foot contact rule, a foot joint's squared step per frame

# 263-vector slices
ROOT = slice(0, 4)
RIC = slice(4, 4 + 21 * 3)
ROT = slice(RIC.stop, RIC.stop + 21 * 6)
VEL = slice(ROT.stop, ROT.stop + 22 * 3)
CONTACT = slice(VEL.stop, VEL.stop + 4)
FEATURE_BLOCKS = {"root": ROOT, "ric": RIC, "rot": ROT, "vel": VEL, "contact": CONTACT}


def _ancestor_matrix() -> np.ndarray:
    """A[j, k] = 1 where bone k (ending at joint k) lies on the path root -> j. (22, 22)"""
    a = np.zeros((NUM_JOINTS, NUM_JOINTS))
    for j in range(1, NUM_JOINTS):
        k = j
        while k > 0:
            a[j, k] = 1.0
            k = PARENTS[k]
    return a


def _rotation_parent() -> np.ndarray:
    """For each joint, whose global rotation its local rotation is taken against (0 = root yaw).

    As in HumanML3D's IK, each chain restarts from the root yaw, so the collars (first bones of the
    arm chains, hung on spine3) are relative to the root yaw, not to spine3's bone.
    """
    ref = np.zeros(NUM_JOINTS, dtype=np.int64)
    for chain in KINEMATIC_CHAIN:
        ref[chain[1]] = 0
        for parent, child in zip(chain[1:-1], chain[2:]):
            ref[child] = parent
    return ref


ANCESTORS = _ancestor_matrix()
ROTATION_PARENT = _rotation_parent()


# ---------------------------------------------------------------------------------- skeleton

def bone_lengths(joints: np.ndarray) -> np.ndarray:
    """Length of the bone ending at each joint (0 for the root). (..., 22, 3) -> (..., 22)"""
    lengths = np.linalg.norm(joints[..., 1:, :] - joints[..., PARENTS[1:], :], axis=-1)
    return np.concatenate([np.zeros_like(lengths[..., :1]), lengths], axis=-1)


def write_target_bones(clip: Path | None = None, path: Path = TARGET_BONES_PATH) -> np.ndarray:
    """Regenerate the committed target skeleton: bone lengths of frame 0 of HumanML3D's 000000.

    HumanML3D normalises every clip to one subject's bones; its clip 000000 already has them.
    Run once (`python -c "from tricmotion.motion import write_target_bones; write_target_bones()"`).
    """
    from .paths import FIXTURES
    clip = clip or FIXTURES / "humanml3d" / "new_joints" / "000000.npy"
    lengths = bone_lengths(np.load(clip)[0].astype(np.float64))
    path.write_text(json.dumps({
        "source": "HumanML3D new_joints/000000.npy, frame 0: length of the bone ending at each t2m joint",
        "unit": "metre",
        "bone_lengths": [round(float(x), 7) for x in lengths],
    }, indent=1) + "\n")
    return lengths


@functools.cache
def target_bone_lengths() -> np.ndarray:
    """The target skeleton's bone lengths (22,), read once from the committed json."""
    lengths = np.array(json.loads(TARGET_BONES_PATH.read_text())["bone_lengths"], dtype=np.float64)
    lengths.setflags(write=False)
    return lengths


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if (norm < 1e-9).any():
        raise ValueError(f"degenerate pose: zero-length {what}")
    return v / norm


def _rebuild(root: np.ndarray, joints: np.ndarray, directions: np.ndarray | None = None) -> np.ndarray:
    """`root` (T, 1, 3) plus every bone of `joints` (T, 22, 3) along its own direction (or the given
    unit `directions` (T, 21, 3)) at the target length, accumulated from the root outward."""
    if directions is None:
        directions = _unit(joints[:, 1:] - joints[:, PARENTS[1:]], "bone")        # (T, 21, 3)
    bones = np.concatenate([np.zeros_like(directions[:, :1]), directions], axis=1) * target_bone_lengths()[:, None]
    return root + ANCESTORS @ bones


def uniform_skeleton(joints: np.ndarray) -> np.ndarray:
    """Every bone keeps its direction and takes the target length; the root path is scaled by the
    ratio of target to source leg length (frame 0). (T, 22, 3) -> (T, 22, 3)"""
    target = target_bone_lengths()
    scale = target[list(LEG_JOINTS)].sum() / bone_lengths(joints[0])[list(LEG_JOINTS)].sum()
    return _rebuild(scale * joints[:, :1], joints)


def fit_bones(joints: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Generated joints on the skeleton: each bone keeps its direction (parent to child) and takes
    the skeleton's length, from the root (which stays) outward; a zero-length bone takes its rest
    direction. The model's joints come from predicted root-relative positions, whose bone lengths
    wander (a forearm of 0.16 to 0.46 m where the skeleton's is 0.26); after this every frame has
    the skeleton's bones, as a BVH does. offsets (22, 3): the skeleton's rest offsets (a model
    bundle's skeleton.offsets), default RAW_OFFSETS x the target bone lengths.
    (T, 22, 3) -> (T, 22, 3) float32. web/src/core/motion.ts fitBones is the same function."""
    joints = np.asarray(joints, np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must be (T, {NUM_JOINTS}, 3), got {joints.shape}")
    offsets = RAW_OFFSETS * target_bone_lengths()[:, None] if offsets is None else np.asarray(offsets, np.float64)
    if offsets.shape != (NUM_JOINTS, 3):
        raise ValueError(f"offsets must be ({NUM_JOINTS}, 3), got {offsets.shape}")
    lengths = np.linalg.norm(offsets, axis=-1)                                     # (22,)
    rest = offsets[1:] / np.maximum(lengths[1:, None], 1e-12)
    v = joints[:, 1:] - joints[:, PARENTS[1:]]
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    directions = np.where(norm > 1e-9, v / np.maximum(norm, 1e-12), rest)          # (T, 21, 3)
    bones = np.concatenate([np.zeros_like(directions[:, :1]), directions], axis=1) * lengths[:, None]
    return (joints[:, :1] + ANCESTORS @ bones).astype(np.float32)


FOOT_JOINTS = FOOT_LEFT + FOOT_RIGHT   # the joints of the 4 contact features, in their order
# m: the highest a foot joint stands in contact, per FOOT_JOINTS. The data's contact frames (val split)
# put the ankles at 0.09-0.10 m (median; 95th percentile 0.12-0.13) and the toes at 0.00 (0.03-0.04).
PLANT_HEIGHTS = (0.15, 0.05, 0.15, 0.05)


def foot_contacts(features: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Which foot joint stands on the floor in which frame: the model's contact feature says so
    (> 0.5) and the joint is no higher than PLANT_HEIGHTS (a contact predicted for a lifted foot is
    not one). Frame by frame, so a frame's contacts do not change when the clip is extended.
    features (T, 263) denormalised, joints (T, 22, 3) from them -> (T, 4) bool for FOOT_JOINTS.
    web/src/core/motion.ts footContacts."""
    features, joints = np.asarray(features, np.float64), np.asarray(joints, np.float64)
    _check_features(features)
    if joints.shape != (len(features), NUM_JOINTS, 3):
        raise ValueError(f"joints must be ({len(features)}, {NUM_JOINTS}, 3), got {joints.shape}")
    heights = joints[:, list(FOOT_JOINTS), 1]                                        # (T, 4)
    return (features[:, CONTACT] > 0.5) & (heights <= np.asarray(PLANT_HEIGHTS))


def _joints_and_contacts(joints, contacts) -> tuple[np.ndarray, np.ndarray]:
    """plant_feet's and lock_feet's inputs as float64 (T, 22, 3) and bool (T, 4), or a ValueError
    naming the wrong shape."""
    joints = np.asarray(joints, np.float64)
    contacts = np.asarray(contacts, bool)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must be (T, {NUM_JOINTS}, 3), got {joints.shape}")
    if contacts.shape != (len(joints), len(FOOT_JOINTS)):
        raise ValueError(f"contacts must be ({len(joints)}, {len(FOOT_JOINTS)}), got {contacts.shape}")
    return joints, contacts


def plant_feet(joints: np.ndarray, contacts: np.ndarray, keep: np.ndarray | None = None,
               target: np.ndarray | None = None) -> np.ndarray:
    """A body standing on both feet does not glide: from frame t to t+1, where both feet have a joint
    in contact in both frames, the whole body moves (in X and Z) by minus the mean slide of those
    joints. Steps on one foot keep the model's path (planting those too halves this model's walks:
    docs/design.md, "Planted feet"). Poses and bone lengths are unchanged; the correction adds up
    over the clip (frame 0 stays). joints (T, 22, 3), contacts (T, 4) bool for FOOT_JOINTS ->
    (T, 22, 3) float32. web/src/core/motion.ts plantFeet is the same function.

    keep (T,) bool, for an edit: the frames whose place it keeps are moved by `target` (T, 2) in X, Z
    (default 0: a clip read back from what was shown is planted already), never by what planting does
    elsewhere. A run of other frames ending at a kept frame meets it: its correction is taken back
    evenly over its steps when a kept frame comes before it (it travels as far as it must), else
    counted back from the kept frame (edit_shift)."""
    joints, contacts = _joints_and_contacts(joints, contacts)
    feet = joints[:, list(FOOT_JOINTS)][:, :, [0, 2]]                                 # (T, 4, 2)
    slide = np.diff(feet, axis=0)                                                      # (T-1, 4, 2)
    standing = contacts[1:] & contacts[:-1]                                            # (T-1, 4)
    both = standing[:, :len(FOOT_LEFT)].any(1) & standing[:, len(FOOT_LEFT):].any(1)  # (T-1,) both feet down
    standing &= both[:, None]
    step = -(slide * standing[..., None]).sum(1) / np.maximum(standing.sum(1), 1)[:, None]
    if keep is None:
        shift = np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)])            # (T, 2)
    else:
        shift = edit_shift(step, np.asarray(keep, bool), target)
    out = joints.copy()
    out[:, :, 0] += shift[:, None, 0]
    out[:, :, 2] += shift[:, None, 1]
    return out.astype(np.float32)


def edit_shift(step: np.ndarray, keep: np.ndarray, target: np.ndarray | None = None) -> np.ndarray:
    """plant_feet's shift (T, 2) with kept frames: `target` on them (default 0); each run [a, b) of the
    others adds up the steps from the kept frame before it and, when a kept frame b follows, gives
    back what it misses at b evenly over its b - a + 1 steps; a run at the clip's start instead
    counts back from b (shift[t] = target[b] - steps t..b-1), one at the end adds up freely."""
    T = len(step) + 1
    if keep.shape != (T,):
        raise ValueError(f"keep must be ({T},), got {keep.shape}")
    target = np.zeros((T, 2)) if target is None else np.asarray(target, np.float64)
    if target.shape != (T, 2):
        raise ValueError(f"target must be ({T}, 2), got {target.shape}")
    shift = np.where(keep[:, None], target, 0.0)
    for a, b in _runs(~keep):
        if a == 0:
            shift[:b] = (np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)]) if b == T
                         else target[b] - np.cumsum(step[:b][::-1], axis=0)[::-1])
            continue
        shift[a:b] = shift[a - 1] + np.cumsum(step[a - 1:b - 1], axis=0)     # from the kept frame a - 1
        if b < T:
            missed = shift[b - 1] + step[b - 1] - target[b]
            shift[a:b] -= missed * (np.arange(1, b - a + 1) / (b - a + 1))[:, None]
    return shift


LEGS = ((1, 4, 7, 10), (2, 5, 8, 11))   # (hip, knee, ankle, toe) of the left and the right leg
# m: no swing of a toe peaks lower than this: the data's 10th percentile swing peak (toe, train
# split, swings between two stances as lock_feet finds them; python scripts/experiments/measure_foot_lock.py).
SWING_CLEARANCE = 0.062


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every run of True in a (T,) bool array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist()))


def two_bone_ik(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knee and ankle (T, 3) that put the ankle at `target` with each frame's thigh and shin lengths
    kept, the knee bending toward where it was (the pole); a target out of reach straightens the leg
    toward it. hip, knee, ankle, target (T, 3) -> knee', ankle' (T, 3)."""
    l1 = np.linalg.norm(knee - hip, axis=-1, keepdims=True)                        # (T, 1) thigh
    l2 = np.linalg.norm(ankle - knee, axis=-1, keepdims=True)                      # (T, 1) shin
    v = target - hip
    d = np.linalg.norm(v, axis=-1, keepdims=True)
    u = v / np.maximum(d, 1e-9)
    d = np.clip(d, np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
    along = (l1 ** 2 - l2 ** 2 + d ** 2) / (2 * d)                                  # hip -> knee, along u
    radius = np.sqrt(np.maximum(l1 ** 2 - along ** 2, 0.0))
    pole = (knee - hip) - ((knee - hip) * u).sum(-1, keepdims=True) * u
    pole /= np.maximum(np.linalg.norm(pole, axis=-1, keepdims=True), 1e-9)
    return hip + along * u + radius * pole, hip + d * u


def toe_stances(joints: np.ndarray, contacts: np.ndarray) -> np.ndarray:
    """lock_feet's stances: (T, 2) bool per LEGS toe, where the model marks it in contact (contacts,
    foot_contacts' (T, 4)) or it is no higher than PLANT_HEIGHTS and its squared step from the frame
    before is under CONTACT_STEP2 (HumanML3D's contact rule). joints (T, 22, 3)."""
    out = []
    for side, (_, _, _, toe) in enumerate(LEGS):
        step2 = np.concatenate([[np.inf], ((joints[1:, toe] - joints[:-1, toe]) ** 2).sum(-1)])
        low = joints[:, toe, 1] <= PLANT_HEIGHTS[2 * side + 1]
        out.append(contacts[:, 2 * side + 1] | ((step2 < CONTACT_STEP2) & low))
    return np.stack(out, axis=-1)


def lock_feet(joints: np.ndarray, contacts: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """A standing foot stays where it landed; a swinging foot clears the floor. Per leg:
      1. stance (toe_stances): frames where the model marks the toe in contact (contacts,
         foot_contacts'), or where the toe, no higher than PLANT_HEIGHTS, moved less than the data's
         own contact rule (squared step < CONTACT_STEP2, as joints_to_features labels the data);
      2. in each stance the toe stays where it was on the stance's first frame;
      3. in each swing the toe's offset from the model's path eases (smoothstep) from where the last
         stance left it to zero at the next landing (or the clip's end), and a swing between two
         stances whose toe peaks under SWING_CLEARANCE is raised to at least SWING_CLEARANCE x
         sin(pi x its phase); before the first stance the toe keeps the model's path;
      4. no toe below the floor.
    The foot moves rigidly with the toe; knee and ankle come from two_bone_ik at the hip, so every
    bone keeps its length, the hips, body and arms stay. The model's walks slide their standing feet
    (docs/design.md, "Locked feet"). A frame's result depends on its own swing or stance and the one
    before, not on the rest of the clip. joints (T, 22, 3), contacts (T, 4) bool for FOOT_JOINTS ->
    (T, 22, 3) float32. web/src/core/motion.ts lockFeet is the same function.
    keep (T,) bool, for `tricmotion edit`: frames whose legs stay exactly as given (a clip's kept
    frames, already locked when it was made); a stance running out of them holds the toe where the
    last kept frame has it, and a swing that touches them is not lifted."""
    joints, contacts = _joints_and_contacts(joints, contacts)
    T = len(joints)
    keep = np.zeros(T, bool) if keep is None else np.asarray(keep, bool)
    if keep.shape != (T,):
        raise ValueError(f"keep must be ({T},), got {keep.shape}")
    out = joints.copy()
    stances = toe_stances(joints, contacts)                                         # (T, 2)
    for side, (hip, knee, ankle, toe) in enumerate(LEGS):
        xz, y = joints[:, toe][:, [0, 2]], joints[:, toe, 1]                      # (T, 2), (T,)
        stance = stances[:, side]
        delta = np.zeros((T, 2))                                                    # toe's XZ offset
        lift = np.zeros(T)
        runs = _runs(stance)
        for s, e in runs:
            kept = np.nonzero(keep[s:e])[0]
            anchor = s + kept[-1] if len(kept) else s
            delta[s:e] = xz[anchor] - xz[s:e]
            delta[s:e][keep[s:e]] = 0.0
        for k, (s, e) in enumerate(runs):                                           # the swing after run k
            stop = runs[k + 1][0] if k + 1 < len(runs) else T
            if stop == e:
                continue
            phase = (np.arange(e, stop) - e + 1) / (stop - e + 1)                  # (n,) in (0, 1)
            delta[e:stop] = (1 - phase * phase * (3 - 2 * phase))[:, None] * delta[e - 1]   # smoothstep
            if stop < T and y[e:stop].max() < SWING_CLEARANCE and not keep[e:stop].any():
                lift[e:stop] = np.maximum(0.0, SWING_CLEARANCE * np.sin(np.pi * phase) - y[e:stop])
        lift = np.maximum(lift, -y)
        shift = np.stack([delta[:, 0], lift, delta[:, 1]], axis=-1)                # (T, 3)
        shift[keep] = 0.0
        out[:, knee], out[:, ankle] = two_bone_ik(joints[:, hip], joints[:, knee], joints[:, ankle],
                                                  joints[:, ankle] + shift)
        out[:, toe] = out[:, ankle] + (joints[:, toe] - joints[:, ankle])
    out[keep] = joints[keep]
    return out.astype(np.float32)


def planted(features: np.ndarray, joints: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """What the page, the CLI and the exports show: plant_feet, then lock_feet, on the contacts of
    foot_contacts; keep (T,) bool: an edit's frames whose place and legs stay as the clip has them.
    features (T, 263) denormalised, joints (T, 22, 3) -> (T, 22, 3) float32."""
    contacts = foot_contacts(features, joints)
    return lock_feet(plant_feet(joints, contacts, keep), contacts, keep)


def features_to_joints_fk(features: np.ndarray) -> np.ndarray:
    """Joints by forward kinematics of the 6D rotation features on the skeleton's bones, the root
    from the root features (the other reading of a 263-vector; HumanML3D's recover_from_rot):
    bone j's world rotation is that of ROTATION_PARENT[j] (the root's yaw for a chain's first bone)
    times its local rotation, its direction that rotation applied to RAW_OFFSETS[j]. Bone lengths
    are exact by construction; where the predicted rotations disagree with the predicted positions,
    the joints land elsewhere than features_to_joints'. (T, 263) -> (T, 22, 3) float32"""
    from .quaternion import cont6d_to_matrix

    features = np.asarray(features, np.float64)
    _check_features(features)
    T = features.shape[0]
    root = _recover_from_ric(features, np)[:, :1]                                  # (T, 1, 3)
    half_yaw = np.cumsum(np.concatenate([[0.0], features[:-1, 0]]))              # as _recover_from_ric
    c, s = np.cos(2 * half_yaw), np.sin(2 * half_yaw)
    yaw = np.zeros((T, 3, 3))            # world -> the root's frame: glob[0] of joints_to_features, a quirk kept
    yaw[:, 0, 0], yaw[:, 0, 2], yaw[:, 1, 1], yaw[:, 2, 0], yaw[:, 2, 2] = c, s, 1.0, -s, c
    local = cont6d_to_matrix(features[:, ROT].reshape(T, NUM_JOINTS - 1, 6))       # (T, 21, 3, 3)
    world = np.zeros((T, NUM_JOINTS, 3, 3))
    world[:, 0] = yaw
    for j in range(1, NUM_JOINTS):                                                 # parents come first
        world[:, j] = world[:, ROTATION_PARENT[j]] @ local[:, j - 1]
    directions = np.einsum("tjab,jb->tja", world[:, 1:], RAW_OFFSETS[1:])
    return _rebuild(root, np.zeros((T, NUM_JOINTS, 3)), directions).astype(np.float32)


def _forward(across: np.ndarray) -> np.ndarray:
    """Horizontal forward direction Y x across (not normalised). (..., 3) -> (..., 3)"""
    return np.cross(np.array([0.0, 1.0, 0.0]), across)


def _yaw_to_face_z(forward: np.ndarray) -> np.ndarray:
    """Yaw quaternions that turn horizontal forward directions onto +Z. (..., 3) -> (..., 4)"""
    forward = _unit(forward, "facing direction (hip/shoulder axis vertical?)")
    return qbetween(forward, np.array([0.0, 0.0, 1.0]))


def normalize_joints(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's normalisation: uniform skeleton, floor at 0, frame 0's root at x = z = 0 and
    facing +Z. Metres, Y up. (T, 22, 3) -> (T, 22, 3) float64"""
    joints = uniform_skeleton(_check_joints(joints))
    joints = joints - np.array([0.0, joints[..., 1].min(), 0.0])
    joints = joints - joints[0, 0] * np.array([1.0, 0.0, 1.0])
    r_hip, l_hip, r_shoulder, l_shoulder = FACE_JOINTS
    first = joints[0]
    across = (first[r_hip] - first[l_hip]) + (first[r_shoulder] - first[l_shoulder])
    return qrot(_yaw_to_face_z(_forward(across)), joints)


def mirror_joints(joints: np.ndarray) -> np.ndarray:
    """Mirror a clip as HumanML3D does: X negated, left and right joints swapped. (..., 22, 3)"""
    joints = np.asarray(joints)
    if joints.ndim < 2 or joints.shape[-2:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must be (..., {NUM_JOINTS}, 3), got {joints.shape}")
    return joints[..., MIRROR_PERM, :] * np.array([-1.0, 1.0, 1.0], dtype=joints.dtype)


def _check_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must be (T, {NUM_JOINTS}, 3), got {joints.shape}")
    if len(joints) < 2:
        raise ValueError(f"need at least 2 frames to take velocities, got {len(joints)}")
    if not np.isfinite(joints).all():
        raise ValueError("joints contain NaN or inf")
    return joints.astype(np.float64)


# ---------------------------------------------------------------------------------- features

def root_yaw(pos: np.ndarray) -> np.ndarray:
    """Root yaw quaternions per frame of normalised joints, from the smoothed facing direction (frame 0:
    identity), as joints_to_features takes them. (T, 22, 3) -> (T, 4)"""
    r_hip, l_hip, r_shoulder, l_shoulder = FACE_JOINTS
    across = _unit((pos[:, l_hip] - pos[:, r_hip]) + (pos[:, r_shoulder] - pos[:, l_shoulder]),
                   "hip/shoulder axis")
    # imported here: scipy.ndimage takes about 0.5 s to import, and sampling (features -> joints) never
    # needs it, only making features from joints does (docs/performance.md, "The command line")
    from scipy.ndimage import gaussian_filter1d
    forward = gaussian_filter1d(_forward(across), FACING_SMOOTH_SIGMA, axis=0, mode="nearest")
    yaw = _yaw_to_face_z(forward)                                                  # (T, 4)
    yaw[0] = (1.0, 0.0, 0.0, 0.0)
    return yaw


def root_turn(joints: np.ndarray) -> np.ndarray:
    """The root angular velocity feature without HumanML3D's sign flip: arcsin of the y part of the yaw
    step quaternion taken with w >= 0, so that integrating it gives back the facing when it crosses
    180 degrees (joints_to_features keeps the quirk for the data). (T, 22, 3) -> (T-1,) float32"""
    yaw = root_yaw(normalize_joints(joints))
    step = qmul(yaw[1:], qinv(yaw[:-1]))                                           # (T-1, 4)
    return np.arcsin(np.clip(np.sign(step[:, 0] + 1e-300) * step[:, 2], -1.0, 1.0)).astype(np.float32)


def joints_to_features(joints: np.ndarray, feet_threshold: float = CONTACT_STEP2) -> np.ndarray:
    """HumanML3D's 263-dim features of a clip. Joints in metres, Y up, 20 fps.

    (T, 22, 3) -> (T-1, 263) float32. `feet_threshold` bounds the squared per-frame displacement
    (m^2) of a foot joint that counts as contact.
    """
    pos = normalize_joints(joints)                                                 # (T, 22, 3)
    n = len(pos)
    yaw = root_yaw(pos)                                                            # (T, 4)

    # Root: yaw velocity, XZ velocity (in the next frame's yaw), height.
    yaw_step = qmul(yaw[1:], qinv(yaw[:-1]))                                       # (T-1, 4)
    root_vel = qrot(yaw[1:], pos[1:, 0] - pos[:-1, 0])                             # (T-1, 3)
    root = np.concatenate([np.arcsin(np.clip(yaw_step[:, 2:3], -1.0, 1.0)),
                           root_vel[:, [0, 2]], pos[:-1, 0, 1:2]], axis=-1)        # (T-1, 4)

    # Root-relative positions, turned into the root's yaw frame.
    rel = pos - pos[:, :1] * np.array([1.0, 0.0, 1.0])
    ric = qrot(yaw[:, None], rel)[:-1, 1:]                                         # (T-1, 21, 3)

    # Local rotations: each bone's shortest arc from its rest direction, relative to its parent's.
    bone_rot = qbetween(RAW_OFFSETS[1:], _unit(pos[:, 1:] - pos[:, PARENTS[1:]], "bone"))
    glob = np.concatenate([yaw[:, None], bone_rot], axis=1)                        # (T, 22, 4)
    local = qmul(qinv(glob[:, ROTATION_PARENT[1:]]), bone_rot)                     # (T, 21, 4)
    rot = quat_to_cont6d(local)[:-1]                                               # (T-1, 21, 6)

    # Joint velocities in the current frame's yaw, and foot contacts.
    vel = qrot(yaw[:-1, None], pos[1:] - pos[:-1])                                 # (T-1, 22, 3)
    feet = list(FOOT_LEFT + FOOT_RIGHT)
    contact = ((pos[1:, feet] - pos[:-1, feet]) ** 2).sum(-1) < feet_threshold     # (T-1, 4)

    features = np.concatenate([root, ric.reshape(n - 1, -1), rot.reshape(n - 1, -1),
                               vel.reshape(n - 1, -1), contact], axis=-1)
    if not np.isfinite(features).all():
        raise ValueError("degenerate pose: features are not finite")
    return features.astype(np.float32)


def _recover_from_ric(features, xp):
    """HumanML3D's recover_from_ric for numpy (xp=np) or torch (xp=torch). (..., T, 263) -> (..., T, 22, 3)

    The root yaw integrates the angular velocity (frame 0: no yaw), the root XZ integrates the
    linear velocity turned back by the yaw of the frame it arrives at, the height is read directly.
    Written with the calls numpy and torch share (cumsum/stack/concatenate with axis=), so that
    the sampling CLI recovers joints without torch and the training losses differentiate through
    the same code.
    """
    zero = xp.zeros_like(features[..., :1, :])                                     # (..., 1, 263)
    prev = xp.concatenate([zero, features[..., :-1, :]], axis=-2)                  # frame t-1's values
    half_yaw = xp.cumsum(prev[..., 0], axis=-1)                                     # (..., T)
    cos, sin = xp.cos(2 * half_yaw)[..., None], xp.sin(2 * half_yaw)[..., None]

    def unturn(x, z):
        """Rotate (x, z) by minus the yaw, about Y."""
        return x * cos - z * sin, x * sin + z * cos

    dx, dz = unturn(prev[..., 1:2], prev[..., 2:3])                                 # (..., T, 1)
    root_x, root_z = xp.cumsum(dx, axis=-2), xp.cumsum(dz, axis=-2)

    ric = features[..., RIC].reshape(*features.shape[:-1], NUM_JOINTS - 1, 3)      # (..., T, 21, 3)
    x, z = unturn(ric[..., 0], ric[..., 2])
    joints = xp.stack([x + root_x, ric[..., 1], z + root_z], axis=-1)
    root = xp.concatenate([root_x, features[..., 3:4], root_z], axis=-1)[..., None, :]
    return xp.concatenate([root, joints], axis=-2)


def _check_features(features) -> None:
    if features.ndim < 2 or features.shape[-1] != FEATURE_DIM:
        raise ValueError(f"features must be (..., T, {FEATURE_DIM}), got {tuple(features.shape)}")


def features_to_joints_torch(features):
    """HumanML3D's recover_from_ric, differentiable (torch). (..., T, 263) -> (..., T, 22, 3)"""
    import torch

    _check_features(features)
    return _recover_from_ric(features, torch)


def features_to_joints(features: np.ndarray) -> np.ndarray:
    """HumanML3D's recover_from_ric (numpy, float64 inside; no torch). (..., T, 263) -> (..., T, 22, 3) float32"""
    features = np.asarray(features)
    _check_features(features)
    if not np.isfinite(features).all():
        raise ValueError("features contain NaN or inf")
    return _recover_from_ric(features.astype(np.float64), np).astype(np.float32)


# ---------------------------------------------------------------------------------- 2D layout

def _layout_2d() -> np.ndarray:
    """For each of the 22 x 12 slots, the 263-index it holds (-1: the one unused slot, [0, 8])."""
    slot = np.full((NUM_JOINTS, 12), -1, dtype=np.int64)
    slot[1:, 0:3] = np.arange(RIC.start, RIC.stop).reshape(21, 3)
    slot[1:, 3:9] = np.arange(ROT.start, ROT.stop).reshape(21, 6)
    slot[:, 9:12] = np.arange(VEL.start, VEL.stop).reshape(22, 3)
    slot[0, 0:4] = np.arange(ROOT.start, ROOT.stop)
    slot[0, 4:8] = np.arange(CONTACT.start, CONTACT.stop)
    return slot.reshape(-1)


SLOT_SOURCE = _layout_2d()                                   # (264,) 263-index per slot, -1 unused
UNUSED_SLOTS = np.flatnonzero(SLOT_SOURCE < 0)               # (1,)
FEATURE_SLOT = np.argsort(SLOT_SOURCE)[len(UNUSED_SLOTS):]   # (263,) slot of each 263-index


def features_to_2d(features):
    """263-vectors to the MoGenTS layout. (..., T, 263) -> (..., T, 22, 12); numpy or torch.

    Joints 1..21: [0:3] root-relative position, [3:9] 6D rotation; all joints: [9:12] local
    velocity; joint 0: [0:4] root values, [4:8] foot contacts, [8] zero.
    """
    if features.ndim < 1 or features.shape[-1] != FEATURE_DIM:
        raise ValueError(f"features must be (..., {FEATURE_DIM}), got {tuple(features.shape)}")
    x = features[..., np.maximum(SLOT_SOURCE, 0)]            # a copy: fancy indexing
    x[..., UNUSED_SLOTS] = 0
    return x.reshape(*features.shape[:-1], NUM_JOINTS, 12)


def features_from_2d(x):
    """The MoGenTS layout back to 263-vectors (slot [0, 8] is ignored). (..., 22, 12) -> (..., 263)"""
    if x.ndim < 2 or tuple(x.shape[-2:]) != (NUM_JOINTS, 12):
        raise ValueError(f"2D motion must be (..., {NUM_JOINTS}, 12), got {tuple(x.shape)}")
    return x.reshape(*x.shape[:-2], NUM_JOINTS * 12)[..., FEATURE_SLOT]
