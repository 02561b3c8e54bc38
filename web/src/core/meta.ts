/**
 * public/models/meta.json: what the page expects from `tricmotion export` (the contract).
 *
 * Files next to it (fixed names): denoiser.onnx, text_encoder.onnx, tokenizer.json,
 * tokenizer_config.json. Numbers are plain JSON; arrays are flat lists.
 *
 * denoiser.onnx (the inference path of TriCMotion, opset 17, dynamic B and T):
 *   inputs   x_t        float32 (B, T, J, 12)  noisy motion, normalised 2D layout (zero at padded frames)
 *            t          int64   (B,)           timestep index 0..T_diff-1 (T_diff = diffusion.steps)
 *            words      float32 (B, L, C)      token states of the prompt (C = text.dim)
 *            word_mask  bool    (B, L)         true = real token (at least one per row)
 *            sentence   float32 (B, C)         sentence embedding
 *            frame_mask bool    (B, T)         true = real frame
 *   outputs  x0         float32 (B, T, J, 12)  clean-motion estimate (zero at padded frames)
 *            alpha      float32 (B, K, R, J, 3) S-Fus weights of the K blocks; rows R = N + 2:
 *                                              [time token, sentence token, N motion tokens],
 *                                              N = T / s; last axis = model.domains (temp, spa, freq)
 *   The page runs B = 2: row 0 conditional, row 1 the null text (see `text`), and guides
 *   x0 = u + g (c - u). T is a multiple of 2 s (pad with frame_mask false).
 *   A guidance-distilled model (onnx.denoiser.inputs names `guidance`) has one more input,
 *            guidance   float32 (B,)           the guidance scale g
 *   and gives the guided x0 itself: the page runs B = 1, the prompt row alone.
 *
 * text_encoder.onnx (MiniLM, "w8": int8 weights + DequantizeLinear, fp32 compute):
 *   inputs   input_ids      int64 (1, L)   from tokenizer.json, truncated to text.max_tokens
 *            attention_mask int64 (1, L)   all ones (one prompt, no padding)
 *            token_type_ids int64 (1, L)   zeros; only if onnx.text_encoder.inputs names it
 *   outputs  words          float32 (1, L, C)  last hidden states ([CLS] and [SEP] included)
 *   The page computes the sentence embedding itself (mean over L, L2-normalised; core/text.ts).
 *
 * Names of the graph inputs/outputs are given in `onnx` (role -> name in the graph).
 */
import { parseSkeleton, type Skeleton } from './clip';
import { featureBlocks } from './motion';
import { BANK_FILES } from './retrieval';
import { cosineSchedule, type Schedule } from './schedule';
import { SAMPLER_KINDS, type SamplerKind } from './samplers';
import { LIMITS } from './settings';

// The bundle's names, as python/tricmotion/bundle.py defines them (tests/web/meta.test.ts checks
// these against tests/golden/bundle-spec.json, written from that module).
export const META_FORMAT = 'tricmotion-web-model/1';
export const MODEL_FILES = ['meta.json', 'denoiser.onnx', 'text_encoder.onnx', 'tokenizer.json', 'tokenizer_config.json'] as const;
/** the files meta.json's `files` section must give the sha256 and size of (all but meta.json) */
export const HASHED_FILES = MODEL_FILES.slice(1);
export const NULL_TEXT = 'zeros-first-token';
/** roles of the denoiser's inputs and outputs, and of the text encoder's inputs (graph names in meta.onnx) */
export const DENOISER_INPUTS = ['x_t', 't', 'words', 'word_mask', 'sentence', 'frame_mask'] as const;
export const DENOISER_OUTPUTS = ['x0', 'alpha'] as const;
/** the extra input role of a guidance-distilled denoiser */
export const GUIDANCE_INPUT = 'guidance';
export const TEXT_INPUTS = ['input_ids', 'attention_mask'] as const;

