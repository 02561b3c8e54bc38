import { describe, expect, it } from 'vitest';
import { generate, type DenoiserBatch, type Model } from '../../web/src/core/generate';
import { paddedFrames, parseMeta, secondsToFrames } from '../../web/src/core/meta';
import { readJson } from './fixtures';

const rawMeta = readJson('fixtures/web/meta.json');
const meta = parseMeta(rawMeta);

/**
 * A stand-in model with the real I/O shapes: x0 = 0.5 x_t * (1 + sentence[0]) for real frames;
 * alpha = softmax([block, joint / J, 0]) everywhere. Records every batch it was given.
 */
function standIn(K = 2): Model & { calls: DenoiserBatch[] } {
  const C = meta.meta.text.dim;
  const J = meta.joints;
  const calls: DenoiserBatch[] = [];
  return {
    calls,
    encodeText: async (ids) => Float32Array.from({ length: ids.length * C }, (_, i) => Math.sin(ids[Math.floor(i / C)] + (i % C))),
    denoise: async (b) => {
      calls.push(b);
      const n = b.T * J * 12;
      const x0 = new Float32Array(b.B * n);
      for (let r = 0; r < b.B; r++) for (let i = 0; i < n; i++) x0[r * n + i] = 0.5 * b.x_t[r * n + i] * (1 + b.sentence[r * C]);
      const R = b.T / meta.meta.model.s + 2;
      const alpha = new Float32Array(b.B * K * R * J * 3);
      for (let r = 0; r < b.B; r++) for (let k = 0; k < K; k++) for (let row = 0; row < R; row++) for (let j = 0; j < J; j++) {
        const e = [Math.exp(k), Math.exp(j / J), 1];
        const s = e[0] + e[1] + e[2];
        alpha.set(e.map((v) => v / s), (((r * K + k) * R + row) * J + j) * 3);
      }
      return { x0, alpha, alphaDims: [b.B, K, R, J, 3] };
    },
  };
}

describe('meta.json contract', () => {
  it('reads the fixture meta and derives the skeleton, schedule and frame multiple', () => {
    expect(meta.joints).toBe(22);
    expect(meta.frameMultiple).toBe(14);
    expect(meta.schedule.T).toBe(50);
    expect(secondsToFrames(9.8, meta.meta.fps)).toBe(196);
    expect(paddedFrames(meta, 196)).toBe(196);
    expect(secondsToFrames(2, meta.meta.fps)).toBe(40);
    expect(paddedFrames(meta, 40)).toBe(42);
  });

  it('names the broken field', () => {
    const broken = (f: (m: any) => void) => { const m = structuredClone(rawMeta); f(m); return () => parseMeta(m); };
    expect(broken((m) => { m.format = 'x'; })).toThrow(/meta.json: format must be "tricmotion-web-model\/1"/);
    expect(broken((m) => { m.diffusion.alpha_bar[7] *= 1.01; })).toThrow(/diffusion.alpha_bar\[7\].*differs from the cosine schedule/);
    expect(broken((m) => { m.normalisation.std[3] = 0; })).toThrow(/normalisation.std\[3\] must be a finite positive number/);
    expect(broken((m) => { m.normalisation.mean.pop(); })).toThrow(/normalisation.mean must be a list of 263 numbers/);
    expect(broken((m) => { delete m.onnx.denoiser.outputs.alpha; })).toThrow(/onnx.denoiser.outputs.alpha must be a non-empty string/);
    expect(broken((m) => { m.skeleton.parents[4] = 9; })).toThrow(/skeleton is invalid/);
    expect(broken((m) => { m.text.null = 'empty-string'; })).toThrow(/text.null/);
    expect(() => parseMeta(null)).toThrow(/must be an object/);
  });
});

