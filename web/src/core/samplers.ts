/**
 * Samplers for an x0-predicting model (python/tricmotion/diffusion/sampling.py is the reference;
 * tests/golden/samplers.json ties the two): DDPM over the whole chain, DDIM and DPM-Solver++(2M) over
 * an evenly spaced timestep subsequence, classifier-free guidance on the x0 estimate.
 *
 * The state is float64; the model sees float32. Noise order: x_T is drawn by the caller; DDPM draws
 * once per step with t > 0; DDIM once per step when eta > 0 and t_prev >= 0; DPM-Solver++ never.
 * Inpainting (an edit: `known` and `knownMask`) draws first at every step, as sampling.py says:
 * eps (the whole shape), the known part of x_t := sqrt(ab[t]) known + sqrt(1 - ab[t]) eps; the known
 * part of the x0 estimate := known; after the last step the known part := known exactly.
 * tests/golden/inpainting.json ties the two.
 */
import type { Schedule } from './schedule';

export const SAMPLER_KINDS = ['ddpm', 'ddim', 'dpm'] as const;   // python bundle.SAMPLER_NAMES (bundle-spec.json)
export type SamplerKind = (typeof SAMPLER_KINDS)[number];

/** K timesteps from T-1 down to 0, evenly spaced, both ends included, rounded half up. */
export function timestepSubsequence(T: number, K: number): number[] {
  if (!Number.isInteger(T) || T < 1) throw new Error(`timestepSubsequence: T must be a positive integer, got ${T}`);
  if (!Number.isInteger(K) || K < 1 || K > T) throw new Error(`timestepSubsequence: steps must be an integer in [1, ${T}], got ${K}`);
  if (K === 1) return [T - 1];
  return Array.from({ length: K }, (_, i) => Math.floor((2 * (T - 1) * (K - 1 - i) + (K - 1)) / (2 * (K - 1))));
}

/** The timesteps a sampler visits: DDPM all T, the others `steps` of them. */
export function samplerTimesteps(kind: SamplerKind, T: number, steps: number): number[] {
  return kind === 'ddpm' ? timestepSubsequence(T, T) : timestepSubsequence(T, steps);
}

/** Classifier-free guidance on the x0 estimate: u + g (c - u). */
export function guidedX0(cond: ArrayLike<number>, uncond: ArrayLike<number>, g: number): Float64Array {
  const out = new Float64Array(cond.length);
  for (let i = 0; i < out.length; i++) out[i] = uncond[i] + g * (cond[i] - uncond[i]);
  return out;
}

/** a x + b y (+ c z), elementwise, float64. */
function combine(a: number, x: ArrayLike<number>, b: number, y: ArrayLike<number>, c = 0, z?: ArrayLike<number>): Float64Array {
  const out = new Float64Array(x.length);
  for (let i = 0; i < out.length; i++) out[i] = a * x[i] + b * y[i] + (z ? c * z[i] : 0);
  return out;
}

/** Ancestral DDPM step t -> t-1 with the posterior's "fixed small" variance; no noise at t = 0. */
export function ddpmStep(s: Schedule, x: ArrayLike<number>, x0: ArrayLike<number>, t: number, noise?: ArrayLike<number>): Float64Array {
  const c1 = s.posterior_mean_coef1[t];
  const c2 = s.posterior_mean_coef2[t];
  if (t === 0) return combine(c1, x0, c2, x);
  if (!noise) throw new Error(`ddpmStep: noise is required at t = ${t} > 0`);
  return combine(c1, x0, c2, x, Math.exp(0.5 * s.posterior_log_variance_clipped[t]), noise);
}

