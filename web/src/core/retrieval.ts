/**
 * Retrieval-augmented sampling, as python/tricmotion/retrieval.py (the reference; read its docstring):
 * the prompt's sentence embedding finds the nearest training caption in the motion bank (bank.json +
 * bank.bin of the model bundle); one clip of that caption's action, chosen by the seed, pulls the
 * sampler's x0 estimate toward it: x0 + (w m) (r - x0), w per channel from the bank's two schedules (the
 * root's four channels and the pose's, stepWeights). An action with no clip
 * in the bank (one the model makes well from noise) gets no pull. tests/golden/retrieval.json ties
 * the two languages: the same prompt embedding and seed give the same clip, start and reference.
 */

export const BANK_FORMAT = 'tricmotion-motion-bank/1';
export const BANK_FILES = ['bank.json', 'bank.bin'] as const;
export const MAX_CANDIDATES = 8;
export const SIDE_PENALTY = 0.2;
const SIDES: Record<string, number> = { left: 1, counterclockwise: 1, anticlockwise: 1, right: 2, clockwise: 2 };
const SIDE_WORD = /\b(left|right|counterclockwise|anticlockwise|clockwise)\b/;

/** 0: no side named; 1: left (or counterclockwise) named first; 2: right (or clockwise). */
export function side(text: string): number {
  const m = SIDE_WORD.exec(text.toLowerCase());
  return m ? SIDES[m[1]] : 0;
}

export interface MotionBank {
  captions: string[];
  /** (N, C) float64, dequantised */
  captionEmb: Float64Array;
  dim: number;
  captionLabel: Int32Array;
  captionSide: Int32Array;
  labels: string[];
  /** the labels in words, for a user */
  names: string[];
  clipLabel: Int32Array;
  clipStart: Int32Array;
  clipLength: Int32Array;
  clipCaptions: Int32Array[];
  /** (stored frames, J, 12) float64, dequantised */
  motion: Float64Array;
  joints: number;
  stride: number;
  /** w[t] over the chain's timesteps: the pose's channels and the root's four (stepWeights) */
  weights: { pose: Float64Array; root: Float64Array };
  /** best caption similarity below which a prompt is far from everything the model was trained on */
  noveltyThreshold: number;
}

export interface Hit {
  similarity: number;
  caption: number;
  label: number;
  /** the chosen clip, or -1 when the action has none in the bank */
  clip: number;
  start: number;
  /** the actions of the best captions, best first, distinct (at most 3) */
  nearestLabels: number[];
}

interface ArraySpec { offset: number; dtype: string; shape: number[] }

const fail = (what: string): never => {
  throw new Error(`bank.json: ${what}`);
};

function view(bin: ArrayBuffer, spec: ArraySpec | undefined, name: string, dtype: 'int8' | 'float32'): Int8Array | Float32Array {
  if (!spec || !Array.isArray(spec.shape) || !Number.isInteger(spec.offset) || spec.dtype !== dtype) fail(`arrays.${name} must be ${dtype} with an offset and a shape`);
  const n = spec!.shape.reduce((a, b) => a * b, 1);
  const size = dtype === 'int8' ? 1 : 4;
  if (spec!.offset < 0 || spec!.offset % size !== 0 || spec!.offset + n * size > bin.byteLength)
    throw new Error(`bank.bin is ${bin.byteLength} bytes, too short for ${name} (ends at ${spec!.offset + n * size})`);
  return dtype === 'int8' ? new Int8Array(bin, spec!.offset, n) : new Float32Array(bin, spec!.offset, n);
}

const ints = (v: unknown, name: string): Int32Array => {
  if (!Array.isArray(v) || !v.every((x) => Number.isInteger(x))) fail(`${name} must be a list of integers`);
  return Int32Array.from(v as number[]);
};

