/**
 * Joint rotations for a joint-position clip on a fixed skeleton, for the BVH and glTF exports: the
 * same algorithm as python/tricmotion/rotation_fit.py (tests/golden/bvh.json ties the two; see that
 * module for the why of each step).
 *
 * restOffsets: the skeleton's offsets (clip.skeleton.offsets, else frame 0's bone vectors), the child
 *   bones of a joint with several children taking the clip's mean arrangement (generalised
 *   Procrustes, at the skeleton's lengths) turned onto the skeleton's.
 * fitRotations: frame by frame, depth-first; one child: the previous frame's rotation turned the
 *   shortest way onto the child's new direction; several: least-squares rotation of the child bones
 *   (Horn), or, where it misses by PRIOR_SLACK, held toward the previous frame's (`held`);
 *   targets from the joint's forward-kinematics position; leaves: identity. With `stretch`, the
 *   children of the several-children joints land where the clip has them (offsets per frame).
 * fitClip: the rigid fit where it lands within STRETCH_TOLERANCE, else the stretched one.
 * eulerZxyNear: the (z, x, y) (R = Rz Rx Ry) nearest the previous frame's, of the two equivalent
 *   triples and their 360-degree wraps; at gimbal lock y keeps the previous value.
 */
import { childrenOf, type Clip } from './clip';
import { IDENTITY, add, bestRotation, norm, qinv, qmul, qrot, rotationBetween, sub, type Quat, type Vec3 } from './quat';

export const PROCRUSTES_ITERATIONS = 10;
/** metres: the pseudo-bones that hold a several-children joint to its previous frame's rotation */
export const ROTATION_PRIOR = 0.1;
/** degrees: the held rotation is taken where it turns less than the least-squares one by this */
export const PRIOR_GAIN = 30;
/** metres, RMS over the child bones: a least-squares fit this close is never held */
export const PRIOR_SLACK = 0.05;
const AXES: Vec3[] = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
/** |cos x| below this counts as gimbal lock */
export const LOCK = 1e-6;
/** metres: a rigid fit that misses a joint by more than this is stretched (fitClip) */
export const STRETCH_TOLERANCE = 0.02;

export interface Fit {
  /** local rotations [frame][joint], parent frame */
  local: Quat[][];
  /** forward kinematics of the offsets with them [frame][joint], metres */
  fk: Vec3[][];
  /** max and mean over frames and joints of |fk - clip|, metres */
  maxError: number;
  meanError: number;
  /** the joints whose offset moves (a stretched fit): children of several-children joints; [] when rigid */
  stretched: number[];
  /** their offsets from the parent [frame][joint], parent frame (null when rigid) */
  placed: Vec3[][] | null;
}

export function position(clip: Clip, t: number, j: number): Vec3 {
  const o = (t * clip.skeleton.parents.length + j) * 3;
  return [clip.joints[o], clip.joints[o + 1], clip.joints[o + 2]];
}

/** Depth-first joint order from the root, children in index order. */
export function depthFirst(children: number[][]): number[] {
  const order: number[] = [];
  const visit = (j: number) => { order.push(j); children[j].forEach(visit); };
  visit(0);
  return order;
}

const scale = (v: Vec3, s: number): Vec3 => [v[0] * s, v[1] * s, v[2] * s];
const unit = (v: Vec3): Vec3 => scale(v, 1 / Math.max(norm(v), 1e-12));

/**
 * The arrangement of C bones (each at its length) that every frame's bone vectors ([F][C]) match
 * best up to a rotation: generalised Procrustes from frame 0's.
 */
export function meanArrangement(vectors: Vec3[][], lengths: number[], iterations = PROCRUSTES_ITERATIONS): Vec3[] {
  let mean = vectors[0].map((v, c) => scale(unit(v), lengths[c]));
  for (let i = 0; i < iterations; i++) {
    const sum: Vec3[] = mean.map(() => [0, 0, 0]);
    for (const frame of vectors) {
      const back = qinv(bestRotation(mean, frame));
      frame.forEach((v, c) => { sum[c] = add(sum[c], qrot(back, v)); });
    }
    mean = sum.map((v, c) => scale(unit(v), lengths[c]));
  }
  return mean;
}