/** DDIM step t -> t_prev (t_prev = -1: the clean data), Song et al. 2021 eq. 12. */
export function ddimStep(s: Schedule, x: ArrayLike<number>, x0: ArrayLike<number>, t: number, tPrev: number, noise?: ArrayLike<number>, eta = 0): Float64Array {
  if (!(tPrev < t)) throw new Error(`ddimStep: t_prev must be < t, got t = ${t}, t_prev = ${tPrev}`);
  const ab = s.alpha_bar[t];
  const abPrev = tPrev < 0 ? 1 : s.alpha_bar[tPrev];
  const sigma = eta * Math.sqrt((1 - abPrev) / (1 - ab)) * Math.sqrt(1 - ab / abPrev);
  const cEps = Math.sqrt(Math.max(0, 1 - abPrev - sigma * sigma));
  const cX = cEps / Math.sqrt(1 - ab);
  const cX0 = Math.sqrt(abPrev) - cX * Math.sqrt(ab);
  if (sigma > 0) {
    if (!noise) throw new Error(`ddimStep: noise is required when eta > 0 (t = ${t}, t_prev = ${tPrev})`);
    return combine(cX0, x0, cX, x, sigma, noise);
  }
  return combine(cX0, x0, cX, x);
}

/**
 * DPM-Solver++(2M) step t -> t_prev for x0 prediction (Lu et al. 2022, Alg. 2): first order without
 * history, second order with the previous x0 estimate (made at tLast > t); the last step to the clean
 * data returns x0.
 */
export function dpmpp2mStep(s: Schedule, x: ArrayLike<number>, x0: ArrayLike<number>, t: number, tPrev: number, x0Last?: ArrayLike<number>, tLast?: number): Float64Array {
  if (!(tPrev < t)) throw new Error(`dpmpp2mStep: t_prev must be < t, got t = ${t}, t_prev = ${tPrev}`);
  if (tPrev < 0) return Float64Array.from(x0);
  const h = s.lambda[tPrev] - s.lambda[t];
  const cX = s.sqrt_one_minus_alpha_bar[tPrev] / s.sqrt_one_minus_alpha_bar[t];
  const cD = s.sqrt_alpha_bar[tPrev] * -Math.expm1(-h);
  if (!x0Last) return combine(cX, x, cD, x0);
  if (tLast === undefined || !(tLast > t)) throw new Error(`dpmpp2mStep: tLast must be > t = ${t} with x0Last, got ${tLast}`);
  const r = (s.lambda[t] - s.lambda[tLast]) / h;
  return combine(cX, x, cD * (1 + 0.5 / r), x0, -cD * (0.5 / r), x0Last);
}

/** A draw of q(x_t | x0) = sqrt(ab[t]) x0 + sqrt(1 - ab[t]) noise (the forward process). */
export function qSample(s: Schedule, x0: ArrayLike<number>, t: number, noise: ArrayLike<number>): Float64Array {
  return combine(s.sqrt_alpha_bar[t], x0, s.sqrt_one_minus_alpha_bar[t], noise);
}

/** Inpainting's replacement: mask * known + (1 - mask) * x, mask 0/1; x is changed in place and returned. */
export function replaceKnown(x: Float64Array, known: ArrayLike<number>, mask: ArrayLike<number>): Float64Array {
  for (let i = 0; i < x.length; i++) x[i] = mask[i] * known[i] + (1 - mask[i]) * x[i];
  return x;
}

/** What the model returns for one step: the guided x0 estimate and optionally the S-Fus weights. */
export interface ModelOutput<A = unknown> {
  x0: ArrayLike<number>;
  alpha?: A;
}

export interface StepInfo<A = unknown> {
  i: number;
  t: number;
  /** the state entering step i (masked) */
  x: Float64Array;
  /** the x0 estimate at step i (masked) */
  denoised: Float64Array;
  alpha?: A;
}

export interface SampleOptions<A = unknown> {
  kind: SamplerKind;
  schedule: Schedule;
  /** DDIM / DPM-Solver++ steps (DDPM ignores it and walks all T) */
  steps: number;
  /** DDIM's eta (0 = deterministic) */
  eta?: number;
  /** x_T, (B, F, ...) row-major; it is copied, not changed */
  x: ArrayLike<number>;
  /** (B, F) 1 = real frame; padded frames of x and x0 are held at 0. Omit for no padding. */
  frameMask?: ArrayLike<number>;
  /** B * F (the mask's size); needed with frameMask */
  framesTotal?: number;
  /** inpainting: the clean known values, x's layout and length (normalised 2D for motions) */
  known?: ArrayLike<number>;
  /** inpainting: 1 = known (kept), 0 = generated, x's length; padded frames are never known */
  knownMask?: ArrayLike<number>;
  /** the (guided) model at timestep t */
  model: (x: Float64Array, t: number) => Promise<ModelOutput<A>>;
  /** n standard normal values (the same generator that drew x_T) */
  noise?: (n: number) => ArrayLike<number>;
  onStep?: (info: StepInfo<A>) => void | Promise<void>;
  /** throws (e.g. a cancel) between steps */
  checkpoint?: () => void | Promise<void>;
}

