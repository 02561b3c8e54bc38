/**
 * BVH export of a joint-position clip.
 *
 * Offsets are the bone vectors of the first frame (so frame 0 is the rest pose); each frame's local
 * rotations are solved so that forward kinematics with those offsets reproduces the joint positions:
 * a joint with one child takes the shortest rotation onto the child's direction, a joint with
 * several children (pelvis, spine3) the least-squares rotation of all its child bones (Horn's
 * method). Exact when bone lengths stay those of frame 0 (HumanML3D clips); otherwise the directions
 * are kept and `maxError` says how far the positions moved.
 *
 * Format: HIERARCHY / MOTION, root channels "Xposition Yposition Zposition Zrotation Xrotation
 * Yrotation", joints "Zrotation Xrotation Yrotation" (R = Rz Rx Ry), degrees, metres, Y up, an
 * End Site on every leaf, joints written depth-first in index order.
 */
import { childrenOf, type Clip } from './clip';
import { IDENTITY, add, bestRotation, norm, qinv, qmul, qrot, rotationBetween, sub, toEulerZXY, type Quat, type Vec3 } from './quat';

/** End Site length (metres) past each leaf joint, along its bone. */
const END_SITE_LENGTH = 0.05;
const DEG = 180 / Math.PI;

export interface BvhResult {
  text: string;
  /** largest distance (m) between a joint of the clip and the same joint from the BVH's kinematics */
  maxError: number;
}

function position(clip: Clip, t: number, j: number): Vec3 {
  const o = (t * clip.skeleton.parents.length + j) * 3;
  return [clip.joints[o], clip.joints[o + 1], clip.joints[o + 2]];
}

/** Depth-first joint order from the root, children in index order. */
function depthFirst(children: number[][]): number[] {
  const order: number[] = [];
  const visit = (j: number) => { order.push(j); children[j].forEach(visit); };
  visit(0);
  return order;
}

/** Local rotation of every joint at frame t, and the positions forward kinematics gives with them. */
function solveFrame(clip: Clip, t: number, offsets: Vec3[], children: number[][], order: number[]): { local: Quat[]; fk: Vec3[] } {
  const J = offsets.length;
  const parents = clip.skeleton.parents;
  const local: Quat[] = new Array(J).fill(IDENTITY);
  const global: Quat[] = new Array(J).fill(IDENTITY);
  const fk: Vec3[] = new Array(J);
  for (const j of order) {
    const p = parents[j];
    const parentGlobal = p < 0 ? IDENTITY : global[p];
    fk[j] = p < 0 ? position(clip, t, 0) : add(fk[p], qrot(global[p], offsets[j]));
    const kids = children[j];
    if (kids.length > 0) {
      // targets in the parent's frame, measured from this joint's solved position
      const toParentFrame = qinv(parentGlobal);
      const targets = kids.map((c) => qrot(toParentFrame, sub(position(clip, t, c), fk[j])));
      const rest = kids.map((c) => offsets[c]);
      local[j] = kids.length === 1 ? rotationBetween(rest[0], targets[0]) : bestRotation(rest, targets);
    }
    global[j] = qmul(parentGlobal, local[j]);
  }
  return { local, fk };
}

function fmt(x: number): string {
  const s = x.toFixed(6);
  return s === '-0.000000' ? '0.000000' : s;
}

export function toBvh(clip: Clip): BvhResult {
  const { parents, jointNames } = clip.skeleton;
  const J = parents.length;
  if (clip.frames < 1) throw new Error('BVH export: the clip has no frames');
  if (!clip.joints.every(Number.isFinite)) throw new Error('BVH export: the clip has non-finite joint positions');
  const children = childrenOf(clip.skeleton);
  const order = depthFirst(children);
  const offsets: Vec3[] = parents.map((p, j) => (p < 0 ? [0, 0, 0] : sub(position(clip, 0, j), position(clip, 0, p))));

  const lines: string[] = ['HIERARCHY'];
  const writeJoint = (j: number, depth: number) => {
    const pad = '\t'.repeat(depth);
    lines.push(`${pad}${j === 0 ? 'ROOT' : 'JOINT'} ${jointNames[j]}`, `${pad}{`);
    lines.push(`${pad}\tOFFSET ${offsets[j].map(fmt).join(' ')}`);
    lines.push(j === 0
      ? `${pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation`
      : `${pad}\tCHANNELS 3 Zrotation Xrotation Yrotation`);
    for (const c of children[j]) writeJoint(c, depth + 1);
    if (children[j].length === 0) {
      const o = offsets[j];
      const n = norm(o);
      const end: Vec3 = n > 1e-9 ? [o[0] / n * END_SITE_LENGTH, o[1] / n * END_SITE_LENGTH, o[2] / n * END_SITE_LENGTH] : [0, END_SITE_LENGTH, 0];
      lines.push(`${pad}\tEnd Site`, `${pad}\t{`, `${pad}\t\tOFFSET ${end.map(fmt).join(' ')}`, `${pad}\t}`);
    }
    lines.push(`${pad}}`);
  };
  writeJoint(0, 0);

  lines.push('MOTION', `Frames: ${clip.frames}`, `Frame Time: ${(1 / clip.fps).toFixed(6)}`);
  let maxError = 0;
  let previous: { x: number; y: number; z: number }[] | null = null;
  for (let t = 0; t < clip.frames; t++) {
    const { local, fk } = solveFrame(clip, t, offsets, children, order);
    for (let j = 0; j < J; j++) maxError = Math.max(maxError, norm(sub(fk[j], position(clip, t, j))));
    // Euler angles unwrapped against the previous frame (same rotation, no 360-degree jumps)
    const angles = local.map((q, j) => {
      const e = toEulerZXY(q);
      const prev = previous?.[j];
      if (!prev) return e;
      const near = (a: number, b: number) => a + 2 * Math.PI * Math.round((b - a) / (2 * Math.PI));
      return { x: e.x, y: near(e.y, prev.y), z: near(e.z, prev.z) };
    });
    previous = angles;
    const values: number[] = [];
    for (const j of order) {
      if (j === 0) values.push(...position(clip, t, 0));
      values.push(angles[j].z * DEG, angles[j].x * DEG, angles[j].y * DEG);
    }
    lines.push(values.map(fmt).join(' '));
  }
  return { text: lines.join('\n') + '\n', maxError };
}
