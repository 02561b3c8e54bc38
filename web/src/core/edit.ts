/**
 * Edits of a motion by inpainting (python/tricmotion/edit.py is the reference; tests/golden/edit.json
 * ties the two): a motion is its normalised 2D layout x2d (F, J, 12), an edit a known-values mask of
 * the same layout (1 = kept). Masks for in-between, body part (python/tricmotion/body_parts.json) and
 * extend; the windows a long edit runs in; re-anchoring of kept ranges after generated frames (the
 * root is stored as velocities). The one planner of an edit: `planEdit` (an EditSpec, in frames, on a
 * motion -> its known values, mask and windows), which the worker runs with `runEdit` (the windows
 * through `generate`).
 */
import BODY_PARTS from '../../../python/tricmotion/body_parts.json';
import { LIMITS } from './settings';
import { generate, type GenerateRequest, type GenerateResult, type Model } from './generate';
import type { LoadedMeta } from './meta';
import { CHANNELS_2D, LEGS, denormalise, featureBlocks, featuresFrom2d, featuresTo2d, normalise } from './motion';

export const PARTS = BODY_PARTS.parts as Record<string, string[]>;
export type PartName = keyof typeof BODY_PARTS.parts;

/** Frames whose legs (every channel of LEGS' joints) an edit's mask (frames, J, 12) keeps -> (frames,) 0/1;
 * the page's shownJoints keeps what it showed of them (python/tricmotion/commands/edit.py legs_kept). */
export function keptLegFrames(mask: ArrayLike<number>, frames: number, J: number): Uint8Array {
  if (mask.length !== frames * J * CHANNELS_2D) throw new Error(`keptLegFrames: a mask of ${mask.length} values for ${frames} frames`);
  const out = new Uint8Array(frames);
  for (let f = 0; f < frames; f++) {
    let all = true;
    for (const leg of LEGS)
      for (const j of leg)
        for (let c = 0; c < CHANNELS_2D; c++) all &&= Boolean(mask[(f * J + j) * CHANNELS_2D + c]);
    out[f] = all ? 1 : 0;
  }
  return out;
}

/** Frames [start, stop) regenerated, the rest kept. -> (frames, J, 12) 0/1 */
export function betweenMask(frames: number, start: number, stop: number, J: number): Uint8Array {
  if (!(start >= 0 && start <= frames && stop >= 0)) throw new Error(`the range ${start}:${stop} (frames) starts outside the clip of ${frames} frames`);
  if (stop > frames) throw new Error(`the range ends at frame ${stop}, past the clip (${frames} frames)`);
  if (stop <= start) throw new Error(`the range ${start}:${stop} (frames) is empty: nothing left to generate`);
  if (start === 0 && stop === frames) throw new Error('the range covers the whole clip, so nothing is kept: generate a new motion instead');
  const per = J * CHANNELS_2D;
  const mask = new Uint8Array(frames * per).fill(1);
  mask.fill(0, start * per, stop * per);
  return mask;
}

/** The joint rows of a body part. */
export function partRows(part: string, jointNames: readonly string[]): number[] {
  const names = PARTS[part];
  if (!names) throw new Error(`unknown body part "${part}": one of ${Object.keys(PARTS).join(', ')}`);
  const missing = names.filter((n) => !jointNames.includes(n));
  if (missing.length) throw new Error(`the skeleton has no joint ${missing.join(', ')} (body part "${part}")`);
  return names.map((n) => jointNames.indexOf(n));
}

/** The part's joint rows regenerated in every frame, the other rows kept. -> (frames, J, 12) 0/1 */
export function partMask(frames: number, part: string, jointNames: readonly string[]): Uint8Array {
  const J = jointNames.length;
  const rows = partRows(part, jointNames);
  const mask = new Uint8Array(frames * J * CHANNELS_2D).fill(1);
  for (let f = 0; f < frames; f++) for (const j of rows) mask.fill(0, (f * J + j) * CHANNELS_2D, (f * J + j + 1) * CHANNELS_2D);
  return mask;
}

/** The clip with `newFrames` to generate after it: x2d zero-padded and a mask keeping the old frames. */
export function extended(x2d: Float64Array, frames: number, newFrames: number, J: number): { x2d: Float64Array; mask: Uint8Array } {
  if (!(newFrames >= 1)) throw new Error(`extend by at least one frame, got ${newFrames}`);
  const per = J * CHANNELS_2D;
  const out = new Float64Array((frames + newFrames) * per);
  out.set(x2d.subarray(0, frames * per));
  const mask = new Uint8Array(out.length);
  mask.fill(1, 0, frames * per);
  return { x2d: out, mask };
}

/** Windows [start, stop) of at most maxFrames over every frame with something unknown, each starting
 * `overlap` frames before the first frame the windows before it left to generate. unknown (F,). */