export interface ModelMeta {
  /** "tricmotion-web-model/1" */
  format: string;
  model: {
    /** config name, e.g. "demo" or "base" */
    name: string;
    /** token width, number of TriC blocks (K above), temporal patch s */
    D: number;
    blocks: number;
    s: number;
    /** longest clip in frames (196 = 9.8 s at 20 fps) */
    max_frames: number;
    /** order of alpha's last axis, e.g. ["temp", "spa", "freq"] */
    domains: string[];
  };
  /** frames per second of the motion (20) */
  fps: number;
  /** t2m skeleton: joint_names (J), parents (J, -1 for the root); offsets (J, 3) optional, metres */
  skeleton: { joint_names: string[]; parents: number[]; offsets?: number[][] };
  diffusion: {
    /** chain length T_diff (50) */
    steps: number;
    /** "cosine" */
    schedule: string;
    /** "x0" */
    prediction: string;
    /** default guidance scale (4) */
    guidance: number;
    /** a guidance-distilled student's top scale (it learned w in [0, guidance_max]); absent: limits.json's max */
    guidance_max?: number;
    /** the sampler and steps the model was made for (a few-step student: "ddim", 4; docs/fewstep.md):
     * the page's defaults for it; absent: limits.json's (DPM-Solver++, 10 steps) */
    sampler?: SamplerKind;
    sampler_steps?: number;
    /** alpha_bar[t], t = 0..steps-1: checked against the page's own cosine schedule */
    alpha_bar: number[];
  };
  /** Mean/Std of the 263-dim features (normalise in 263-space, then split to the 2D layout) */
  normalisation: { mean: number[]; std: number[] };
  text: {
    /** token limit, [CLS] and [SEP] included (77) */
    max_tokens: number;
    /** token feature width C (384) */
    dim: number;
    /** the null text for guidance: "zeros-first-token" = zero words and sentence, word_mask true at slot 0 only */
    null: string;
  };
  onnx: {
    denoiser: {
      inputs: { x_t: string; t: string; words: string; word_mask: string; sentence: string; frame_mask: string; guidance?: string };
      outputs: { x0: string; alpha: string };
    };
    text_encoder: {
      inputs: { input_ids: string; attention_mask: string; token_type_ids?: string };
      outputs: { words: string };
    };
  };
  /** sha256 and size of each other file of the bundle, checked before use (core/integrity.ts) */
  files?: Record<string, { sha256: string; bytes: number }>;
  /** prompts the shipped training data can do (shown as chips) */
  examples?: string[];
  /** where the model came from: checkpoint, data version, training steps, licences, date */
  provenance: { checkpoint: string; data_version: string; train_steps: number; licences: string[]; created?: string; [k: string]: unknown };
  /** the motion bank of retrieval-augmented sampling (core/retrieval.ts), when the bundle has one */
  retrieval?: { files: string[]; about?: string };
}

/** A checked meta.json plus what the page derives from it. */
export interface LoadedMeta {
  meta: ModelMeta;
  skeleton: Skeleton;
  schedule: Schedule;
  joints: number;
  /** T (frames) must be a multiple of this: 2 s */
  frameMultiple: number;
  /** a guidance-distilled denoiser: the scale is an input, one batch row per step */
  guidanceInput: boolean;
}

class MetaError extends Error {
  constructor(path: string, what: string) {
    super(`meta.json: ${path} ${what}`);
    this.name = 'MetaError';
  }
}

function obj(v: unknown, path: string): Record<string, unknown> {
  if (typeof v !== 'object' || v === null || Array.isArray(v)) throw new MetaError(path, 'must be an object');
  return v as Record<string, unknown>;
}

function int(v: unknown, path: string, min = 1, max = Infinity): number {
  if (typeof v !== 'number' || !Number.isInteger(v) || v < min || v > max)
    throw new MetaError(path, `must be ${max === Infinity ? `an integer >= ${min}` : `an integer in ${min}..${max}`}, got ${JSON.stringify(v)}`);
  return v;
}

/** The ranges meta.json's sizes keep to (python bundle.py: MIN_FPS, MAX_FPS, MAX_FRAMES, MAX_PATCH,
 * MAX_CHAIN, MAX_TOKENS), so that an absurd value is refused, not turned into a range like 2..0 s. */
const MIN_FPS = 1, MAX_FPS = 1000, MAX_FRAMES = 10_000, MAX_PATCH = 64, MAX_CHAIN = 10_000, MAX_TOKENS = 512;

function str(v: unknown, path: string): string {
  if (typeof v !== 'string' || v === '') throw new MetaError(path, `must be a non-empty string, got ${JSON.stringify(v)}`);
  return v;
}

function numbers(v: unknown, path: string, length: number, positive = false): number[] {
  if (!Array.isArray(v) || v.length !== length) throw new MetaError(path, `must be a list of ${length} numbers, got ${Array.isArray(v) ? v.length : typeof v}`);
  v.forEach((x, i) => {
    if (typeof x !== 'number' || !Number.isFinite(x) || (positive && !(x > 0))) throw new MetaError(`${path}[${i}]`, `must be a finite${positive ? ' positive' : ''} number, got ${JSON.stringify(x)}`);
  });
  return v as number[];
}

function names<K extends string>(v: unknown, path: string, required: readonly K[], optional: readonly K[] = []): Record<K, string> {
  const o = obj(v, path);
  for (const k of required) str(o[k], `${path}.${k}`);
  for (const k of optional) if (o[k] !== undefined) str(o[k], `${path}.${k}`);
  return o as Record<K, string>;
}

