"""Joint rotations for a joint-position clip on a fixed skeleton, for the BVH and glTF exports.

One algorithm with web/src/core/fit.ts (tests/golden/bvh.json, python -m tricmotion.goldens bvh, ties them).

`fit_rotations`: frame by frame, joints in depth-first order, each joint's local rotation (in its
parent's frame) is chosen so that forward kinematics of the rest offsets lands on the clip:
  - the root stays at the clip's root position;
  - a joint with one child: the previous frame's rotation turned the shortest way onto the child's
    new direction (frame 0 starts from the identity). The child lands exactly; the rotation is
    continuous in time, also where a bone swings past the point opposite its rest direction (an arm
    raised over the head), where the shortest turn from the rest would flip;
  - a joint with several children (pelvis, spine3): the least-squares rotation of all its child
    bones (Kabsch: SVD of the cross-covariance, reflections excluded); where those bones miss by
    more than PRIOR_SLACK (RMS) and the same fit held toward the previous frame's rotation (three
    pseudo-bones of length ROTATION_PRIOR along its axes) turns less by more than PRIOR_GAIN
    degrees, that one (`held`). The fixed
    skeleton cannot always match the clip's arrangement of those bones (this is the fit error);
    where the clip's arrangement is far from the skeleton's (a generated lie-down's hips both behind
    the pelvis) the plain least-squares rotation can swing 150 degrees in one frame step while the
    bones hardly move, the children's rotations undo it at whole frames, and every in-between pose
    (a reader's slerp or Euler interpolation) flips. The held fit keeps it continuous there and
    leaves exact fits exact (docs/blender.md);
  - targets are measured from the joint's forward-kinematics position, so errors do not pile up
    down a chain; leaves keep the identity (their twist is not seen in positions).
`fit_clip`, what the exports use: that rigid fit where it lands within STRETCH_TOLERANCE of the clip
everywhere, else the same fit `stretched`: the child joints of the several-children joints (hips
and spine1, neck and collars) are placed where the clip has them, their offset from the parent
moving from frame to frame (`Fit.placed`), so that every joint lands (a generated lie-down moves
its hips against its pelvis by up to 20 cm, which no rigid skeleton shows; docs/blender.md).
`euler_zxy_continuous`: BVH channels (R = Rz Rx Ry) that change least from frame to frame: of the
two equivalent triples (z, x, y) and (z + 180, 180 - x, y + 180), each wrapped by 360 degrees to
the previous frame's, the nearer; at gimbal lock (|x| = 90 degrees) y keeps the previous value.
`continuous_quaternions`: the same rotations as unit quaternions with no sign flips over time.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

_TINY = 1e-12
PROCRUSTES_ITERATIONS = 10
ROTATION_PRIOR = 0.1   # metres: the pseudo-bones holding a several-children joint to its previous frame's rotation
PRIOR_GAIN = 30.0      # degrees: the held rotation is taken where it turns less than the least-squares one by this
PRIOR_SLACK = 0.05     # metres, RMS over the child bones: a least-squares fit this close is never held
LOCK = 1e-6   # |cos x| below this counts as gimbal lock: y keeps the previous frame's value
STRETCH_TOLERANCE = 0.02   # metres: a rigid fit that misses a joint by more than this is stretched (fit_clip)


@dataclass(frozen=True)
class Fit:
    local: np.ndarray        # (F, J, 3, 3) local rotations, parent frame
    fk: np.ndarray           # (F, J, 3) forward kinematics of the offsets with them, metres
    max_error: float         # max over frames and joints of |fk - clip|, metres
    mean_error: float        # mean of the same
    stretched: tuple[int, ...] = ()    # the joints whose offset moves (stretch=True): children of several-children joints
    placed: np.ndarray | None = None   # (F, J, 3) their offsets from the parent, parent frame, per frame (None: rigid)


def children_of(parents: Sequence[int]) -> list[list[int]]:
    """children[j]: the joints whose parent is j, in index order."""
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    return children


def depth_first(children: list[list[int]]) -> list[int]:
    """Joint order of the file: depth-first from the root (joint 0), children in index order."""
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation matrix taking direction a (3,) to direction b (3,); the identity where
    either is (nearly) zero, a half turn about an axis perpendicular to a where they are opposite."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < _TINY or nb < _TINY:
        return np.eye(3)
    u, v = a / na, b / nb
    c = float(u @ v)
    if c < -1 + 1e-12:
        axis = np.array([0.0, -u[2], u[1]]) if abs(u[0]) < 0.9 else np.array([-u[1], u[0], 0.0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    w = np.cross(u, v)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)                                       # Rodrigues


def best_rotation(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least-squares rotations R with R rest_c ~ target_c for all c: rest (C, 3), target (..., C, 3)
    -> (..., 3, 3). Kabsch: H = sum_c rest_c target_c^T = U S V^T, R = V diag(1, 1, det(V U^T)) U^T."""
    U, _, Vt = np.linalg.svd(np.einsum("ca,...cb->...ab", rest, target))
    V, Ut = np.swapaxes(Vt, -1, -2), np.swapaxes(U, -1, -2)
    D = np.broadcast_to(np.eye(3), V.shape).copy()
    D[..., 2, 2] = np.where(np.linalg.det(V @ Ut) < 0, -1.0, 1.0)
    return V @ D @ Ut