export function editWindows(unknown: ArrayLike<boolean | number>, maxFrames: number, overlap: number): [number, number][] {
  if (!(overlap >= 0 && overlap < maxFrames)) throw new Error(`overlap ${overlap} must be in [0, ${maxFrames})`);
  const F = unknown.length;
  const windows: [number, number][] = [];
  let done = 0;
  for (;;) {
    let u = done;
    while (u < F && !unknown[u]) u++;
    if (u >= F) return windows;
    const start = Math.max(0, u - overlap);
    const stop = Math.min(F, start + maxFrames);
    windows.push([start, stop]);
    done = stop;
  }
}

/** What an edit regenerates, in frames: frames [start, stop), a body part (body_parts.json) in every
 * frame, or `frames` more frames. (The page turns a chain segment's seconds into this: chain.ts segmentJob.) */
export type EditSpec =
  | { kind: 'between'; start: number; stop: number }
  | { kind: 'part'; part: string }
  | { kind: 'extend'; frames: number };

/** An edit, planned: the known values and mask (frames, J, 12) normalised, 1 = kept; `windows` as
 * editWindows gives them, and `runs`: the frames [start, stop) each window generates (a window shorter
 * than the shortest clip starts earlier, on kept frames). */
export interface EditPlan {
  x2d: Float64Array;
  mask: Uint8Array;
  frames: number;
  windows: [number, number][];
  runs: [number, number][];
}

/** The plan of an edit of x2d (frames, J, 12) normalised with knownMask (same layout, 1 = kept). */
export function editPlan(meta: LoadedMeta, x2d: Float64Array, knownMask: Uint8Array): EditPlan {
  const J = meta.joints;
  const per = J * CHANNELS_2D;
  const frames = x2d.length / per;
  if (!Number.isInteger(frames) || knownMask.length !== x2d.length) throw new Error(`x2d (${x2d.length}) and knownMask (${knownMask.length}) must both be (frames, ${J}, 12)`);
  if (knownMask.every((m) => m)) throw new Error('the edit keeps everything: nothing left to generate');
  if (knownMask.every((m) => !m)) throw new Error('the edit keeps nothing: generate a new motion instead');
  const fps = meta.meta.fps;
  const unknown = Array.from({ length: frames }, (_, f) => knownMask.subarray(f * per, (f + 1) * per).some((m) => !m));
  const windows = editWindows(unknown, meta.meta.model.max_frames, Math.round(LIMITS.edit_overlap_seconds.default * fps));
  const minFrames = Math.ceil(LIMITS.seconds.min * fps);
  const runs = windows.map(([s0, stop]): [number, number] => [Math.max(0, Math.min(s0, stop - minFrames)), stop]);
  return { x2d, mask: knownMask, frames, windows, runs };
}

/** The plan of `edit` on a motion (its normalised 2D layout (frames, J, 12)). */
export function planEdit(meta: LoadedMeta, edit: EditSpec, base: { x2d: Float64Array; frames: number }): EditPlan {
  const J = meta.joints;
  if (base.x2d.length !== base.frames * J * CHANNELS_2D) throw new Error(`the motion to edit has ${base.x2d.length} values, not ${base.frames} x ${J} x ${CHANNELS_2D}`);
  switch (edit.kind) {
    case 'between': return editPlan(meta, base.x2d, betweenMask(base.frames, edit.start, edit.stop, J));
    case 'part': return editPlan(meta, base.x2d, partMask(base.frames, edit.part, meta.meta.skeleton.joint_names));
    case 'extend': { const e = extended(base.x2d, base.frames, edit.frames, J); return editPlan(meta, e.x2d, e.mask); }
  }
}

export const windowSeed = (seed: number, k: number) => (seed + k) % (LIMITS.seed.max + 1);

/** (F, D) denormalised features -> the root's yaw (F,) and XZ (F, 2) as recover_from_ric integrates them. */
export function rootPath(features: ArrayLike<number>, F: number, D: number): { yaw: Float64Array; xz: Float64Array } {
  const yaw = new Float64Array(F);
  const xz = new Float64Array(2 * F);
  let half = 0;
  for (let f = 1; f < F; f++) {
    half += features[(f - 1) * D];
    yaw[f] = 2 * half;
    const c = Math.cos(yaw[f]);
    const s = Math.sin(yaw[f]);
    const vx = features[(f - 1) * D + 1];
    const vz = features[(f - 1) * D + 2];
    xz[2 * f] = xz[2 * f - 2] + (vx * c - vz * s);
    xz[2 * f + 1] = xz[2 * f - 1] + (vx * s + vz * c);
  }
  return { yaw, xz };
}

/** Maximal runs [a, b) of frames whose root is generated, each followed by a kept root at b. */
function runsBeforeKept(rootKnown: ArrayLike<boolean | number>): [number, number][] {
  const runs: [number, number][] = [];
  let a = -1;
  for (let f = 0; f < rootKnown.length; f++) {
    if (!rootKnown[f] && a < 0) a = f;
    else if (rootKnown[f] && a >= 0) { runs.push([a, f]); a = -1; }
  }
  return runs;
}

/** (n,) weights sin^2(pi (k + 0.5) / n), summing to 1. */
function bump(n: number): Float64Array {
  const w = Float64Array.from({ length: n }, (_, k) => Math.sin((Math.PI * (k + 0.5)) / n) ** 2);
  const sum = w.reduce((a, b) => a + b, 0);
  return w.map((v) => v / sum);
}