/** Check a parsed meta.json; every problem names its field. */
export function parseMeta(raw: unknown): LoadedMeta {
  const m = obj(raw, '(top level)');
  if (m.format !== META_FORMAT) throw new MetaError('format', `must be "${META_FORMAT}", got ${JSON.stringify(m.format)}`);
  const model = obj(m.model, 'model');
  str(model.name, 'model.name');
  int(model.D, 'model.D');
  int(model.blocks, 'model.blocks');
  const s = int(model.s, 'model.s', 1, MAX_PATCH);
  const maxFrames = int(model.max_frames, 'model.max_frames', 1, MAX_FRAMES);
  if (!Array.isArray(model.domains) || model.domains.length !== 3 || !model.domains.every((d) => typeof d === 'string'))
    throw new MetaError('model.domains', 'must list the 3 domains in the order of alpha\'s last axis');
  const fps = m.fps;
  if (typeof fps !== 'number' || !(fps >= MIN_FPS && fps <= MAX_FPS))
    throw new MetaError('fps', `must be a number of frames per second in ${MIN_FPS}..${MAX_FPS}, got ${JSON.stringify(fps)}`);
  if (maxFrames / fps < LIMITS.seconds.min)
    throw new MetaError('model.max_frames', `(${maxFrames}) at fps ${fps} is ${maxFrames / fps} s: a model must make clips of at least ${LIMITS.seconds.min} s`);
  let skeleton: Skeleton;
  try {
    skeleton = parseSkeleton({ ...(m.skeleton as object), offsets: undefined });   // offsets: checked below
  } catch (e) {
    throw new MetaError('skeleton', `is invalid: ${(e as Error).message}`);
  }
  const J = skeleton.parents.length;
  const offsets = (m.skeleton as { offsets?: unknown }).offsets;
  if (offsets !== undefined) {
    const ok = Array.isArray(offsets) && offsets.length === J && offsets.every((r, j) =>
      Array.isArray(r) && r.length === 3 && r.every((v) => typeof v === 'number' && Number.isFinite(v)) && (j === 0 || Math.hypot(...(r as number[])) > 0));
    if (!ok) throw new MetaError('skeleton.offsets', `must be ${J} rows of 3 finite numbers, every bone longer than 0`);
  }
  const d = obj(m.diffusion, 'diffusion');
  const steps = int(d.steps, 'diffusion.steps', 2, MAX_CHAIN);
  if (d.schedule !== 'cosine') throw new MetaError('diffusion.schedule', `must be "cosine" (the only schedule the page has), got ${JSON.stringify(d.schedule)}`);
  if (d.prediction !== 'x0') throw new MetaError('diffusion.prediction', `must be "x0", got ${JSON.stringify(d.prediction)}`);
  if (typeof d.guidance !== 'number' || !(d.guidance >= 0 && d.guidance <= LIMITS.guidance.max))
    throw new MetaError('diffusion.guidance', `must be a number in 0..${LIMITS.guidance.max}, got ${JSON.stringify(d.guidance)}`);
  if (d.guidance_max !== undefined) {
    const top = d.guidance_max;
    if (typeof top !== 'number' || !Number.isFinite(top) || top <= LIMITS.guidance.min || top > LIMITS.guidance.max)
      throw new MetaError('diffusion.guidance_max', `must be a number in (${LIMITS.guidance.min}, ${LIMITS.guidance.max}], got ${JSON.stringify(top)}`);
    if (d.guidance > top) throw new MetaError('diffusion.guidance', `(${d.guidance}) must not pass diffusion.guidance_max (${top})`);
  }
  if (d.sampler !== undefined || d.sampler_steps !== undefined) {   // python bundle.read_meta says the same
    if (!(SAMPLER_KINDS as readonly unknown[]).includes(d.sampler)) throw new MetaError('diffusion.sampler', `must be ${SAMPLER_KINDS.join(' or ')}, got ${JSON.stringify(d.sampler)}`);
    const n = d.sampler_steps;
    if (typeof n !== 'number' || !Number.isInteger(n) || n < 1 || n > steps) throw new MetaError('diffusion.sampler_steps', `must be an integer in 1..${steps}, got ${JSON.stringify(n)}`);
  }
  const alphaBar = numbers(d.alpha_bar, 'diffusion.alpha_bar', steps, true);
  const schedule = cosineSchedule(steps);
  alphaBar.forEach((a, t) => {
    if (Math.abs(a - schedule.alpha_bar[t]) > 1e-9 * Math.max(1, a))
      throw new MetaError(`diffusion.alpha_bar[${t}]`, `= ${a} differs from the cosine schedule's ${schedule.alpha_bar[t]}`);
  });
  const { dim } = featureBlocks(J);
  const norm = obj(m.normalisation, 'normalisation');
  numbers(norm.mean, 'normalisation.mean', dim);
  numbers(norm.std, 'normalisation.std', dim, true);
  const text = obj(m.text, 'text');
  int(text.max_tokens, 'text.max_tokens', 2, MAX_TOKENS);
  int(text.dim, 'text.dim');
  if (text.null !== NULL_TEXT) throw new MetaError('text.null', `must be "${NULL_TEXT}", got ${JSON.stringify(text.null)}`);
  const onnx = obj(m.onnx, 'onnx');
  const den = obj(onnx.denoiser, 'onnx.denoiser');
  names(den.inputs, 'onnx.denoiser.inputs', DENOISER_INPUTS, [GUIDANCE_INPUT] as const);
  names(den.outputs, 'onnx.denoiser.outputs', DENOISER_OUTPUTS);
  const te = obj(onnx.text_encoder, 'onnx.text_encoder');
  names(te.inputs, 'onnx.text_encoder.inputs', TEXT_INPUTS, ['token_type_ids'] as const);
  names(te.outputs, 'onnx.text_encoder.outputs', ['words'] as const);
  if (m.files !== undefined) {
    const files = obj(m.files, 'files');
    for (const [name, d] of Object.entries(files)) {
      const e = obj(d, `files.${name}`);
      if (typeof e.sha256 !== 'string' || !/^[0-9a-f]{64}$/.test(e.sha256)) throw new MetaError(`files.${name}.sha256`, 'must be 64 hex digits');
      int(e.bytes, `files.${name}.bytes`, 0);
    }
    const missing = HASHED_FILES.filter((name) => files[name] === undefined);
    if (missing.length)
      throw new MetaError('files', `lacks ${missing.join(', ')}: it must give the sha256 and size of every model file (${HASHED_FILES.join(', ')}), so that none is used unchecked (re-run tricmotion export)`);
  }
  if (m.examples !== undefined && (!Array.isArray(m.examples) || !m.examples.every((e) => typeof e === 'string')))
    throw new MetaError('examples', 'must be a list of strings');
  const prov = obj(m.provenance, 'provenance');
  str(prov.checkpoint, 'provenance.checkpoint');
  str(prov.data_version, 'provenance.data_version');
  int(prov.train_steps, 'provenance.train_steps', 0);
  if (!Array.isArray(prov.licences) || !prov.licences.every((l) => typeof l === 'string')) throw new MetaError('provenance.licences', 'must be a list of strings');
  if (m.retrieval !== undefined) {
    const r = obj(m.retrieval, 'retrieval');
    if (!Array.isArray(r.files) || r.files.join() !== BANK_FILES.join()) throw new MetaError('retrieval.files', `must be ${JSON.stringify(BANK_FILES)}`);
    const missing = BANK_FILES.filter((n) => m.files !== undefined && (m.files as Record<string, unknown>)[n] === undefined);
    if (missing.length) throw new MetaError('files', `lacks ${missing.join(', ')}: the motion bank must be checked like every model file (re-run tricmotion export)`);
  }
  const guidanceInput = (den.inputs as Record<string, unknown>)[GUIDANCE_INPUT] !== undefined;
  return { meta: m as unknown as ModelMeta, skeleton, schedule, joints: J, frameMultiple: 2 * s, guidanceInput };
}