def mean_arrangement(vectors: np.ndarray, lengths: np.ndarray, iterations: int = PROCRUSTES_ITERATIONS) -> np.ndarray:
    """The arrangement of C bones (each at its length) that every frame's bone vectors (F, C, 3)
    match best up to a rotation: generalised Procrustes from frame 0's, `iterations` rounds of
    (rotate every frame onto the mean, average, restore the lengths). -> (C, 3)"""
    unit = lambda v: v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _TINY)  # noqa: E731
    mean = unit(vectors[0]) * lengths[:, None]
    for _ in range(iterations):
        R = best_rotation(mean, vectors)                                         # (F, 3, 3)
        mean = unit(np.einsum("fba,fcb->ca", R, vectors) / len(vectors)) * lengths[:, None]
    return mean


def rest_offsets(joints: np.ndarray, parents: Sequence[int], skeleton: np.ndarray | None = None) -> np.ndarray:
    """The offsets (J, 3) the rotations are fitted on: the skeleton's (default: frame 0's bone vectors),
    except the child bones of a joint with several children (pelvis: hips and spine1; spine3: neck and
    collars), which take the clip's mean arrangement (mean_arrangement, at the skeleton's lengths),
    turned onto the skeleton's as closely as it goes. The root's offset is zero.
    joints (F, J, 3), skeleton (J, 3) or None -> (J, 3)"""
    joints = np.asarray(joints, np.float64)
    bones = np.array([np.zeros(3) if p < 0 else joints[0, j] - joints[0, p] for j, p in enumerate(parents)])
    offsets = bones if skeleton is None else np.array(skeleton, np.float64)
    offsets[0] = 0.0
    for j, kids in enumerate(children_of(parents)):
        if len(kids) > 1:
            mean = mean_arrangement(joints[:, kids] - joints[:, j, None], np.linalg.norm(offsets[kids], axis=-1))
            offsets[kids] = mean @ best_rotation(mean, offsets[kids]).T
    return offsets


