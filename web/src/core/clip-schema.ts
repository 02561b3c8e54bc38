/**
 * The clip JSON (docs/editing.md, "Clip JSON"): the page's reader, checked before the page does
 * anything with a clip. The twin of python/tricmotion/clip_schema.py, which every command that reads a
 * clip uses; tests/golden/clip-cases.json holds the two to the same verdict and the same message on
 * every case (tests/web/clip-schema.test.ts, tests/python/test_clip_schema.py).
 *
 *   checkClip(raw)          a parsed clip: returns, or throws a ClipError naming the field
 *   parseClipText(text)     JSON text -> the checked clip
 *
 * The rules are checked in the doc's order, each failure one message "clip: FIELD must ..., got
 * VALUE", the value written by `shown` as Python writes it. The fixed values are clip_schema.json,
 * the skeleton skeleton.json, the longest clip and the most segments limits.json.
 */

import SCHEMA from '../../../python/tricmotion/clip_schema.json';
import SKELETON from '../../../python/tricmotion/skeleton.json';
import LIMITS from '../../../python/tricmotion/limits.json';

export { SCHEMA as CLIP_SCHEMA };

/** A clip JSON that passed checkClip. */
export interface ClipJson {
  fps: number;
  skeleton: { joint_names: string[]; parents: number[]; offsets?: [number, number, number][] };
  /** (frames, 22, 3), metres, Y up */
  joints: number[][][];
  frames?: number;
  units?: string;
  title?: string;
  caption?: string;
  source?: string;
  segments?: ({ kind: string; prompt: string } & Record<string, unknown>)[];
}

/** A clip that breaks a rule of the schema: "clip: FIELD must ..., got VALUE". */
export class ClipError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'ClipError';
  }
}

const REQUIRED = ['fps', 'skeleton', 'joints'] as const;
const TEXTS = ['title', 'caption', 'source'] as const;
const DEPTH_MESSAGE = `clip: nests deeper than ${SCHEMA.max_depth} levels of lists and objects (a clip's joints nest 4)`;

/** A value in a message: a number as String() writes it, a string quoted (cut after shown_chars), a
 * list or an object by what it is (never its insides), a key the clip lacks (undefined) as "nothing". */
export function shown(value: unknown): string {
  if (value === undefined) return 'nothing';
  if (value === null) return 'null';
  if (typeof value === 'boolean' || typeof value === 'number') return String(value);
  if (typeof value === 'string') {
    const n = SCHEMA.shown_chars;
    return JSON.stringify(value.slice(0, n)) + (value.length > n ? '…' : '');
  }
  if (Array.isArray(value)) return `a list of ${value.length} item${value.length === 1 ? '' : 's'}`;
  if (typeof value === 'object') return 'an object';
  return typeof value;
}

const isNumber = (v: unknown): v is number => typeof v === 'number';
const isObject = (v: unknown): v is Record<string, unknown> => typeof v === 'object' && v !== null && !Array.isArray(v);
const has = (o: object, key: string) => Object.prototype.hasOwnProperty.call(o, key);

/** Lists and objects nested deeper than max_depth (the top level is level 1); no recursion. */
function tooDeep(raw: object): boolean {
  const stack: [object, number][] = [[raw, 1]];
  while (stack.length) {
    const [node, depth] = stack.pop()!;
    if (depth > SCHEMA.max_depth) return true;
    for (const child of Array.isArray(node) ? node : Object.values(node))
      if (typeof child === 'object' && child !== null) stack.push([child, depth + 1]);
  }
  return false;
}

/** Every rule of docs/editing.md, "Clip JSON", in its order; the first one broken is a ClipError. */
export function checkClip(raw: unknown): asserts raw is ClipJson {
  if (typeof raw === 'object' && raw !== null && tooDeep(raw)) throw new ClipError(DEPTH_MESSAGE);
  if (!isObject(raw)) throw new ClipError(`clip: must be a JSON object {fps, skeleton, joints, ...}, got ${shown(raw)}`);
  for (const name of REQUIRED)
    if (!has(raw, name))
      throw new ClipError(`clip: ${name} is missing (a clip has fps, skeleton and joints, as tricmotion sample --out x.json and the page's JSON export write it)`);
  const fps = raw.fps;
  if (!(isNumber(fps) && fps > 0 && fps <= SCHEMA.max_fps))
    throw new ClipError(`clip: fps must be a number in (0, ${SCHEMA.max_fps}] (frames per second), got ${shown(fps)}`);
  if (has(raw, 'units') && raw.units !== SCHEMA.units)
    throw new ClipError(`clip: units must be ${JSON.stringify(SCHEMA.units)} (or left out), got ${shown(raw.units)}: convert the clip first`);
  checkSkeleton(raw.skeleton);
  const frames = checkJoints(raw.joints, fps);
  if (has(raw, 'frames') && raw.frames !== frames)
    throw new ClipError(`clip: frames must equal the joints' length ${frames}, got ${shown(raw.frames)}`);
  for (const name of TEXTS)
    if (has(raw, name) && typeof raw[name] !== 'string') throw new ClipError(`clip: ${name} must be a string, got ${shown(raw[name])}`);
  if (has(raw, 'segments')) checkSegments(raw.segments);
}

