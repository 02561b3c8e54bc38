/**
 * The cosine diffusion schedule (python/tricmotion/diffusion/schedule.py), float64, indexed by the
 * timestep t = 0..T-1 (t = T-1 noisiest; t = -1 stands for the clean data). tests/golden/schedule.json
 * checks every array.
 */

export interface Schedule {
  T: number;
  betas: Float64Array;
  alphas: Float64Array;
  alpha_bar: Float64Array;
  alpha_bar_prev: Float64Array;
  sqrt_alpha_bar: Float64Array;
  sqrt_one_minus_alpha_bar: Float64Array;
  sqrt_recip_alpha_bar: Float64Array;
  sqrt_recipm1_alpha_bar: Float64Array;
  /** DPM-Solver's log(alpha_t / sigma_t) */
  lambda: Float64Array;
  posterior_variance: Float64Array;
  posterior_log_variance_clipped: Float64Array;
  posterior_mean_coef1: Float64Array;
  posterior_mean_coef2: Float64Array;
}

/** alpha_bar(u) = f(u) / f(0), f(u) = cos^2((u / T + s) / (1 + s) * pi / 2). */
export function cosineAlphaBar(u: number, T: number, s = 0.008): number {
  const angle = ((u / T + s) / (1 + s)) * (Math.PI / 2);
  return Math.cos(angle) ** 2 / Math.cos((s / (1 + s)) * (Math.PI / 2)) ** 2;
}

const map = (n: number, f: (i: number) => number) => Float64Array.from({ length: n }, (_, i) => f(i));

export function cosineSchedule(T = 50, maxBeta = 0.999): Schedule {
  if (!Number.isInteger(T) || T < 2) throw new Error(`cosineSchedule: T must be an integer >= 2, got ${T}`);
  const f = map(T + 1, (u) => cosineAlphaBar(u, T));
  const betas = map(T, (t) => Math.min(1 - f[t + 1] / f[t], maxBeta));
  const alphas = map(T, (t) => 1 - betas[t]);
  const alpha_bar = new Float64Array(T);
  alphas.reduce((acc, a, t) => (alpha_bar[t] = acc * a), 1);
  const alpha_bar_prev = map(T, (t) => (t === 0 ? 1 : alpha_bar[t - 1]));
  const posterior_variance = map(T, (t) => (betas[t] * (1 - alpha_bar_prev[t])) / (1 - alpha_bar[t]));
  return {
    T,
    betas,
    alphas,
    alpha_bar,
    alpha_bar_prev,
    sqrt_alpha_bar: alpha_bar.map(Math.sqrt),
    sqrt_one_minus_alpha_bar: alpha_bar.map((a) => Math.sqrt(1 - a)),
    sqrt_recip_alpha_bar: alpha_bar.map((a) => Math.sqrt(1 / a)),
    sqrt_recipm1_alpha_bar: alpha_bar.map((a) => Math.sqrt(1 / a - 1)),
    lambda: alpha_bar.map((a) => 0.5 * (Math.log(a) - Math.log1p(-a))),
    posterior_variance,
    // the variance is 0 at t = 0: its log takes the t = 1 value there (improved DDPM)
    posterior_log_variance_clipped: map(T, (t) => Math.log(posterior_variance[Math.max(t, 1)])),
    posterior_mean_coef1: map(T, (t) => (betas[t] * Math.sqrt(alpha_bar_prev[t])) / (1 - alpha_bar[t])),
    posterior_mean_coef2: map(T, (t) => ((1 - alpha_bar_prev[t]) * Math.sqrt(alphas[t])) / (1 - alpha_bar[t])),
  };
}