/** Generated root velocities corrected so that every kept range after generated frames starts where,
 * and facing as, it did in `source` (edit.py reanchor). (F, D) denormalised; frames with a kept root unchanged. */
export function reanchor(features: ArrayLike<number>, source: ArrayLike<number>, rootKnown: ArrayLike<boolean | number>, D: number): Float64Array {
  const F = rootKnown.length;
  const out = Float64Array.from(features);
  const sum0 = (x: ArrayLike<number>, b: number) => { let s = 0; for (let f = 0; f < b; f++) s += x[f * D]; return s; };
  const src = rootPath(source, F, D);
  for (const [a, b] of runsBeforeKept(rootKnown)) {
    const w = bump(b - a);
    const missHalf = sum0(source, b) - sum0(out, b);
    for (let k = 0; k < b - a; k++) out[(a + k) * D] += missHalf * w[k];
    const { yaw, xz } = rootPath(out, F, D);
    const mx = src.xz[2 * b] - xz[2 * b];
    const mz = src.xz[2 * b + 1] - xz[2 * b + 1];
    for (let k = 0; k < b - a; k++) {
      const c = Math.cos(yaw[a + k + 1]);
      const s = Math.sin(yaw[a + k + 1]);
      const dx = mx * w[k];
      const dz = mz * w[k];
      out[(a + k) * D + 1] += dx * c + dz * s;
      out[(a + k) * D + 2] += -dx * s + dz * c;
    }
  }
  return out;
}

/** How far the kept frames after generated ones land from their place in `source`: metres, degrees. */
export function keptOffset(features: ArrayLike<number>, source: ArrayLike<number>, rootKnown: ArrayLike<boolean | number>, D: number): { metres: number; degrees: number } {
  const F = rootKnown.length;
  const runs = runsBeforeKept(rootKnown);
  if (!runs.length) return { metres: 0, degrees: 0 };
  const p = rootPath(features, F, D);
  const q = rootPath(source, F, D);
  let metres = 0;
  let degrees = 0;
  for (let f = runs[0][1]; f < F; f++) {
    if (!rootKnown[f]) continue;
    metres = Math.max(metres, Math.hypot(p.xz[2 * f] - q.xz[2 * f], p.xz[2 * f + 1] - q.xz[2 * f + 1]));
    const d = p.yaw[f] - q.yaw[f];
    degrees = Math.max(degrees, (Math.abs(Math.atan2(Math.sin(d), Math.cos(d))) * 180) / Math.PI);
  }
  return { metres, degrees };
}

export interface EditResult {
  /** the edited motion, normalised 2D layout (frames, J, 12) */
  x2d: Float64Array;
  frames: number;
  windows: [number, number][];
  offsetBefore: { metres: number; degrees: number };
  offsetAfter: { metres: number; degrees: number };
  /** the last window's generation (its timings) */
  last: GenerateResult;
}

/**
 * Run an edit's plan (planEdit, editPlan) -> the edited motion, window by window (its runs, seeds
 * windowSeed), then reanchor. hooks.onStep sees each window's steps.
 */
export async function runEdit(
  meta: LoadedMeta, model: Model, req: Omit<GenerateRequest, 'frames' | 'known' | 'knownMask'>,
  plan: EditPlan, hooks: Parameters<typeof generate>[3] = {},
): Promise<EditResult> {
  const J = meta.joints;
  const per = J * CHANNELS_2D;
  const { x2d, mask: knownMask, frames } = plan;
  const out = x2d.map((v, i) => v * knownMask[i]);
  const done = Uint8Array.from(knownMask);
  let last: GenerateResult | undefined;
  for (const [k, [start, stop]] of plan.runs.entries()) {
    last = await generate(meta, model, {
      ...req, frames: stop - start, seed: windowSeed(req.seed, k),
      known: out.subarray(start * per, stop * per), knownMask: done.subarray(start * per, stop * per),
    }, hooks);
    out.set(last.x2d, start * per);
    done.fill(1, start * per, stop * per);
  }
  const { mean, std } = meta.meta.normalisation;
  const D = featureBlocks(J).dim;
  const rootKnown = Array.from({ length: frames }, (_, f) => knownMask[f * per] && knownMask[f * per + 1] && knownMask[f * per + 2]);
  const source = denormalise(featuresFrom2d(x2d, frames, J), mean, std);
  const features = denormalise(featuresFrom2d(out, frames, J), mean, std);
  const offsetBefore = keptOffset(features, source, rootKnown, D);
  const fixed = featuresTo2d(normalise(reanchor(features, source, rootKnown, D), mean, std), frames, J);
  for (let i = 0; i < out.length; i++) if (!knownMask[i]) out[i] = fixed[i];
  const offsetAfter = keptOffset(denormalise(featuresFrom2d(out, frames, J), mean, std), source, rootKnown, D);
  return { x2d: out, frames, windows: plan.windows, offsetBefore, offsetAfter, last: last! };
}