function checkSkeleton(skeleton: unknown): void {
  const names = SKELETON.joint_names, parents = SKELETON.parents, J = names.length;
  if (!isObject(skeleton))
    throw new ClipError(`clip: skeleton must be an object {joint_names, parents} (the t2m skeleton's), got ${shown(skeleton)}`);
  const gotNames = skeleton.joint_names;
  if (!(Array.isArray(gotNames) && gotNames.length === J))
    throw new ClipError(`clip: skeleton.joint_names must be the t2m skeleton's ${J} joint names in order, got ${shown(gotNames)}`);
  gotNames.forEach((name, j) => {
    if (name !== names[j])
      throw new ClipError(`clip: skeleton.joint_names[${j}] must be ${JSON.stringify(names[j])} (the t2m skeleton's order), got ${shown(name)}: its joints would be read as other joints`);
  });
  const gotParents = skeleton.parents;
  if (!(Array.isArray(gotParents) && gotParents.length === J))
    throw new ClipError(`clip: skeleton.parents must be the t2m skeleton's ${J} parent indices, got ${shown(gotParents)}`);
  gotParents.forEach((parent, j) => {
    if (parent !== parents[j]) throw new ClipError(`clip: skeleton.parents[${j}] must be ${parents[j]} (the t2m skeleton's), got ${shown(parent)}`);
  });
  if (has(skeleton, 'offsets')) {
    const offsets = skeleton.offsets;
    if (!(Array.isArray(offsets) && offsets.length === J))
      throw new ClipError(`clip: skeleton.offsets must be ${J} rows of 3 finite numbers (metres), got ${shown(offsets)}`);
    offsets.forEach((row, j) => {
      if (!(Array.isArray(row) && row.length === 3 && row.every((v) => isNumber(v) && Number.isFinite(v))))
        throw new ClipError(`clip: skeleton.offsets[${j}] must be 3 finite numbers (metres), got ${shown(row)}`);
    });
  }
}

/** The frame count of valid joints: F x J x [x, y, z], F in [min_frames, the longest chain]. */
function checkJoints(joints: unknown, fps: number): number {
  const J = SKELETON.joint_names.length, far = SCHEMA.max_metres;
  if (!Array.isArray(joints)) throw new ClipError(`clip: joints must be a list of frames, each ${J} joints of [x, y, z], got ${shown(joints)}`);
  const F = joints.length;
  if (F < SCHEMA.min_frames) throw new ClipError(`clip: joints must have at least ${SCHEMA.min_frames} frames, got ${F}`);
  const longest = LIMITS.chain_seconds.max;
  if (F > longest * fps)
    throw new ClipError(`clip: joints has ${F} frames, ${F / fps} s at ${fps} fps; a clip is at most ${longest} s (${Math.floor(longest * fps)} frames), the longest chain the tools make (limits.json chain_seconds)`);
  for (let t = 0; t < F; t++) {
    const frame: unknown = joints[t];
    if (!Array.isArray(frame) || frame.length !== J) throw new ClipError(`clip: joints[${t}] must be a list of ${J} joints (the skeleton's), got ${shown(frame)}`);
    for (let j = 0; j < J; j++) {
      const p: unknown = frame[j];
      if (!Array.isArray(p) || p.length !== 3) throw new ClipError(`clip: joints[${t}][${j}] must be [x, y, z], 3 numbers, got ${shown(p)}`);
      for (let k = 0; k < 3; k++) {
        const v: unknown = p[k];
        if (!isNumber(v)) throw new ClipError(`clip: joints[${t}][${j}][${k}] must be a number (metres), got ${shown(v)}`);
        if (!Number.isFinite(v)) throw new ClipError(`clip: joints[${t}][${j}][${k}] must be a finite number, got ${shown(v)}`);
        if (!(Math.abs(v) <= far)) throw new ClipError(`clip: joints[${t}][${j}][${k}] = ${shown(v)} lies more than ${far} m from the origin: not metres, or not a motion`);
      }
    }
  }
  return F;
}

function checkSegments(segments: unknown): void {
  const most = LIMITS.chain_segments.max;
  if (!(Array.isArray(segments) && segments.length <= most))
    throw new ClipError(`clip: segments must be a list of at most ${most} edits (limits.json chain_segments), got ${shown(segments)}`);
  segments.forEach((segment, i) => {
    if (!isObject(segment)) throw new ClipError(`clip: segments[${i}] must be an object {kind, prompt, ...} (as tricmotion edit writes it), got ${shown(segment)}`);
    for (const name of ['kind', 'prompt'])
      if (typeof segment[name] !== 'string') throw new ClipError(`clip: segments[${i}].${name} must be a string, got ${shown(segment[name])}`);
  });
}

/** JSON text -> the clip, checked. */
export function parseClipText(text: string): ClipJson {
  let raw: unknown;
  try {
    raw = JSON.parse(text);
  } catch (e) {
    throw new ClipError(`clip: not JSON: ${(e as Error).message.slice(0, 120)}`);
  }
  checkClip(raw);
  return raw;
}