/** bank.json (parsed) and bank.bin -> the bank, checked; a problem is an Error that names it. */
export function parseBank(doc: unknown, bin: ArrayBuffer): MotionBank {
  const d = doc as Record<string, unknown>;
  if (typeof d !== 'object' || d === null || d.format !== BANK_FORMAT) fail(`format must be "${BANK_FORMAT}"`);
  const arrays = d.arrays as Record<string, ArraySpec>;
  if (typeof arrays !== 'object' || arrays === null) fail('arrays is missing');
  const captions = d.captions as string[];
  if (!Array.isArray(captions) || !captions.every((c) => typeof c === 'string')) fail('captions must be a list of strings');
  const N = captions.length;
  const embSpec = arrays.caption_emb;
  const embQ = view(bin, embSpec, 'caption_emb', 'int8');
  const embScale = view(bin, arrays.caption_scale, 'caption_scale', 'float32');
  if (embSpec.shape.length !== 2 || embSpec.shape[0] !== N || embScale.length !== N) fail(`caption_emb must be (${N}, C) with ${N} scales`);
  const dim = embSpec.shape[1];
  const captionEmb = new Float64Array(N * dim);
  for (let i = 0; i < N; i++) for (let c = 0; c < dim; c++) captionEmb[i * dim + c] = embQ[i * dim + c] * embScale[i];
  const motSpec = arrays.motion;
  const motQ = view(bin, motSpec, 'motion', 'int8');
  if (motSpec.shape.length !== 3 || motSpec.shape[2] !== 12) fail('motion must be (frames, J, 12)');
  const joints = motSpec.shape[1];
  const per = joints * 12;
  const mid = view(bin, arrays.motion_mid, 'motion_mid', 'float32');
  const scale = view(bin, arrays.motion_scale, 'motion_scale', 'float32');
  if (mid.length !== per || scale.length !== per) fail(`motion_mid and motion_scale must have ${per} values`);
  const motion = new Float64Array(motQ.length);
  for (let i = 0; i < motQ.length; i++) motion[i] = motQ[i] * scale[i % per] + mid[i % per];
  const labels = d.labels as string[], names = d.names as string[];
  if (!Array.isArray(labels) || !Array.isArray(names) || labels.length !== names.length) fail('labels and names must be lists of one length');
  const captionLabel = ints(d.caption_label, 'caption_label');
  if (captionLabel.length !== N || captionLabel.some((l) => l < 0 || l >= labels.length)) fail('caption_label must give an action for every caption');
  const clips = d.clips as { label: number; start: number; length: number; captions: number[] }[];
  if (!Array.isArray(clips)) fail('clips must be a list');
  const stride = d.stride as number;
  if (!Number.isInteger(stride) || stride < 1) fail('stride must be an integer >= 1');
  const stored = motQ.length / per;
  clips.forEach((c, m) => {
    const ok = Number.isInteger(c?.label) && c.label >= 0 && c.label < labels.length && Number.isInteger(c.start) && c.start >= 0
      && Number.isInteger(c.length) && c.length >= 1 && c.start + Math.ceil(c.length / stride) <= stored
      && Array.isArray(c.captions) && c.captions.length > 0 && c.captions.every((k) => Number.isInteger(k) && k >= 0 && k < N);
    if (!ok) fail(`clips[${m}] does not fit the captions, labels or motion`);
  });
  const weights = d.weights as { pose: number[]; root: number[] };
  const unit = (v: unknown) => Array.isArray(v) && v.every((w) => typeof w === 'number' && w >= 0 && w <= 1);
  if (typeof weights !== 'object' || weights === null || !unit(weights.pose) || !unit(weights.root) || weights.pose.length !== weights.root.length)
    fail('weights must be two lists (pose, root) of numbers in [0, 1]');
  const noveltyThreshold = d.novelty_threshold as number;
  if (typeof noveltyThreshold !== 'number' || !Number.isFinite(noveltyThreshold)) fail('novelty_threshold must be a number');
  return {
    captions, captionEmb, dim, captionLabel, captionSide: Int32Array.from(captions, side), labels, names,
    clipLabel: Int32Array.from(clips, (c) => c.label), clipStart: Int32Array.from(clips, (c) => c.start),
    clipLength: Int32Array.from(clips, (c) => c.length), clipCaptions: clips.map((c) => Int32Array.from(c.captions)),
    motion, joints, stride, weights: { pose: Float64Array.from(weights.pose), root: Float64Array.from(weights.root) }, noveltyThreshold,
  };
}

/** The nearest caption to a unit sentence embedding of a prompt naming `promptSide`, its action and
 * the clip the seed picks; `frames`: the request's length (a longer clip is cut). */
