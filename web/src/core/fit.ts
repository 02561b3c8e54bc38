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
 *   targets from the joint's forward-kinematics position; leaves: identity.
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

export interface Fit {
  /** local rotations [frame][joint], parent frame */
  local: Quat[][];
  /** forward kinematics of the offsets with them [frame][joint], metres */
  fk: Vec3[][];
  /** max and mean over frames and joints of |fk - clip|, metres */
  maxError: number;
  meanError: number;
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

export function fitRotations(clip: Clip, offsets: Vec3[]): Fit {
  const { parents } = clip.skeleton;
  const J = parents.length;
  const children = childrenOf(clip.skeleton);
  const order = depthFirst(children);
  const local: Quat[][] = [];
  const fk: Vec3[][] = [];
  let maxError = 0, sumError = 0;
  for (let t = 0; t < clip.frames; t++) {
    const l: Quat[] = new Array(J).fill(IDENTITY);
    const world: Quat[] = new Array(J).fill(IDENTITY);
    const f: Vec3[] = new Array(J);
    for (const j of order) {
      const p = parents[j];
      const parentWorld = p < 0 ? IDENTITY : world[p];
      f[j] = p < 0 ? position(clip, t, 0) : add(f[p], qrot(parentWorld, offsets[j]));
      const kids = children[j];
      // the child joints, seen from this joint's solved position, in the parent's frame
      const toParent = qinv(parentWorld);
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
  }
  return { local, fk, maxError, meanError: sumError / (clip.frames * J) };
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

/** BVH rotation channel orders a joint may take (python/tricmotion/rotation_fit.py EULER_ORDERS):
 * Z X Y and its cyclic relabellings, so one Euler routine (eulerZxyNear) serves all three. */
export const EULER_ORDERS = ['ZXY', 'XYZ', 'YZX'] as const;
export type EulerOrder = (typeof EULER_ORDERS)[number];
/** degrees: another order must shorten a joint's largest Euler step by this much to be taken */
export const EULER_GAIN = 10;
const AXIS = { X: 0, Y: 1, Z: 2 } as const;

/** q written in the axes where `order` reads as Z X Y (rotation_fit.relabelled): its vector part in the order (B, C, A) of "ABC". */
export function relabelled(q: Quat, order: EulerOrder): Quat {
  const [a, b, c] = [...order].map((k) => AXIS[k as keyof typeof AXIS]);
  const v = [q[1], q[2], q[3]];
  return [q[0], v[b], v[c], v[a]];
}

/** Each joint's channel order for a clip's local rotations [frame][joint] (rotation_fit.euler_orders):
 * the one whose angles change least from one frame to the next (the largest step of its three
 * channels over the clip), ZXY unless another's is smaller by EULER_GAIN. */
export function eulerOrders(local: Quat[][]): EulerOrder[] {
  const J = local[0]?.length ?? 0;
  const steps = EULER_ORDERS.map((o) => {
    const angles = eulerZxyContinuous(local.map((frame) => frame.map((q) => relabelled(q, o))));
    const largest = new Array<number>(J).fill(0);
    for (let t = 1; t < angles.length; t++)
      for (let j = 0; j < J; j++)
        for (let k = 0; k < 3; k++) largest[j] = Math.max(largest[j], Math.abs(angles[t][j][k] - angles[t - 1][j][k]));
    return largest;
  });
  return Array.from({ length: J }, (_, j) => {
    let best = 0;
    for (let k = 1; k < EULER_ORDERS.length; k++) if (steps[k][j] < steps[best][j]) best = k;
    return steps[best][j] < steps[0][j] - EULER_GAIN ? EULER_ORDERS[best] : EULER_ORDERS[0];
  });
}

/** BVH angles [frame][joint] in degrees, joint j's in orders[j] (its channels' order), each frame nearest the previous. */
export function eulerContinuous(local: Quat[][], orders: readonly EulerOrder[]): Vec3[][] {
  return eulerZxyContinuous(local.map((frame) => frame.map((q, j) => relabelled(q, orders[j]))));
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