def turn_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Degrees of the rotation between rotation matrices a and b (3, 3)."""
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0))))


def held(best: np.ndarray, previous: np.ndarray, rest: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """A several-children joint's rotation: the least-squares `best` (3, 3), unless its child bones
    miss their targets by more than PRIOR_SLACK metres (RMS: no rotation of the skeleton makes the
    clip's arrangement, so the bones do not say the rotation) and the same fit held toward the
    `previous` frame's rotation (three pseudo-bones of ROTATION_PRIOR metres along its axes,
    e_i -> previous e_i) turns less by more than PRIOR_GAIN degrees: then that one. An exact fit is
    never held, however fast it turns. rest, targets (C, 3) as in best_rotation."""
    if np.sqrt(((rest @ best.T - targets) ** 2).sum(-1).mean()) <= PRIOR_SLACK:
        return best
    pseudo = ROTATION_PRIOR * np.eye(3)
    prior = best_rotation(np.concatenate([rest, pseudo]), np.concatenate([targets, pseudo @ previous.T]))
    return prior if turn_angle(previous, prior) < turn_angle(previous, best) - PRIOR_GAIN else best


def stretchable(parents: Sequence[int]) -> tuple[int, ...]:
    """The joints a stretched fit places (Fit.stretched): the children of every joint with several."""
    return tuple(c for kids in children_of(parents) if len(kids) > 1 for c in kids)


def fit_rotations(joints: np.ndarray, parents: Sequence[int], offsets: np.ndarray, stretch: bool = False) -> Fit:
    """Local rotations that put the skeleton (rest offsets (J, 3), parent to joint; the root's is
    ignored) onto the clip (F, J, 3); see the module docstring. stretch: the joints of
    stretchable(parents) land where the clip has them, their offsets per frame in Fit.placed."""
    joints = np.asarray(joints, np.float64)
    offsets = np.asarray(offsets, np.float64)
    F, J = joints.shape[:2]
    children = children_of(parents)
    order = depth_first(children)
    moving = stretchable(parents) if stretch else ()
    local = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    placed = np.broadcast_to(offsets, (F, J, 3)).copy()
    fk = np.empty((F, J, 3))
    world = np.empty((J, 3, 3))                                                  # this frame's
    for t in range(F):
        for j in order:
            p = parents[j]
            parent_world = np.eye(3) if p < 0 else world[p]
            if j in moving:
                placed[t, j] = (joints[t, j] - fk[t, p]) @ parent_world           # parent_world^T (clip - parent)
            fk[t, j] = joints[t, 0] if p < 0 else fk[t, p] + parent_world @ placed[t, j]
            kids = children[j]
            # the child joints, seen from this joint's solved position, in the parent's frame (C, 3)
            targets = (joints[t, kids] - fk[t, j]) @ parent_world
            if len(kids) == 1:
                previous = local[t - 1, j] if t > 0 else np.eye(3)
                local[t, j] = shortest_arc(previous @ offsets[kids[0]], targets[0]) @ previous
            elif kids:
                local[t, j] = best_rotation(offsets[kids], targets)
                if t > 0:
                    local[t, j] = held(local[t, j], local[t - 1, j], offsets[kids], targets)
            world[j] = parent_world @ local[t, j]
    error = np.linalg.norm(fk - joints, axis=-1)                                 # (F, J)
    return Fit(local, fk, float(error.max()), float(error.mean()), moving, placed if stretch else None)


def fit_clip(joints: np.ndarray, parents: Sequence[int], offsets: np.ndarray) -> Fit:
    """The exports' fit: rigid where it lands every joint within STRETCH_TOLERANCE, else stretched."""
    rigid = fit_rotations(joints, parents, offsets)
    return rigid if rigid.max_error <= STRETCH_TOLERANCE else fit_rotations(joints, parents, offsets, stretch=True)


def euler_zxy(m: np.ndarray) -> np.ndarray:
    """Angles (z, x, y) in radians with m = Rz(z) Rx(x) Ry(y), x in [-90, 90] degrees.
    (..., 3, 3) -> (..., 3); at gimbal lock y is 0."""
    x = np.arcsin(np.clip(m[..., 2, 1], -1.0, 1.0))
    free = np.sqrt(np.maximum(0.0, 1 - m[..., 2, 1] ** 2)) >= LOCK
    y = np.where(free, np.arctan2(-m[..., 2, 0], m[..., 2, 2]), 0.0)
    z = np.where(free, np.arctan2(-m[..., 0, 1], m[..., 1, 1]), np.arctan2(m[..., 1, 0], m[..., 0, 0]))
    return np.stack([z, x, y], axis=-1)


