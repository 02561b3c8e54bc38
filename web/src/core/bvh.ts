/**
 * BVH export of a joint-position clip: the same file as python/tricmotion/bvh_export.py writes
 * (tests/golden/bvh.json ties the two).
 *
 * Offsets are the skeleton's rest offsets when the clip has them (a model's skeleton.offsets), else
 * frame 0's bone vectors; the rotations are fitted by ./fit (forward kinematics of the offsets onto
 * the clip) and written as Euler angles continuous from frame to frame. `maxError` / `meanError`:
 * how far the file's forward kinematics lands from the clip (BVH has no comment line that every
 * reader accepts, so the fit error is told to the user, not written into the file).
 *
 * Format: HIERARCHY / MOTION, root channels "Xposition Yposition Zposition" then its rotation
 * channels, every joint "Zrotation Xrotation Yrotation" (R = Rz Rx Ry) unless the clip takes it near
 * that order's gimbal lock: then "Xrotation Yrotation Zrotation" or "Yrotation Zrotation Xrotation",
 * the one furthest from its lock (./fit eulerOrders). Degrees, metres, Y up, an End Site on every
 * leaf, joints written depth-first in index order.
 */
import { childrenOf, type Clip } from './clip';
import { depthFirst, eulerContinuous, eulerOrders, fitRotations, position, restOffsets, type EulerOrder } from './fit';
import { norm, type Vec3 } from './quat';

/** End Site length (metres) past each leaf joint, along its bone. */
const END_SITE_LENGTH = 0.05;

export interface BvhResult {
  text: string;
  /** largest distance (m) between a joint of the clip and the same joint from the BVH's kinematics */
  maxError: number;
  /** mean of the same over frames and joints */
  meanError: number;
}

function fmt(x: number): string {
  const s = x.toFixed(6);
  return s === '-0.000000' ? '0.000000' : s;
}

function hierarchy(clip: Clip, offsets: Vec3[], children: number[][], orders: readonly EulerOrder[]): string[] {
  const { jointNames } = clip.skeleton;
  const lines: string[] = ['HIERARCHY'];
  const writeJoint = (j: number, depth: number) => {
    const pad = '\t'.repeat(depth);
    lines.push(`${pad}${j === 0 ? 'ROOT' : 'JOINT'} ${jointNames[j]}`, `${pad}{`);
    lines.push(`${pad}\tOFFSET ${offsets[j].map(fmt).join(' ')}`);
    const rotations = [...orders[j]].map((axis) => `${axis}rotation`).join(' ');
    lines.push(j === 0 ? `${pad}\tCHANNELS 6 Xposition Yposition Zposition ${rotations}` : `${pad}\tCHANNELS 3 ${rotations}`);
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
  return lines;
}

export function toBvh(clip: Clip): BvhResult {
  if (clip.frames < 1) throw new Error('BVH export: the clip has no frames');
  if (!clip.joints.every(Number.isFinite)) throw new Error('BVH export: the clip has non-finite joint positions');
  const children = childrenOf(clip.skeleton);
  const order = depthFirst(children);
  const offsets = restOffsets(clip);
  const fit = fitRotations(clip, offsets);
  const orders = eulerOrders(fit.local);
  const angles = eulerContinuous(fit.local, orders);
  const lines = hierarchy(clip, offsets, children, orders);
  lines.push('MOTION', `Frames: ${clip.frames}`, `Frame Time: ${(1 / clip.fps).toFixed(6)}`);
  for (let t = 0; t < clip.frames; t++) {
    const values: number[] = [...position(clip, t, 0)];
    for (const j of order) values.push(...angles[t][j]);
    lines.push(values.map(fmt).join(' '));
  }
  return { text: lines.join('\n') + '\n', maxError: fit.maxError, meanError: fit.meanError };
}
