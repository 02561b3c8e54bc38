/**
 * BVH export of a joint-position clip: the same file as python/tricmotion/bvh_export.py writes
 * (tests/golden/bvh.json ties the two).
 *
 * Offsets are the skeleton's rest offsets when the clip has them (a model's skeleton.offsets), else
 * frame 0's bone vectors; the rotations are fitted by ./fit (forward kinematics of the offsets onto
 * the clip) and written as Euler angles continuous from frame to frame; where that rigid fit misses a
 * joint by more than STRETCH_TOLERANCE, the children of the pelvis and spine3 get position channels
 * (their offset per frame) and an OFFSET of zero (bvh_export.py says why). `maxError` / `meanError`:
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
import { blenderBoneFrames, depthFirst, eulerContinuous, eulerOrders, fitClip, position, restOffsets, type EulerOrder } from './fit';
import { norm, type Vec3 } from './quat';

/** End Site length (metres) past each leaf joint, along its bone. */
const END_SITE_LENGTH = 0.05;

export interface BvhResult {
  text: string;
  /** largest distance (m) between a joint of the clip and the same joint from the BVH's kinematics */
  maxError: number;
  /** mean of the same over frames and joints */
  meanError: number;
  /** whether the fit is stretched (position channels on the children of the pelvis and spine3) */
  stretched: boolean;
}

function fmt(x: number): string {
  const s = x.toFixed(6);
  return s === '-0.000000' ? '0.000000' : s;
}

/** A leaf's End Site: END_SITE_LENGTH along its bone (up where the bone has no length). */
function endSite(o: Vec3): Vec3 {
  const n = norm(o);
  return n > 1e-9 ? [o[0] / n * END_SITE_LENGTH, o[1] / n * END_SITE_LENGTH, o[2] / n * END_SITE_LENGTH] : [0, END_SITE_LENGTH, 0];
}

/** offsets: as the file writes them (zero for the stretched joints). */
function hierarchy(clip: Clip, offsets: Vec3[], children: number[][], orders: readonly EulerOrder[], stretched: number[]): string[] {
  const { jointNames } = clip.skeleton;
  const lines: string[] = ['HIERARCHY'];
  const writeJoint = (j: number, depth: number) => {
    const pad = '\t'.repeat(depth);
    lines.push(`${pad}${j === 0 ? 'ROOT' : 'JOINT'} ${jointNames[j]}`, `${pad}{`);
    const moves = j === 0 || stretched.includes(j);
    lines.push(`${pad}\tOFFSET ${offsets[j].map(fmt).join(' ')}`);
    const rotations = [...orders[j]].map((axis) => `${axis}rotation`).join(' ');
    lines.push(moves ? `${pad}\tCHANNELS 6 Xposition Yposition Zposition ${rotations}` : `${pad}\tCHANNELS 3 ${rotations}`);
    for (const c of children[j]) writeJoint(c, depth + 1);
    if (children[j].length === 0) {
      const end = endSite(offsets[j]);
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
  const fit = fitClip(clip, offsets);
  const written = offsets.map((o, j): Vec3 => (fit.stretched.includes(j) ? [0, 0, 0] : o));
  const orders = eulerOrders(fit.local, blenderBoneFrames(clip.skeleton.parents, children, written, offsets.map(endSite)));
  const angles = eulerContinuous(fit.local, orders);
  const lines = hierarchy(clip, written, children, orders, fit.stretched);
  lines.push('MOTION', `Frames: ${clip.frames}`, `Frame Time: ${(1 / clip.fps).toFixed(6)}`);
  for (let t = 0; t < clip.frames; t++) {
    const values: number[] = [...position(clip, t, 0)];
    for (const j of order) {
      if (fit.placed && fit.stretched.includes(j)) values.push(...fit.placed[t][j]);
      values.push(...angles[t][j]);
    }
    lines.push(values.map(fmt).join(' '));
  }
  return { text: lines.join('\n') + '\n', maxError: fit.maxError, meanError: fit.meanError, stretched: fit.stretched.length > 0 };
}
