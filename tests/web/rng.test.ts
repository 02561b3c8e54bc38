import { describe, expect, it } from 'vitest';
import { GaussianRNG, threefry2x32, uniformFromUint32 } from '../../web/src/core/rng';
import { readJson } from './fixtures';

const golden = readJson('golden/rng.json');

/** float32 values may differ by one ulp where libm and V8 round differently (see rng.py, step 4) */
function ulpDiff(a: number, b: number): number {
  const f = new Float32Array([a, b]);
  const i = new Int32Array(f.buffer);
  return Math.abs(i[0] - i[1]);
}

describe('seeded Gaussian RNG against tests/golden/rng.json', () => {
  it('has the golden format', () => expect(golden.format).toBe('tricmotion-golden-rng/1'));

  it('reproduces the Threefry-2x32-20 known answers', () => {
    expect(golden.threefry_kat.length).toBeGreaterThanOrEqual(3);
    for (const { key, counter, out } of golden.threefry_kat) expect(threefry2x32(key[0], key[1], counter[0], counter[1])).toEqual(out);
  });

  it('reproduces the raw words, uniforms and normals of every stream', () => {
    for (const s of golden.streams) {
      expect(Array.from(new GaussianRNG(s.seed, s.counter).uint32(s.n)), `seed ${s.seed}`).toEqual(s.uint32);
      expect(s.uint32.map(uniformFromUint32)).toEqual(s.uniform);
      const z = new GaussianRNG(s.seed, s.counter).normal(s.n);
      let worst = 0;
      z.forEach((v, i) => { worst = Math.max(worst, ulpDiff(v, s.normal[i])); });
      expect(worst, `seed ${s.seed}`).toBeLessThanOrEqual(1);
      z.forEach((v, i) => expect(Math.abs(v - s.normal[i])).toBeLessThanOrEqual(1e-5 * Math.max(1, Math.abs(s.normal[i]))));
    }
  });

  it('consumes ceil(n/2) blocks per call, odd sizes included', () => {
    for (const c of golden.calls) {
      const rng = new GaussianRNG(c.seed);
      c.shapes.forEach((shape: number[], k: number) => {
        const n = shape.reduce((a, b) => a * b, 1);
        const z = Array.from(rng.normal(n));
        z.forEach((v, i) => expect(ulpDiff(v, c.outputs[k][i])).toBeLessThanOrEqual(1));
      });
      expect(rng.counter).toBe(c.counter_after);
    }
  });

  it('is deterministic and has standard-normal moments', () => {
    expect(new GaussianRNG(7).normal(1000)).toEqual(new GaussianRNG(7).normal(1000));
    expect(new GaussianRNG(7).normal(10)).not.toEqual(new GaussianRNG(8).normal(10));
    const n = 200_000;
    const z = new GaussianRNG(2024).normal(n);
    let m = 0, v = 0, k = 0;
    for (const x of z) m += x;
    m /= n;
    for (const x of z) { v += (x - m) ** 2; k += (x - m) ** 4; }
    v /= n; k /= n * v * v;
    // standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032, kurtosis sqrt(24/n) = 0.011
    expect(Math.abs(m)).toBeLessThan(0.01);
    expect(Math.abs(v - 1)).toBeLessThan(0.015);
    expect(Math.abs(k - 3)).toBeLessThan(0.05);
  });

  it('refuses bad seeds', () => {
    expect(() => new GaussianRNG(-1)).toThrow(/seed/);
    expect(() => new GaussianRNG(2 ** 32)).toThrow(/seed/);
    expect(() => new GaussianRNG(1.5)).toThrow(/seed/);
  });
});
