/**
 * S-Fus weights for the view: alpha per denoising step and block, reduced to heatmap cells, joint
 * colours and per-frame curves. alpha[..., d] over the 3 domains (temporal, spatial, frequency)
 * sums to 1 for every token.
 */

export const DOMAIN_LABELS = ['temporal', 'spatial', 'frequency'] as const;
/** display colours of the 3 domains, linear RGB in [0, 1] (the page's legend uses the same) */
export const DOMAIN_COLOURS: readonly [number, number, number][] = [[1, 0.33, 0.33], [0.3, 0.85, 0.5], [0.36, 0.6, 1]];

/** One step's weights of the conditional sample, motion tokens only: (blocks, N, J, 3). */
export interface StepAlpha {
  data: Float32Array;
  blocks: number;
  tokens: number;
  joints: number;
}

/**
 * The conditional half's motion rows of the denoiser's alpha output (B, K, R, J, 3), R = N + 2 with
 * the time and sentence tokens first.
 */
export function motionAlpha(alpha: ArrayLike<number>, dims: readonly number[], batch = 0): StepAlpha {
  if (dims.length !== 5 || dims[4] !== 3) throw new Error(`alpha must be (B, K, R, J, 3), got (${dims.join(', ')})`);
  const [B, K, R, J] = dims;
  if (alpha.length !== B * K * R * J * 3) throw new Error(`alpha has ${alpha.length} values, expected ${B * K * R * J * 3}`);
  if (R < 3) throw new Error(`alpha has ${R} rows: expected time, sentence and motion rows`);
  if (batch < 0 || batch >= B) throw new Error(`alpha batch ${batch} out of range (B = ${B})`);
  const N = R - 2;
  const data = new Float32Array(K * N * J * 3);
  for (let k = 0; k < K; k++) {
    const src = ((batch * K + k) * R + 2) * J * 3;
    const n = N * J * 3;
    for (let i = 0; i < n; i++) data[k * n + i] = alpha[src + i];
  }
  return { data, blocks: K, tokens: N, joints: J };
}

/** Mean weights over all motion tokens and joints of one block: the heatmap cell. */
export function cellMean(a: StepAlpha, block: number): [number, number, number] {
  const n = a.tokens * a.joints;
  const out: [number, number, number] = [0, 0, 0];
  const o = block * n * 3;
  for (let i = 0; i < n; i++) for (let d = 0; d < 3; d++) out[d] += a.data[o + 3 * i + d];
  return out.map((v) => v / n) as [number, number, number];
}

/** Mean weights of each joint over the motion tokens of one block: (J, 3). */
export function jointWeights(a: StepAlpha, block: number): Float32Array {
  const out = new Float32Array(a.joints * 3);
  const base = block * a.tokens * a.joints * 3;
  for (let n = 0; n < a.tokens; n++)
    for (let j = 0; j < a.joints; j++)
      for (let d = 0; d < 3; d++) out[3 * j + d] += a.data[base + (n * a.joints + j) * 3 + d] / a.tokens;
  return out;
}

/** The weights of one joint at every frame (frame f belongs to token floor(f / s)): (frames, 3). */
export function frameWeights(a: StepAlpha, block: number, joint: number, s: number, frames: number): Float32Array {
  if (frames > a.tokens * s) throw new Error(`frameWeights: ${frames} frames but only ${a.tokens} tokens of ${s}`);
  const out = new Float32Array(frames * 3);
  const base = block * a.tokens * a.joints * 3;
  for (let f = 0; f < frames; f++) {
    const o = base + (Math.floor(f / s) * a.joints + joint) * 3;
    out.set([a.data[o], a.data[o + 1], a.data[o + 2]], 3 * f);
  }
  return out;
}

/** The most a display stretches weights around uniform (so tiny differences stay faint). */
export const MAX_CONTRAST = 10;

/**
 * Contrast for display: the factor that maps the largest deviation from uniform (1/3) in `weights`
 * (flat, 3 per entry) to a fully saturated colour, at most MAX_CONTRAST; 1 when all are uniform.
 */
export function contrastFor(weights: ArrayLike<number>): number {
  let dev = 0;
  for (let i = 0; i < weights.length; i++) dev = Math.max(dev, Math.abs(weights[i] - 1 / 3));
  return dev > 1e-6 ? Math.min(MAX_CONTRAST, Math.max(1, (2 / 3) / dev)) : 1;
}

