/** A motion clip: joint positions per frame on a named skeleton. */

import { CLIP_SCHEMA, checkClip } from './clip-schema';

export interface Skeleton {
  jointNames: string[];
  /** parents[j] is the parent joint of j, -1 for the root (joint 0) */
  parents: number[];
  /** rest offsets (J, 3) in metres, parent to joint, when known (a model's skeleton.offsets): the
   * bones the exports fit their rotations on (else frame 0's bones) */
  offsets?: [number, number, number][];
}

export interface Clip {
  /** (frames, joints, 3) row-major, metres, Y up */
  joints: Float32Array;
  frames: number;
  fps: number;
  skeleton: Skeleton;
  /** what the clip shows (a prompt or a caption) */
  title: string;
  /** the stem of its export files (core/filename.ts fileStem); without it, one made from the title */
  fileName?: string;
}

/** Check a skeleton read from JSON: names and parents of equal length, one root first, parents before children. */
export function parseSkeleton(raw: unknown): Skeleton {
  const s = raw as { joint_names?: unknown; parents?: unknown; offsets?: unknown };
  if (!s || !Array.isArray(s.joint_names) || !Array.isArray(s.parents))
    throw new Error('skeleton: expected {joint_names: string[], parents: number[]}');
  const jointNames = s.joint_names.map(String);
  const parents = s.parents as number[];   // checked below: numbers only (Number(true) would be joint 1)
  if (jointNames.length !== parents.length || parents.length === 0)
    throw new Error(`skeleton: ${jointNames.length} joint names but ${parents.length} parents`);
  parents.forEach((p, j) => {
    if (typeof p !== 'number' || (j === 0 ? p !== -1 : !(Number.isInteger(p) && p >= 0 && p < j)))
      throw new Error(`skeleton.parents[${j}] = ${JSON.stringify(p)} (joint ${jointNames[j]}): the root must be joint 0 (-1) and every other joint's parent the index of an earlier joint`);
  });
  if (s.offsets === undefined || s.offsets === null) return { jointNames, parents };
  const ok = Array.isArray(s.offsets) && s.offsets.length === parents.length && s.offsets.every((r) =>
    Array.isArray(r) && r.length === 3 && r.every((v) => typeof v === 'number' && Number.isFinite(v)));
  if (!ok) throw new Error(`skeleton: offsets must be ${parents.length} rows of 3 finite numbers`);
  return { jointNames, parents, offsets: (s.offsets as number[][]).map((r) => [r[0], r[1], r[2]]) };
}

/** children[j]: the joints whose parent is j */
export function childrenOf(skeleton: Skeleton): number[][] {
  const children: number[][] = skeleton.parents.map(() => []);
  skeleton.parents.forEach((p, j) => { if (p >= 0) children[p].push(j); });
  return children;
}

/** A clip from a parsed clip JSON (docs/editing.md, "Clip JSON"), checked first by checkClip
 * (core/clip-schema.ts, the twin of the CLI's reader): a ClipError names the field. Its title: `title`,
 * else the JSON's title, else its caption (a dataset clip's). */
export function clipFromJson(raw: unknown, title?: string): Clip {
  checkClip(raw);
  const skeleton = parseSkeleton(raw.skeleton);
  const J = skeleton.parents.length;
  const frames = raw.joints.length;
  const joints = new Float32Array(frames * J * 3);
  raw.joints.forEach((frame, t) => frame.forEach((p, j) => joints.set(p, (t * J + j) * 3)));
  return { joints, frames, fps: raw.fps, skeleton, title: title ?? raw.title ?? raw.caption ?? '' };
}

/** The clip as the clip JSON (the page's "JSON" export; docs/editing.md, "Clip JSON"): joints rounded to 0.01 mm. */
export function clipToJson(clip: Clip): string {
  const J = clip.skeleton.parents.length;
  const joints: number[][][] = [];
  for (let t = 0; t < clip.frames; t++) {
    const frame: number[][] = [];
    for (let j = 0; j < J; j++) {
      const o = (t * J + j) * 3;
      frame.push([0, 1, 2].map((k) => Math.round(clip.joints[o + k] * 1e5) / 1e5));
    }
    joints.push(frame);
  }
  return JSON.stringify({
    title: clip.title,
    fps: clip.fps,
    frames: clip.frames,
    units: CLIP_SCHEMA.units,
    skeleton: { joint_names: clip.skeleton.jointNames, parents: clip.skeleton.parents },
    joints,
  });
}