function applyMask(x: Float64Array, mask: ArrayLike<number> | undefined, framesTotal: number): Float64Array {
  if (!mask) return x;
  const per = x.length / framesTotal;
  for (let f = 0; f < framesTotal; f++) if (!mask[f]) x.fill(0, f * per, (f + 1) * per);
  return x;
}

/** Run the chain from x_T to the clean sample. */
export async function sample<A = unknown>(o: SampleOptions<A>): Promise<Float64Array> {
  const T = o.schedule.T;
  const framesTotal = o.framesTotal ?? 0;
  if (o.frameMask && (!Number.isInteger(framesTotal) || framesTotal <= 0 || o.frameMask.length !== framesTotal || o.x.length % framesTotal !== 0))
    throw new Error(`sample: frameMask of length ${o.frameMask.length} does not fit x of length ${o.x.length} with ${framesTotal} frames`);
  const timesteps = samplerTimesteps(o.kind, T, o.steps);
  const eta = o.eta ?? 0;
  const noise = (name: string) => {
    if (!o.noise) throw new Error(`${name}: this sampler draws noise: pass noise(n)`);
    const n = o.noise(o.x.length);
    if (n.length !== o.x.length) throw new Error(`${name}: noise returned ${n.length} values, expected ${o.x.length}`);
    return n;
  };
  let x = applyMask(Float64Array.from(o.x), o.frameMask, framesTotal);
  const inpaint = knownOf(o, framesTotal);
  let x0Last: Float64Array | undefined;
  let tLast: number | undefined;
  for (let i = 0; i < timesteps.length; i++) {
    await o.checkpoint?.();
    const t = timesteps[i];
    const tPrev = i + 1 < timesteps.length ? timesteps[i + 1] : -1;
    if (inpaint) x = replaceKnown(x, qSample(o.schedule, inpaint.known, t, noise('inpainting')), inpaint.mask);
    const out = await o.model(x, t);
    if (out.x0.length !== x.length) throw new Error(`sample: the model returned ${out.x0.length} values for x of ${x.length}`);
    const denoised = applyMask(Float64Array.from(out.x0), o.frameMask, framesTotal);
    if (inpaint) replaceKnown(denoised, inpaint.known, inpaint.mask);
    await o.onStep?.({ i, t, x, denoised, alpha: out.alpha });
    let next: Float64Array;
    if (o.kind === 'ddpm') next = ddpmStep(o.schedule, x, denoised, t, t > 0 ? noise('ddpm') : undefined);
    else if (o.kind === 'ddim') next = ddimStep(o.schedule, x, denoised, t, tPrev, eta > 0 && tPrev >= 0 ? noise('ddim') : undefined, eta);
    else {
      next = dpmpp2mStep(o.schedule, x, denoised, t, tPrev, x0Last, tLast);
      x0Last = denoised;
      tLast = t;
    }
    x = applyMask(next, o.frameMask, framesTotal);
  }
  return inpaint ? replaceKnown(x, inpaint.known, inpaint.mask) : x;
}

/** The inpainting arguments as float64 (known, mask 0/1), zero in padded frames, or undefined. */
function knownOf<A>(o: SampleOptions<A>, framesTotal: number): { known: Float64Array; mask: Float64Array } | undefined {
  if (o.known === undefined && o.knownMask === undefined) return undefined;
  if (o.known === undefined || o.knownMask === undefined) throw new Error('sample: inpainting needs both known and knownMask');
  if (o.known.length !== o.x.length || o.knownMask.length !== o.x.length)
    throw new Error(`sample: known (${o.known.length}) and knownMask (${o.knownMask.length}) must have x's length ${o.x.length}`);
  const mask = applyMask(Float64Array.from(o.knownMask, (m) => (m ? 1 : 0)), o.frameMask, framesTotal);
  const known = Float64Array.from(o.known, (v, i) => v * mask[i]);
  return { known, mask };
}