def _near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a shifted by whole turns to within half a turn of b."""
    return a + 2 * np.pi * np.round((b - a) / (2 * np.pi))


def nearest_euler(m: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The (z, x, y) of m (J, 3, 3) nearest the previous frame's (J, 3), radians -> (J, 3)."""
    e = euler_zxy(m)
    lock = np.sqrt(np.maximum(0.0, 1 - m[:, 2, 1] ** 2)) < LOCK
    # at the lock only z + sin(x) y is defined: keep the previous y
    sx = np.sign(m[:, 2, 1])
    e[lock, 2] = previous[lock, 2]
    e[lock, 0] = e[lock, 0] - sx[lock] * previous[lock, 2]
    other = np.stack([e[:, 0] + np.pi, np.pi - e[:, 1], e[:, 2] + np.pi], axis=-1)   # the same rotation
    a, b = _near(e, previous), _near(other, previous)
    b[lock] = a[lock]
    pick_b = ((b - previous) ** 2).sum(-1) < ((a - previous) ** 2).sum(-1)
    return np.where(pick_b[:, None], b, a)


# BVH rotation channel orders a joint may take: all six. ZXY's cyclic relabellings (XYZ, YZX) are a
# proper rotation of the axes, so one Euler routine (euler_zxy, nearest_euler) serves them: the angles
# about (A, B, C) of m are the (z, x, y) of m with its rows and columns permuted to (B, C, A). The
# other three (ODD_ORDERS) are an odd permutation: the same permuted matrix is the rotation about the
# permuted axes by the negated angles, so their angles are the negated (z, x, y) of it.
EULER_ORDERS = ("ZXY", "XYZ", "YZX", "ZYX", "YXZ", "XZY")
ODD_ORDERS = ("ZYX", "YXZ", "XZY")
EULER_GAIN = 30.0    # degrees: another order must shorten a joint's Euler travel by this much to be taken
TIE = 1e-6           # degrees: travels this close count as equal (orders often tie exactly; both languages must agree)
_AXIS = {"X": 0, "Y": 1, "Z": 2}


def relabelled(m: np.ndarray, order: str) -> np.ndarray:
    """m (..., 3, 3) written in the axes where `order` reads as Z X Y: its rows and columns taken
    in the order (B, C, A) of order "ABC"."""
    a, b, c = (_AXIS[k] for k in order)
    p = [b, c, a]
    return m[..., p, :][..., :, p]


def euler_orders(local: np.ndarray, bone_frames: np.ndarray | None = None) -> list[str]:
    """Each joint's channel order for a clip's local rotations (F, J, 3, 3): the one whose angles
    travel least over the clip (`travel`: per frame step the largest change of its three channels,
    summed), ZXY unless another's is shorter by EULER_GAIN. A BVH reader interpolates each channel
    linearly between frames; near an order's gimbal lock (ZXY's is 90 degrees about X: a body lying
    down) its angles swing far for a small turn and the in-between pose leaves the chord. Blender
    does not interpolate the file's angles: its importer writes each joint's rotation in its bone's
    rest frame B (the bone along the Y axis) as B^T R B, in the reversed order, and interpolates
    those; with bone_frames (blender_bone_frames, (J, 3, 3)) an order's travel is the larger of the
    two. Travel rather than the largest single step: the model's clips jerk every few frames, and
    those steps, large in every order, hide the lock (docs/blender.md has the comparison)."""
    cost = {o: travel(euler_zxy_continuous(relabelled(local, o))) for o in EULER_ORDERS}      # (J,) each
    if bone_frames is not None:
        seen = np.einsum("jba,fjbc,jcd->fjad", bone_frames, local, bone_frames)  # B^T R B (F, J, 3, 3)
        cost = {o: np.maximum(cost[o], travel(euler_zxy_continuous(relabelled(seen, o[::-1])))) for o in EULER_ORDERS}
    out = []
    for j in range(local.shape[1]):
        least = min(cost[o][j] for o in EULER_ORDERS)
        best = next(o for o in EULER_ORDERS if cost[o][j] <= least + TIE)   # ties (to rounding) by list order
        out.append(best if cost[best][j] < cost[EULER_ORDERS[0]][j] - EULER_GAIN else EULER_ORDERS[0])
    return out