/** RGB in [0, 1] of domain weights w (3), stretched around uniform by `contrast` (1 = as is). */
export function domainColour(w: ArrayLike<number>, contrast = 1): [number, number, number] {
  const s = [0, 1, 2].map((d) => Math.max(0, 1 / 3 + (w[d] - 1 / 3) * contrast));
  const sum = s[0] + s[1] + s[2] || 1;
  const rgb: [number, number, number] = [0, 0, 0];
  for (let d = 0; d < 3; d++) for (let c = 0; c < 3; c++) rgb[c] += (s[d] / sum) * DOMAIN_COLOURS[d][c];
  return rgb.map((v) => Math.min(1, v)) as [number, number, number];
}

/** The colour of a joint at the low end of the joint scale (a pale grey; the high end is the branch's full colour). */
export const SCALE_LOW: readonly [number, number, number] = [0.88, 0.88, 0.88];

/** Each joint placed on one branch's weight, stretched to the range those joints span. */
export interface JointScale {
  /** the branch (index into DOMAIN_LABELS) whose weight varies most from joint to joint */
  domain: number;
  /** the lowest and highest weight of that branch over the joints: the scale's two ends */
  lo: number;
  hi: number;
  /** RGB in [0, 1] per joint (J, 3): SCALE_LOW at lo, the branch's colour at hi */
  rgb: Float32Array;
}

/** RGB of `v` on a scale from SCALE_LOW at `lo` to the branch's colour at `hi`; the middle when lo = hi. */
export function scaleColour(v: number, lo: number, hi: number, domain: number): [number, number, number] {
  const f = hi - lo > 1e-9 ? Math.min(1, Math.max(0, (v - lo) / (hi - lo))) : 0.5;
  return [0, 1, 2].map((c) => SCALE_LOW[c] + f * (DOMAIN_COLOURS[domain][c] - SCALE_LOW[c])) as [number, number, number];
}

/**
 * A colour per joint that shows how the joints differ: the weights of one cell differ from joint to
 * joint by a few hundredths, too little to see as a mix of three colours, so each joint is put on
 * the one branch whose weight varies most across the joints (`w`: jointWeights, (J, 3)), from the
 * lowest of them to the highest.
 */
export function jointScale(w: ArrayLike<number>): JointScale {
  const J = Math.floor(w.length / 3);
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let j = 0; j < J; j++) for (let d = 0; d < 3; d++) {
    lo[d] = Math.min(lo[d], w[3 * j + d]);
    hi[d] = Math.max(hi[d], w[3 * j + d]);
  }
  let domain = 0;
  for (let d = 1; d < 3; d++) if (hi[d] - lo[d] > hi[domain] - lo[domain]) domain = d;
  const rgb = new Float32Array(J * 3);
  for (let j = 0; j < J; j++) rgb.set(scaleColour(w[3 * j + domain], lo[domain], hi[domain], domain), 3 * j);
  return { domain, lo: lo[domain], hi: hi[domain], rgb };
}

/** alpha of every step so far, for the heatmap (blocks x steps) and the joint views. */
export class SfusHistory {
  readonly steps: (StepAlpha | undefined)[];

  constructor(readonly totalSteps: number) {
    this.steps = new Array(totalSteps).fill(undefined);
  }

  set(step: number, a: StepAlpha): void {
    if (step < 0 || step >= this.totalSteps) throw new Error(`S-Fus step ${step} out of range (0..${this.totalSteps - 1})`);
    this.steps[step] = a;
  }

  get filled(): number {
    return this.steps.filter(Boolean).length;
  }

  get blocks(): number {
    return this.steps.find(Boolean)?.blocks ?? 0;
  }

  /** Heatmap cells (blocks, steps, 3), NaN where a step has no data yet. */
  cells(): { values: Float32Array; blocks: number; steps: number } {
    const K = this.blocks;
    const values = new Float32Array(K * this.totalSteps * 3).fill(NaN);
    this.steps.forEach((a, i) => {
      if (!a) return;
      for (let k = 0; k < K; k++) values.set(cellMean(a, k), (k * this.totalSteps + i) * 3);
    });
    return { values, blocks: K, steps: this.totalSteps };
  }
}
