import { describe, expect, it } from 'vitest';
import { cosineSchedule, type Schedule } from '../../web/src/core/schedule';
import { ddimStep, dpmpp2mStep, guidedX0, sample, samplerTimesteps, timestepSubsequence, type SamplerKind } from '../../web/src/core/samplers';
import { GaussianRNG } from '../../web/src/core/rng';
import { readJson } from './fixtures';

const goldenSchedule = readJson('golden/schedule.json');
const golden = readJson('golden/samplers.json');
const goldenInpainting = readJson('golden/inpainting.json');

/** max |a - b| / (1 + |b|) */
function relErr(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]) / (1 + Math.abs(b[i])));
  return m;
}

describe('cosine schedule against tests/golden/schedule.json', () => {
  const s = cosineSchedule(goldenSchedule.T, goldenSchedule.max_beta);
  it('has every golden array to 1e-12 relative', () => {
    expect(goldenSchedule.format).toBe('tricmotion-golden-schedule/1');
    const names = Object.keys(goldenSchedule.arrays);
    expect(names.length).toBe(13);
    for (const name of names) {
      const ours = (s as unknown as Record<string, Float64Array>)[name];
      expect(ours, name).toBeDefined();
      expect(relErr(ours, goldenSchedule.arrays[name]), name).toBeLessThan(1e-12);
    }
  });

  it('has every timestep subsequence', () => {
    for (const [K, ts] of Object.entries(goldenSchedule.timestep_subsequences)) expect(timestepSubsequence(goldenSchedule.T, Number(K))).toEqual(ts);
    expect(samplerTimesteps('ddpm', 50, 10)).toHaveLength(50);
    expect(() => timestepSubsequence(50, 51)).toThrow(/steps must be an integer in \[1, 50\]/);
  });
});

/** Every run of a golden file (samplers.json, or inpainting.json with its known values and mask). */
function goldenRuns(g: typeof golden, inpaint: { known: number[]; knownMask: number[] } | undefined) {
  const s: Schedule = cosineSchedule(g.T);
  const [B, F] = g.shape;
  const fake = (x: Float64Array, t: number, p: { A: number; a: number; b: number; d: number }) =>
    x.map((v) => p.A * Math.tanh(p.a * v) * s.sqrt_alpha_bar[t] + p.b + (p.d * t) / g.T);

  for (const run of g.runs) {
    it(`${run.name}: first steps and final sample to 1e-9 relative`, async () => {
      const rng = new GaussianRNG(g.seed);
      const x = rng.normal(g.shape.reduce((a: number, b: number) => a * b, 1));
      expect(relErr(x, g.x_init)).toBe(0);
      const first: { i: number; t: number; x: Float64Array; denoised: Float64Array }[] = [];
      const final = await sample({
        kind: run.sampler as SamplerKind,
        schedule: s,
        steps: run.steps,
        eta: run.eta ?? 0,
        x,
        frameMask: g.frame_mask,
        framesTotal: B * F,
        ...inpaint,
        model: async (xt, t) => ({ x0: guidedX0(fake(xt, t, g.fake_denoiser.cond), fake(xt, t, g.fake_denoiser.uncond), g.guidance) }),
        noise: (n) => rng.normal(n),
        onStep: (info) => { if (info.i < 3) first.push({ i: info.i, t: info.t, x: info.x.slice(), denoised: info.denoised.slice() }); },
      });
      expect(samplerTimesteps(run.sampler, g.T, run.steps)).toEqual(run.timesteps);
      run.first_steps.forEach((gs: { i: number; t: number; x: number[]; denoised: number[] }, k: number) => {
        expect(first[k].t).toBe(gs.t);
        expect(relErr(first[k].x, gs.x)).toBeLessThan(1e-9);
        expect(relErr(first[k].denoised, gs.denoised)).toBeLessThan(1e-9);
      });
      expect(relErr(final, run.final)).toBeLessThan(1e-9);
      // padded frames stay exactly zero
      const per = final.length / (B * F);
      g.frame_mask.forEach((m: number, f: number) => { if (!m) expect(Array.from(final.subarray(f * per, (f + 1) * per)).every((v) => v === 0)).toBe(true); });
      // an edit's known part is the known values bit for bit (in real frames)
      if (inpaint) inpaint.knownMask.forEach((m, i) => { if (m && g.frame_mask[Math.floor(i / per)]) expect(final[i]).toBe(inpaint.known[i]); });
    });
  }
}

describe('inpainting against tests/golden/inpainting.json (known values + mask)', () => {
  expect(goldenInpainting.format).toBe('tricmotion-golden-inpainting/1');
  goldenRuns(goldenInpainting, { known: goldenInpainting.known, knownMask: goldenInpainting.known_mask });

  it('needs both known and knownMask of x\'s length', async () => {
    const s = cosineSchedule(golden.T);
    const base = { kind: 'dpm' as const, schedule: s, steps: 3, x: [0, 0], model: async (x: Float64Array) => ({ x0: x }), noise: (n: number) => new Float64Array(n) };
    await expect(sample({ ...base, known: [1, 2] })).rejects.toThrow(/both known and knownMask/);
    await expect(sample({ ...base, known: [1], knownMask: [1] })).rejects.toThrow(/must have x's length 2/);
  });
});

describe('samplers against tests/golden/samplers.json (fake closed-form denoiser)', () => {
  const s: Schedule = cosineSchedule(golden.T);
  goldenRuns(golden, undefined);

  it('checks its arguments', async () => {
    expect(() => ddimStep(s, [0], [0], 3, 3)).toThrow(/t_prev must be < t/);
    expect(() => dpmpp2mStep(s, [0], [0], 5, 4, [0], 3)).toThrow(/tLast must be > t/);
    await expect(sample({ kind: 'ddpm', schedule: s, steps: 50, x: [0, 0], model: async (x) => ({ x0: x }) })).rejects.toThrow(/draws noise/);
    await expect(sample({ kind: 'dpm', schedule: s, steps: 5, x: [0, 0], model: async () => ({ x0: [0] }) })).rejects.toThrow(/returned 1 values/);
    await expect(sample({ kind: 'dpm', schedule: s, steps: 5, x: [0, 0, 0], frameMask: [1, 0], framesTotal: 2, model: async (x) => ({ x0: x }) })).rejects.toThrow(/does not fit/);
  });

  it('stops between steps when the checkpoint throws (cancel)', async () => {
    let calls = 0;
    const run = sample({
      kind: 'dpm', schedule: s, steps: 10, x: [1, 2], model: async (x) => { calls++; return { x0: x }; },
      checkpoint: () => { if (calls === 3) throw new Error('cancelled'); },
    });
    await expect(run).rejects.toThrow('cancelled');
    expect(calls).toBe(3);
  });
});