export function retrieve(bank: MotionBank, sentence: ArrayLike<number>, promptSide: number, seed: number, frames?: number): Hit {
  const { dim } = bank;
  if (sentence.length !== dim) throw new Error(`sentence has ${sentence.length} values, the bank's captions ${dim}`);
  const N = bank.captions.length;
  const s = new Float64Array(N);
  for (let i = 0; i < N; i++) {
    let v = 0;
    for (let c = 0; c < dim; c++) v += bank.captionEmb[i * dim + c] * sentence[c];
    if (promptSide && bank.captionSide[i] !== 0 && bank.captionSide[i] !== promptSide) v -= SIDE_PENALTY;
    s[i] = Math.round(v * 1e9) / 1e9;   // to 1e-9, as Python: a dot product's last bits depend on its order

  }
  let best = 0;
  for (let i = 1; i < N; i++) if (s[i] > s[best]) best = i;
  const label = bank.captionLabel[best];
  const order = Array.from({ length: N }, (_, i) => i).sort((a, b) => s[b] - s[a] || a - b);
  const nearestLabels: number[] = [];
  for (const i of order) {
    if (!nearestLabels.includes(bank.captionLabel[i])) nearestLabels.push(bank.captionLabel[i]);
    if (nearestLabels.length === 3) break;
  }
  const mine: { m: number; score: number }[] = [];
  bank.clipLabel.forEach((l, m) => {
    if (l !== label) return;
    let score = -Infinity;
    for (const k of bank.clipCaptions[m]) score = Math.max(score, s[k]);
    mine.push({ m, score });
  });
  if (!mine.length) return { similarity: s[best], caption: best, label, clip: -1, start: 0, nearestLabels };
  const ranked = mine.sort((a, b) => b.score - a.score || a.m - b.m).slice(0, MAX_CANDIDATES);
  const n = ranked.length;
  const clip = ranked[seed % n].m;
  const length = bank.clipLength[clip];
  const start = frames === undefined || length <= frames ? 0 : Math.floor(seed / n) % (length - frames + 1);
  return { similarity: s[best], caption: best, label, clip, start, nearestLabels };
}

/** The chosen clip laid into a (T, J, 12) array from frame `at`, and its mask (1 where it holds). */
export function reference(bank: MotionBank, hit: Hit, frames: number, T: number, at = 0): { ref: Float64Array; mask: Float64Array } {
  const per = bank.joints * 12;
  const ref = new Float64Array(T * per), mask = new Float64Array(T * per);
  if (hit.clip < 0) return { ref, mask };
  const n = Math.max(0, Math.min(bank.clipLength[hit.clip] - hit.start, frames - at, T - at));
  const stored = Math.ceil(bank.clipLength[hit.clip] / bank.stride);
  const base = bank.clipStart[hit.clip];
  for (let i = 0; i < n; i++) {
    const f = hit.start + i;
    const k0 = Math.floor(f / bank.stride);
    const k1 = Math.min(k0 + 1, stored - 1);
    const a = (f % bank.stride) / bank.stride;
    const o = (at + i) * per, p0 = (base + k0) * per, p1 = (base + k1) * per;
    for (let c = 0; c < per; c++) ref[o + c] = (1 - a) * bank.motion[p0 + c] + a * bank.motion[p1 + c];
    mask.fill(1, o, o + per);
  }
  return { ref, mask };
}

/** Joint row 0's channels 0-3: angular velocity about Y, XZ velocity, height (where the body goes). */
export const ROOT_CHANNELS = 4;

/** (J * 12) the pull at timestep t: the pose's weight everywhere, the root's on row 0's ROOT_CHANNELS. */
export function stepWeights(bank: MotionBank, t: number): Float64Array {
  const w = new Float64Array(bank.joints * 12).fill(bank.weights.pose[t]);
  w.fill(bank.weights.root[t], 0, ROOT_CHANNELS);
  return w;
}

/** The step math on a copy: x0 + (w m) (r - x0), w per channel (J * 12, repeated over the frames). */
export function retrievalX0(x0: ArrayLike<number>, ref: ArrayLike<number>, mask: ArrayLike<number>, w: ArrayLike<number>): Float64Array {
  const out = Float64Array.from(x0);
  const per = w.length;
  for (let i = 0; i < out.length; i++) out[i] = out[i] + (w[i % per] * mask[i]) * (ref[i] - out[i]);
  return out;
}

/** What the page tells a user about a prompt: is it near what the model knows, and which actions are nearest. */
export interface RetrievalInfo {
  similarity: number;
  known: boolean;
  /** the nearest actions in words */
  nearest: string[];
  /** the action whose clip guided the sample, or undefined when none did */
  guidedBy?: string;
}

export function retrievalInfo(bank: MotionBank, hit: Hit): RetrievalInfo {
  return {
    similarity: hit.similarity, known: hit.similarity >= bank.noveltyThreshold,
    nearest: hit.nearestLabels.map((l) => bank.names[l]), guidedBy: hit.clip >= 0 ? bank.names[hit.label] : undefined,
  };
}