/** The page's line about the model, all from meta.json: its name and size, how it was trained
 * (provenance.train_steps and .config; a guidance-distilled student's .teacher, the model it learned
 * from), its data and licences. */
export function modelLine(meta: ModelMeta): string {
  const p = meta.provenance;
  const steps = p.train_steps.toLocaleString('en-US');
  const config = typeof p.config === 'string' ? ` (config “${p.config}”)` : '';
  const how = typeof p.teacher === 'string' ? `a student distilled in ${steps} steps${config} from the teacher ${p.teacher}` : `${steps} training steps${config}`;
  return `Model “${meta.model.name}” · ${meta.model.blocks} blocks · s = ${meta.model.s} · ${how} · data ${p.data_version} · ${p.licences.join('; ')}`;
}

/** The padded length the denoiser runs on for a clip of `frames` (a multiple of frameMultiple). Inside
 * core a clip's length is frames; seconds are the controls' and the links' unit (secondsToFrames). */
export function paddedFrames(meta: LoadedMeta, frames: number): number {
  const k = meta.frameMultiple;
  return Math.ceil(frames / k) * k;
}

/** Seconds (a control's or a link's) -> frames at the model's fps: the one place the page turns
 * seconds into frames (ui/app.ts, core/chain.ts segmentJob). */
export function secondsToFrames(seconds: number, fps: number): number {
  return Math.round(seconds * fps);
}