/** The offsets [J] the rotations are fitted on (the root's is zero). */
export function restOffsets(clip: Clip): Vec3[] {
  const { parents } = clip.skeleton;
  const offsets: Vec3[] = parents.map((p, j) => {
    if (j === 0) return [0, 0, 0];
    const s = clip.skeleton.offsets?.[j];
    return s ? [s[0], s[1], s[2]] : sub(position(clip, 0, j), position(clip, 0, p));
  });
  childrenOf(clip.skeleton).forEach((kids, j) => {
    if (kids.length < 2) return;
    const vectors: Vec3[][] = [];
    for (let t = 0; t < clip.frames; t++) vectors.push(kids.map((c) => sub(position(clip, t, c), position(clip, t, j))));
    const mean = meanArrangement(vectors, kids.map((c) => norm(offsets[c])));
    const onto = bestRotation(mean, kids.map((c) => offsets[c]));
    kids.forEach((c, i) => { offsets[c] = qrot(onto, mean[i]); });
  });
  return offsets;
}

/** Degrees of the rotation between unit quaternions a and b. */
export function turnAngle(a: Quat, b: Quat): number {
  const d = Math.abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
  return (2 * Math.acos(Math.min(1, d)) * 180) / Math.PI;
}

/** A several-children joint's rotation: the least-squares `best`, unless its child bones miss their
 * targets by more than PRIOR_SLACK metres (RMS) and the same fit held toward the previous frame's
 * rotation (pseudo-bones of ROTATION_PRIOR metres along its axes) turns less by more than PRIOR_GAIN
 * degrees (rotation_fit.held says why). */
export function held(best: Quat, previous: Quat, rest: Vec3[], targets: Vec3[]): Quat {
  const miss = rest.reduce((sum, r, c) => sum + norm(sub(qrot(best, r), targets[c])) ** 2, 0) / rest.length;
  if (Math.sqrt(miss) <= PRIOR_SLACK) return best;
  const pseudo = AXES.map((a) => scale(a, ROTATION_PRIOR));
  const prior = bestRotation([...rest, ...pseudo], [...targets, ...pseudo.map((a) => qrot(previous, a))]);
  return turnAngle(previous, prior) < turnAngle(previous, best) - PRIOR_GAIN ? prior : best;
}

/** The joints a stretched fit places: the children of every joint with several. */
export function stretchable(children: number[][]): number[] {
  return children.filter((kids) => kids.length > 1).flat();
}

export function fitRotations(clip: Clip, offsets: Vec3[], stretch = false): Fit {
  const { parents } = clip.skeleton;
  const J = parents.length;
  const children = childrenOf(clip.skeleton);
  const order = depthFirst(children);
  const moving = stretch ? stretchable(children) : [];
  const local: Quat[][] = [];
  const fk: Vec3[][] = [];
  const placed: Vec3[][] = [];
  let maxError = 0, sumError = 0;
  for (let t = 0; t < clip.frames; t++) {
    const l: Quat[] = new Array(J).fill(IDENTITY);
    const world: Quat[] = new Array(J).fill(IDENTITY);
    const f: Vec3[] = new Array(J);
    const o: Vec3[] = offsets.slice();
    for (const j of order) {
      const p = parents[j];
      const parentWorld = p < 0 ? IDENTITY : world[p];
      // the child joints, seen from this joint's solved position, in the parent's frame
      const toParent = qinv(parentWorld);
      if (moving.includes(j)) o[j] = qrot(toParent, sub(position(clip, t, j), f[p]));
      f[j] = p < 0 ? position(clip, t, 0) : add(f[p], qrot(parentWorld, o[j]));
      const kids = children[j];
      const targets = kids.map((c) => qrot(toParent, sub(position(clip, t, c), f[j])));
      if (kids.length === 1) {
        const previous = t > 0 ? local[t - 1][j] : IDENTITY;
        l[j] = qmul(rotationBetween(qrot(previous, offsets[kids[0]]), targets[0]), previous);
      } else if (kids.length > 1) {
        const rest = kids.map((c) => offsets[c]);
        l[j] = bestRotation(rest, targets);
        if (t > 0) l[j] = held(l[j], local[t - 1][j], rest, targets);
      }
      world[j] = qmul(parentWorld, l[j]);
    }
    for (let j = 0; j < J; j++) {
      const e = norm(sub(f[j], position(clip, t, j)));
      maxError = Math.max(maxError, e);
      sumError += e;
    }
    local.push(l);
    fk.push(f);
    placed.push(o);
  }
  return { local, fk, maxError, meanError: sumError / (clip.frames * J), stretched: moving, placed: stretch ? placed : null };
}