describe('generate() with a stand-in model', () => {
  const req = { ids: [101, 1037, 2711, 7365, 2830, 102], frames: 40, sampler: 'dpm' as const, steps: 5, guidance: 4, seed: 11 };

  it('runs guidance as a batch of 2 (prompt, null text) on padded frames, and returns finite joints', async () => {
    const m = standIn();
    const steps: number[] = [];
    const res = await generate(meta, m, req, { onStep: (s) => { steps.push(s.i); expect(s.joints).toHaveLength(40 * 22 * 3); expect(s.alpha.tokens).toBe(6); } });
    expect(steps).toEqual([0, 1, 2, 3, 4]);
    expect(res.frames).toBe(40);
    expect(res.joints).toHaveLength(40 * 22 * 3);
    expect(res.joints.every(Number.isFinite)).toBe(true);
    const b = m.calls[0];
    expect([b.B, b.T, b.L]).toEqual([2, 42, 6]);
    expect(Array.from(b.word_mask)).toEqual([1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0]);
    expect(b.sentence.subarray(384).every((v) => v === 0)).toBe(true);
    expect(b.words.subarray(6 * 384).every((v) => v === 0)).toBe(true);
    expect(Math.hypot(...b.sentence.subarray(0, 384))).toBeCloseTo(1, 5);
    expect(Array.from(b.frame_mask.subarray(38, 44))).toEqual([1, 1, 0, 0, 1, 1]);
    // both rows see the same x_t, zero on padded frames
    expect(b.x_t.subarray(0, 42 * 264)).toEqual(b.x_t.subarray(42 * 264));
    expect(b.x_t.subarray(40 * 264, 42 * 264).every((v) => v === 0)).toBe(true);
    expect(m.calls.map((c) => c.t[0])).toEqual([49, 37, 25, 12, 0]);
  });

  it('is reproducible from the seed and changes with it', async () => {
    const a = await generate(meta, standIn(), req);
    const b = await generate(meta, standIn(), req);
    const c = await generate(meta, standIn(), { ...req, seed: 12 });
    expect(a.joints).toEqual(b.joints);
    expect(a.joints).not.toEqual(c.joints);
  });

  it('walks all 50 steps with DDPM and stops on cancel', async () => {
    const m = standIn();
    const res = await generate(meta, m, { ...req, sampler: 'ddpm' });
    expect(m.calls).toHaveLength(50);
    expect(res.timings.stepMs).toHaveLength(50);
    let n = 0;
    await expect(generate(meta, standIn(), req, { onStep: () => { n++; }, checkpoint: () => { if (n === 2) throw new Error('cancelled'); } })).rejects.toThrow('cancelled');
  });

  it('refuses a text encoder with the wrong width', async () => {
    const m = standIn();
    m.encodeText = async (ids) => new Float32Array(ids.length * 3);
    await expect(generate(meta, m, req)).rejects.toThrow(/returned 18 values for 6 tokens x 384/);
  });
});

describe('edits through generate (core/edit.ts runEdit)', () => {
  it('extends twice past 9.8 s in windows, regenerates the upper body, and keeps every kept value bit for bit', async () => {
    const { editPlan, extended, partMask, runEdit } = await import('../../web/src/core/edit');
    const J = meta.joints;
    const per = J * 12;
    const req = { ids: [101, 2711, 102], sampler: 'dpm' as const, steps: 3, guidance: 4, seed: 5 };
    const first = await generate(meta, standIn(), { ...req, frames: 120 });
    let chain = first.x2d;
    for (const seconds of [7.8, 7.8]) {
      const frames = chain.length / per;
      const e = extended(chain, frames, seconds * meta.meta.fps, J);
      const r = await runEdit(meta, standIn(), req, editPlan(meta, e.x2d, e.mask));
      expect(Array.from(r.x2d.subarray(0, chain.length))).toEqual(Array.from(chain));
      chain = r.x2d;
    }
    const frames = chain.length / per;
    expect(frames).toBe(120 + 2 * 156);
    const mask = partMask(frames, 'upper', meta.skeleton.jointNames);
    const model = standIn();
    const r = await runEdit(meta, model, req, editPlan(meta, chain, mask));
    expect(r.windows.length).toBeGreaterThan(2);
    for (let i = 0; i < chain.length; i++) if (mask[i]) expect(r.x2d[i]).toBe(chain[i]);
    expect(r.x2d.some((v, i) => !mask[i] && v !== chain[i])).toBe(true);
    expect(() => editPlan(meta, chain, new Uint8Array(chain.length).fill(1))).toThrow(/nothing left to generate/);
  });
});