def blender_bone_frames(parents: Sequence[int], offsets: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The rest frames (J, 3, 3) of the bones Blender's BVH importer makes of a file's joints: a bone
    runs from the joint (the file's OFFSETs summed, `offsets` (J, 3)) to its child, the mean of its
    children or its End Site (`ends` (J, 3), leaves' rows used), lengthened along Y by 0.1 where that
    is under 1 mm; its frame is the shortest turn of the Y axis onto it (roll 0, Blender's
    vec_roll_to_mat3)."""
    children = children_of(parents)
    head = np.zeros((len(parents), 3))
    for j, p in enumerate(parents):
        head[j] = 0.0 if p < 0 else head[p] + offsets[j]
    frames = np.empty((len(parents), 3, 3))
    for j, kids in enumerate(children):
        bone = head[kids].mean(0) - head[j] if kids else np.asarray(ends[j], np.float64)
        if np.linalg.norm(bone) <= 1e-3:
            bone = bone + np.array([0.0, 0.1, 0.0])
        frames[j] = shortest_arc(np.array([0.0, 1.0, 0.0]), bone)
    return frames


def travel(angles: np.ndarray) -> np.ndarray:
    """(F, J, 3) degrees -> (J,): per frame step the largest change of a joint's three channels, summed."""
    return np.abs(np.diff(angles, axis=0)).max(axis=2).sum(axis=0) if len(angles) > 1 else np.zeros(angles.shape[1])


def largest_step(angles: np.ndarray) -> np.ndarray:
    """(F, J, 3) degrees -> (J,): the largest change of one channel in one frame step (0 for one frame)."""
    return np.abs(np.diff(angles, axis=0)).max(axis=(0, 2)) if len(angles) > 1 else np.zeros(angles.shape[1])


def euler_continuous(local: np.ndarray, orders: list[str]) -> np.ndarray:
    """BVH angles in degrees of local rotations (F, J, 3, 3), joint j's in orders[j] (its channels'
    order), each frame the equivalent triple nearest the previous frame's. -> (F, J, 3)"""
    m = np.stack([relabelled(local[:, j], o) for j, o in enumerate(orders)], axis=1)
    sign = np.array([-1.0 if o in ODD_ORDERS else 1.0 for o in orders])[:, None]
    return euler_zxy_continuous(m) * sign


def euler_zxy_continuous(local: np.ndarray) -> np.ndarray:
    """BVH angles (z, x, y) in degrees of local rotations (F, J, 3, 3), each frame the equivalent
    triple nearest the previous frame's (frame 0: nearest zero). -> (F, J, 3)"""
    F, J = local.shape[:2]
    out = np.empty((F, J, 3))
    previous = np.zeros((J, 3))
    for t in range(F):
        previous = out[t] = nearest_euler(local[t], previous)
    return np.degrees(out)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices. (..., 3, 3) -> (..., 4); Shepperd's method
    (the largest of w, x, y, z is computed from the diagonal, the others from it)."""
    m = np.asarray(m, np.float64)
    tr = np.trace(m, axis1=-2, axis2=-1)
    d = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)       # (..., 4)
    k = np.argmax(d, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    r = lambda a, b: m[..., a, b]  # noqa: E731
    candidates = [
        np.stack([1 + tr, r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1)], -1),
        np.stack([r(2, 1) - r(1, 2), 1 + 2 * r(0, 0) - tr, r(0, 1) + r(1, 0), r(0, 2) + r(2, 0)], -1),
        np.stack([r(0, 2) - r(2, 0), r(0, 1) + r(1, 0), 1 + 2 * r(1, 1) - tr, r(1, 2) + r(2, 1)], -1),
        np.stack([r(1, 0) - r(0, 1), r(0, 2) + r(2, 0), r(1, 2) + r(2, 1), 1 + 2 * r(2, 2) - tr], -1),
    ]
    for i, c in enumerate(candidates):
        q = np.where((k == i)[..., None], c, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def continuous_quaternions(local: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of local rotations (F, J, 3, 3), each frame's sign the one
    nearer the previous frame's (frame 0: w >= 0). -> (F, J, 4)"""
    q = matrix_to_quat(local)
    q[0] *= np.where(q[0, :, :1] < 0, -1.0, 1.0)
    for t in range(1, len(q)):
        q[t] *= np.where((q[t] * q[t - 1]).sum(-1, keepdims=True) < 0, -1.0, 1.0)
    return q