/** The exports' fit: rigid where it lands every joint within STRETCH_TOLERANCE, else stretched. */
export function fitClip(clip: Clip, offsets: Vec3[]): Fit {
  const rigid = fitRotations(clip, offsets);
  return rigid.maxError <= STRETCH_TOLERANCE ? rigid : fitRotations(clip, offsets, true);
}

const near = (a: number, b: number) => a + 2 * Math.PI * Math.round((b - a) / (2 * Math.PI));
const dist2 = (a: Vec3, b: Vec3) => (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2;

/** (z, x, y) radians of q with R = Rz(z) Rx(x) Ry(y), nearest the previous frame's (z, x, y). */
export function eulerZxyNear(q: Quat, previous: Vec3): Vec3 {
  const [w, x, y, z] = q;
  const m00 = 1 - 2 * (y * y + z * z), m01 = 2 * (x * y - w * z);
  const m10 = 2 * (x * y + w * z), m11 = 1 - 2 * (x * x + z * z);
  const m20 = 2 * (x * z - w * y), m21 = 2 * (y * z + w * x), m22 = 1 - 2 * (x * x + y * y);
  const ex = Math.asin(Math.max(-1, Math.min(1, m21)));
  const wrap = (e: Vec3): Vec3 => [near(e[0], previous[0]), near(e[1], previous[1]), near(e[2], previous[2])];
  if (Math.sqrt(Math.max(0, 1 - m21 * m21)) < LOCK) {
    // only z + sin(x) y is defined: keep the previous y
    return wrap([Math.atan2(m10, m00) - Math.sign(m21) * previous[2], ex, previous[2]]);
  }
  const ez = Math.atan2(-m01, m11), ey = Math.atan2(-m20, m22);
  const a = wrap([ez, ex, ey]);
  const b = wrap([ez + Math.PI, Math.PI - ex, ey + Math.PI]);
  return dist2(b, previous) < dist2(a, previous) ? b : a;
}

/** BVH rotation channel orders a joint may take (python/tricmotion/rotation_fit.py EULER_ORDERS): all
 * six. One Euler routine (eulerZxyNear) serves them: the rotation relabelled so that the order reads
 * as Z X Y; for the three odd ones (ODD_ORDERS) the relabelled rotation turns by the negated angles. */
export const EULER_ORDERS = ['ZXY', 'XYZ', 'YZX', 'ZYX', 'YXZ', 'XZY'] as const;
export type EulerOrder = (typeof EULER_ORDERS)[number];
export const ODD_ORDERS: readonly EulerOrder[] = ['ZYX', 'YXZ', 'XZY'];
/** degrees: another order must shorten a joint's Euler travel by this much to be taken */
export const EULER_GAIN = 30;
/** degrees: travels this close count as equal (orders often tie exactly; both languages must agree) */
export const TIE = 1e-6;
const AXIS = { X: 0, Y: 1, Z: 2 } as const;

/** q written in the axes where `order` reads as Z X Y (rotation_fit.relabelled): its vector part in
 * the order (B, C, A) of "ABC", negated for an odd order (the permutation is then a reflection). */
export function relabelled(q: Quat, order: EulerOrder): Quat {
  const [a, b, c] = [...order].map((k) => AXIS[k as keyof typeof AXIS]);
  const v = [q[1], q[2], q[3]];
  const s = ODD_ORDERS.includes(order) ? -1 : 1;
  return [q[0], s * v[b], s * v[c], s * v[a]];
}

/** Per joint, the travel of its angles in `order` (rotation_fit.travel): per frame step the largest
 * change of its three channels, summed. */
function travel(local: Quat[][], order: EulerOrder): number[] {
  const J = local[0]?.length ?? 0;
  const angles = eulerZxyContinuous(local.map((frame) => frame.map((q) => relabelled(q, order))));
  const sum = new Array<number>(J).fill(0);
  for (let t = 1; t < angles.length; t++)
    for (let j = 0; j < J; j++)
      sum[j] += Math.max(...[0, 1, 2].map((k) => Math.abs(angles[t][j][k] - angles[t - 1][j][k])));
  return sum;
}

/** Each joint's channel order for a clip's local rotations [frame][joint] (rotation_fit.euler_orders):
 * the one whose angles travel least, ZXY unless another's is shorter by EULER_GAIN; with boneFrames
 * (blenderBoneFrames) the larger of the file's travel and that of the angles Blender interpolates
 * (B^-1 R B in the reversed order). */
export function eulerOrders(local: Quat[][], boneFrames?: Quat[]): EulerOrder[] {
  const J = local[0]?.length ?? 0;
  const reversed = (o: EulerOrder) => [...o].reverse().join('') as EulerOrder;
  const seen = boneFrames && local.map((frame) => frame.map((q, j) => qmul(qinv(boneFrames[j]), qmul(q, boneFrames[j]))));
  const steps = EULER_ORDERS.map((o) => {
    const file = travel(local, o);
    if (!seen) return file;
    const blender = travel(seen, reversed(o));
    return file.map((s, j) => Math.max(s, blender[j]));
  });
  return Array.from({ length: J }, (_, j) => {
    const least = Math.min(...steps.map((c) => c[j]));
    const best = steps.findIndex((c) => c[j] <= least + TIE);   // ties (to rounding) by list order
    return steps[best][j] < steps[0][j] - EULER_GAIN ? EULER_ORDERS[best] : EULER_ORDERS[0];
  });
}

/** The rest frames of the bones Blender's BVH importer makes of a file's joints
 * (rotation_fit.blender_bone_frames): from the joint (the file's OFFSETs summed) to its child, the
 * mean of its children or its End Site (`ends`, leaves' entries used), lengthened along Y by 0.1
 * where under 1 mm; the shortest turn of the Y axis onto it. */
export function blenderBoneFrames(parents: number[], children: number[][], offsets: Vec3[], ends: Vec3[]): Quat[] {
  const head: Vec3[] = [];
  parents.forEach((p, j) => { head[j] = p < 0 ? [0, 0, 0] : add(head[p], offsets[j]); });
  return children.map((kids, j) => {
    let bone: Vec3 = ends[j];
    if (kids.length) {
      const mean = kids.reduce((m, c) => add(m, head[c]), [0, 0, 0] as Vec3);
      bone = sub(scale(mean, 1 / kids.length), head[j]);
    }
    if (norm(bone) <= 1e-3) bone = add(bone, [0, 0.1, 0]);
    return rotationBetween([0, 1, 0], bone);
  });
}

/** BVH angles [frame][joint] in degrees, joint j's in orders[j] (its channels' order), each frame nearest the previous. */
export function eulerContinuous(local: Quat[][], orders: readonly EulerOrder[]): Vec3[][] {
  const sign = orders.map((o) => (ODD_ORDERS.includes(o) ? -1 : 1));
  return eulerZxyContinuous(local.map((frame) => frame.map((q, j) => relabelled(q, orders[j]))))
    .map((frame) => frame.map((e, j) => scale(e, sign[j])));
}

/** BVH angles [frame][joint] = (z, x, y) in degrees, each frame nearest the previous (frame 0: zero). */
export function eulerZxyContinuous(local: Quat[][]): Vec3[][] {
  let previous: Vec3[] = local[0]?.map(() => [0, 0, 0]) ?? [];
  return local.map((frame) => {
    previous = frame.map((q, j) => eulerZxyNear(q, previous[j]));
    return previous.map((e) => scale(e, 180 / Math.PI));
  });
}

/** The rotations with each frame's quaternion sign the one nearer the previous frame's (frame 0: w >= 0). */
export function continuousQuaternions(local: Quat[][]): Quat[][] {
  const out: Quat[][] = [];
  local.forEach((frame, t) => {
    out.push(frame.map((q, j) => {
      const ref = t > 0 ? out[t - 1][j] : IDENTITY;
      const dot = q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3];
      const flip = t > 0 ? dot < 0 : q[0] < 0;
      return flip ? [-q[0], -q[1], -q[2], -q[3]] as Quat : q;
    }));
  });
  return out;
}
