/**
 * Text -> motion, independent of the runtime: the worker plugs in onnxruntime-web sessions, the tests
 * a stand-in model (and onnxruntime-node for parity).
 *
 * Classifier-free guidance runs as one batch of 2: row 0 the prompt, row 1 the null text; a
 * guidance-distilled model (meta.guidanceInput) runs the prompt row alone with the scale as an input.
 * The initial noise x_T (1, T, J, 12) and every later noise come from GaussianRNG(seed), so a seed
 * and a setting reproduce a result.
 */
import { paddedFrames, type LoadedMeta } from './meta';
import { CHANNELS_2D, shownJoints } from './motion';
import { reference, retrievalInfo, retrievalX0, retrieve, stepWeights, type MotionBank, type RetrievalInfo } from './retrieval';
import { GaussianRNG } from './rng';
import { guidedX0, sample, samplerTimesteps, type SamplerKind } from './samplers';
import { motionAlpha, type StepAlpha } from './sfus';
import { nullText, sentenceEmbedding } from './text';

/** One denoiser call: B = 2 rows (prompt, null text), or B = 1 with `guidance` for a distilled model. */
export interface DenoiserBatch {
  B: number;
  /** padded frames */
  T: number;
  /** tokens */
  L: number;
  x_t: Float32Array;        // (B, T, J, 12)
  t: number[];              // (B,)
  words: Float32Array;      // (B, L, C)
  word_mask: Uint8Array;    // (B, L) 1 = real token
  sentence: Float32Array;   // (B, C)
  frame_mask: Uint8Array;   // (B, T) 1 = real frame
  guidance?: number[];      // (B,) the scale, only for a guidance-distilled model
}

export interface DenoiserOutput {
  x0: Float32Array;         // (B, T, J, 12)
  alpha: Float32Array;      // (B, K, R, J, 3)
  alphaDims: number[];
}

export interface Model {
  /** token ids -> token states (L, C) */
  encodeText(ids: number[]): Promise<Float32Array>;
  denoise(batch: DenoiserBatch): Promise<DenoiserOutput>;
}

export interface GenerateRequest {
  ids: number[];
  /** the clip's length in frames, 1..max_frames (the page turns its seconds into frames: meta.ts secondsToFrames) */
  frames: number;
  sampler: SamplerKind;
  steps: number;
  guidance: number;
  seed: number;
  /** an edit (core/edit.ts): clean known values and 1 = kept, each (frames, J, 12) normalised 2D */
  known?: ArrayLike<number>;
  knownMask?: ArrayLike<number>;
  /** feet that stand do not slide (core/motion.ts plantFeet); default true */
  plantFeet?: boolean;
  /** retrieval guidance (core/retrieval.ts): the bundle's motion bank and side(prompt) */
  retrieval?: { bank: MotionBank; side: number };
}

export interface GenerateStep {
  /** step index, 0-based, and how many there are */
  i: number;
  total: number;
  t: number;
  /** the current (guided) x0 estimate: normalised 2D layout of the real frames (frames, J, 12), and as joints (frames, J, 3) */
  x0: Float64Array;
  joints: Float32Array;
  alpha: StepAlpha;
}

export interface GenerateResult {
  joints: Float32Array;     // (frames, J, 3)
  frames: number;
  /** the clean sample, normalised 2D layout (frames, J, 12) */
  x2d: Float64Array;
  timings: { textMs: number; stepMs: number[] };
  /** what retrieval found, when the request had a bank */
  retrieval?: RetrievalInfo;
}

const now = () => (typeof performance !== 'undefined' ? performance.now() : Date.now());

export async function generate(
  meta: LoadedMeta,
  model: Model,
  req: GenerateRequest,
  hooks: { onStep?: (s: GenerateStep) => void | Promise<void>; checkpoint?: () => void | Promise<void> } = {},
): Promise<GenerateResult> {
  const J = meta.joints;
  const C = meta.meta.text.dim;
  const { mean, std } = meta.meta.normalisation;
  const frames = req.frames;
  if (!(Number.isInteger(frames) && frames >= 1 && frames <= meta.meta.model.max_frames))
    throw new Error(`a clip of ${frames} frames: the model makes 1-${meta.meta.model.max_frames} frames at a time`);
  const T = paddedFrames(meta, frames);
  // the joints shown and exported stand on the bundle's skeleton when it gives rest offsets (fitBones),
  // with planted feet unless the request says not
  const skeleton = { parents: meta.skeleton.parents, offsets: meta.meta.skeleton.offsets };
  const shown = (x2d: ArrayLike<number>) => shownJoints(x2d, frames, J, mean, std, skeleton, req.plantFeet ?? true);
  const perFrame = J * CHANNELS_2D;

  const t0 = now();
  const L = req.ids.length;
  const words = await model.encodeText(req.ids);
  if (words.length !== L * C) throw new Error(`the text encoder returned ${words.length} values for ${L} tokens x ${C}`);
  const textMs = now() - t0;
  const sentence = sentenceEmbedding(words, L, C);
  const frameMask1 = new Uint8Array(T).fill(1, 0, frames);
  const prompt = { T, L, words, sentence, frameMask: frameMask1, guidance: req.guidance };
  let stepModel = meta.guidanceInput ? distilled(model, prompt) : guided(model, prompt);
  let found: RetrievalInfo | undefined;
  if (req.retrieval) {
    // the reference starts at the first generated frame (an edit's), as python/tricmotion/pipeline.py
    const at = req.knownMask ? firstOpenFrame(req.knownMask, frames, perFrame) : 0;
    const { bank } = req.retrieval;
    const hit = retrieve(bank, sentence, req.retrieval.side, req.seed, frames - at);
    found = retrievalInfo(bank, hit);
    if (hit.clip >= 0) stepModel = pulled(stepModel, reference(bank, hit, frames, T, at), bank);
  }

  const rng = new GaussianRNG(req.seed);
  const xT = rng.normal(T * perFrame);
  const padded = (a: ArrayLike<number> | undefined, name: string) => {
    if (a === undefined) return undefined;
    if (a.length !== frames * perFrame) throw new Error(`${name} has ${a.length} values; the clip needs ${frames} x ${J} x ${CHANNELS_2D}`);
    const out = new Float64Array(T * perFrame);
    out.set(a);
    return out;
  };
  const total = samplerTimesteps(req.sampler, meta.schedule.T, req.steps).length;
  const stepMs: number[] = [];
  let last = now();

  const x = await sample<StepAlpha>({
    kind: req.sampler,
    schedule: meta.schedule,
    steps: req.steps,
    x: xT,
    frameMask: frameMask1,
    framesTotal: T,
    noise: (n) => rng.normal(n),
    known: padded(req.known, 'known'),
    knownMask: padded(req.knownMask, 'knownMask'),
    checkpoint: hooks.checkpoint,
    model: stepModel,
    onStep: async (info) => {
      const tNow = now();
      stepMs.push(tNow - last);
      last = tNow;
      if (hooks.onStep) {
        const x0 = info.denoised.slice(0, frames * perFrame);
        const joints = shown(x0);
        await hooks.onStep({ i: info.i, total, t: info.t, x0, joints, alpha: info.alpha! });
      }
    },
  });
  const x2d = x.slice(0, frames * perFrame);
  const joints = shown(x2d);
  return { joints, frames, x2d, timings: { textMs, stepMs }, retrieval: found };
}

/** The first frame with a value to generate (an edit's known mask, 1 = kept). */
function firstOpenFrame(knownMask: ArrayLike<number>, frames: number, perFrame: number): number {
  for (let f = 0; f < frames; f++) for (let c = 0; c < perFrame; c++) if (!knownMask[f * perFrame + c]) return f;
  return 0;
}

/** The step model with its x0 pulled toward the retrieved clip by the bank's weights at t (core/retrieval.ts). */
function pulled(step: StepModel, r: { ref: Float64Array; mask: Float64Array }, bank: MotionBank): StepModel {
  return async (xt, t) => {
    const out = await step(xt, t);
    return bank.weights.pose[t] === 0 && bank.weights.root[t] === 0 ? out : { ...out, x0: retrievalX0(out.x0, r.ref, r.mask, stepWeights(bank, t)) };
  };
}

/** The prompt's inputs to one sampling run (T padded frames, L tokens, C = words.length / L). */
interface Prompt { T: number; L: number; words: Float32Array; sentence: Float32Array; frameMask: Uint8Array; guidance: number }
type StepModel = (xt: Float64Array, t: number) => Promise<{ x0: Float64Array; alpha: StepAlpha }>;

/** Classifier-free guidance: one call on [prompt, null text], x0 = u + g (c - u). */
function guided(model: Model, p: Prompt): StepModel {
  const { T, L } = p;
  const C = p.words.length / L;
  const nul = nullText(L, C);
  const words = new Float32Array(2 * L * C);
  words.set(p.words, 0);
  words.set(nul.words, L * C);
  const wordMask = new Uint8Array(2 * L);
  wordMask.fill(1, 0, L);
  wordMask.set(nul.mask, L);
  const sentence = new Float32Array(2 * C);
  sentence.set(p.sentence, 0);
  sentence.set(nul.sentence, C);
  const frameMask = new Uint8Array(2 * T);
  frameMask.set(p.frameMask, 0);
  frameMask.set(p.frameMask, T);
  return async (xt, t) => {
    const n = xt.length;
    const x2 = new Float32Array(2 * n);
    x2.set(xt, 0);
    x2.set(xt, n);
    const out = await model.denoise({ B: 2, T, L, x_t: x2, t: [t, t], words, word_mask: wordMask, sentence, frame_mask: frameMask });
    if (out.x0.length !== 2 * n) throw new Error(`the denoiser returned ${out.x0.length} values of x0, expected ${2 * n}`);
    return { x0: guidedX0(out.x0.subarray(0, n), out.x0.subarray(n), p.guidance), alpha: motionAlpha(out.alpha, out.alphaDims, 0) };
  };
}

/** A guidance-distilled model: one call on the prompt row with the scale as an input; its x0 is the guided one. */
function distilled(model: Model, p: Prompt): StepModel {
  const { T, L } = p;
  const wordMask = new Uint8Array(L).fill(1);
  return async (xt, t) => {
    const n = xt.length;
    const out = await model.denoise({ B: 1, T, L, x_t: Float32Array.from(xt), t: [t], words: p.words, word_mask: wordMask, sentence: p.sentence,
      frame_mask: p.frameMask, guidance: [p.guidance] });
    if (out.x0.length !== n) throw new Error(`the denoiser returned ${out.x0.length} values of x0, expected ${n}`);
    return { x0: Float64Array.from(out.x0), alpha: motionAlpha(out.alpha, out.alphaDims, 0) };
  };
}
