import { describe, expect, it } from 'vitest';
import { SfusHistory, cellMean, contrastFor, domainColour, frameWeights, jointScale, jointWeights, motionAlpha, scaleColour, DOMAIN_COLOURS, SCALE_LOW } from '../../web/src/core/sfus';

/** alpha (B, K, R, J, 3) with a recognisable value in every slot, softmax-normalised per token. */
function fakeAlpha(B: number, K: number, R: number, J: number): Float32Array {
  const a = new Float32Array(B * K * R * J * 3);
  for (let b = 0; b < B; b++) for (let k = 0; k < K; k++) for (let r = 0; r < R; r++) for (let j = 0; j < J; j++) {
    const logits = [b + k * 0.5, r * 0.1, j * 0.05];
    const e = logits.map(Math.exp);
    const s = e[0] + e[1] + e[2];
    a.set(e.map((v) => v / s), (((b * K + k) * R + r) * J + j) * 3);
  }
  return a;
}

describe('S-Fus data reduction', () => {
  const [B, K, R, J] = [2, 4, 6, 5]; // N = 4 motion tokens
  const raw = fakeAlpha(B, K, R, J);
  const at = (b: number, k: number, r: number, j: number, d: number) => raw[(((b * K + k) * R + r) * J + j) * 3 + d];

  it('keeps the conditional half and drops the time and sentence rows', () => {
    const a = motionAlpha(raw, [B, K, R, J, 3]);
    expect(a).toMatchObject({ blocks: K, tokens: R - 2, joints: J });
    expect(a.data[((1 * 4 + 0) * J + 3) * 3 + 2]).toBe(at(0, 1, 2, 3, 2));
    const u = motionAlpha(raw, [B, K, R, J, 3], 1);
    expect(u.data[0]).toBe(at(1, 0, 2, 0, 0));
    expect(() => motionAlpha(raw, [B, K, R, J, 2])).toThrow(/\(B, K, R, J, 3\)/);
    expect(() => motionAlpha(raw.subarray(1), [B, K, R, J, 3])).toThrow(/expected/);
  });

  it('averages cells over tokens and joints, joints over tokens, and expands tokens to frames', () => {
    const a = motionAlpha(raw, [B, K, R, J, 3]);
    const k = 2;
    const want = [0, 1, 2].map((d) => {
      let s = 0;
      for (let r = 2; r < R; r++) for (let j = 0; j < J; j++) s += at(0, k, r, j, d);
      return s / ((R - 2) * J);
    });
    cellMean(a, k).forEach((v, d) => expect(v).toBeCloseTo(want[d], 6));
    expect(cellMean(a, k).reduce((x, y) => x + y)).toBeCloseTo(1, 6);
    const jw = jointWeights(a, k);
    let s3 = 0;
    for (let r = 2; r < R; r++) s3 += at(0, k, r, 3, 1);
    expect(jw[3 * 3 + 1]).toBeCloseTo(s3 / (R - 2), 6);
    const s = 7;
    const fw = frameWeights(a, k, 3, s, 25); // 25 frames, tokens of 7: frame 24 is in token 3
    expect(fw).toHaveLength(75);
    expect(fw[24 * 3]).toBe(at(0, k, 2 + 3, 3, 0));
    expect(fw[6 * 3]).toBe(at(0, k, 2, 3, 0));
    expect(fw[7 * 3]).toBe(at(0, k, 3, 3, 0));
    expect(() => frameWeights(a, k, 3, s, 29)).toThrow(/29 frames/);
  });

  it('colours uniform weights grey-neutral and a pure domain in its own colour', () => {
    const pure = domainColour([1, 0, 0]);
    pure.forEach((v, c) => expect(v).toBeCloseTo(DOMAIN_COLOURS[0][c], 6));
    const u = domainColour([1 / 3, 1 / 3, 1 / 3], 10);
    u.forEach((v, c) => expect(v).toBeCloseTo((DOMAIN_COLOURS[0][c] + DOMAIN_COLOURS[1][c] + DOMAIN_COLOURS[2][c]) / 3, 6));
    // contrast stretches the largest deviation to saturation
    const w = [0.4, 0.3, 0.3];
    const k = contrastFor(w);
    expect(k).toBeCloseTo((2 / 3) / (0.4 - 1 / 3), 6);
    domainColour(w, k).forEach((v, c) => expect(v).toBeCloseTo(DOMAIN_COLOURS[0][c], 6));
    expect(contrastFor([1 / 3, 1 / 3, 1 / 3])).toBe(1);
    expect(contrastFor([0.34, 0.33, 0.33])).toBe(10); // capped: near-uniform weights stay faint
  });

  it('fills a blocks x steps heatmap as steps arrive', () => {
    const h = new SfusHistory(10);
    expect(h.cells().blocks).toBe(0);
    const a = motionAlpha(raw, [B, K, R, J, 3]);
    h.set(0, a);
    h.set(3, a);
    const { values, blocks, steps } = h.cells();
    expect([blocks, steps, h.filled]).toEqual([K, 10, 2]);
    expect(values[(1 * 10 + 3) * 3]).toBeCloseTo(cellMean(a, 1)[0], 6);
    expect(Number.isNaN(values[(1 * 10 + 4) * 3])).toBe(true);
    expect(() => h.set(10, a)).toThrow(/out of range/);
  });
});

describe('the joint colour scale', () => {
  it('takes the branch that varies most across joints and stretches it from its lowest to its highest joint', () => {
    // three joints: temporal and frequency hardly differ, spatial spans 0.40 .. 0.46
    const w = new Float32Array([0.25, 0.40, 0.35, 0.24, 0.43, 0.33, 0.23, 0.46, 0.31]);
    const s = jointScale(w);
    expect(s.domain).toBe(1);
    expect(s.lo).toBeCloseTo(0.40, 6);
    expect(s.hi).toBeCloseTo(0.46, 6);
    const joint = (j: number) => Array.from(s.rgb.subarray(3 * j, 3 * j + 3));
    joint(0).forEach((v, c) => expect(v).toBeCloseTo(SCALE_LOW[c], 6));
    joint(2).forEach((v, c) => expect(v).toBeCloseTo(DOMAIN_COLOURS[1][c], 6));
    joint(1).forEach((v, c) => expect(v).toBeCloseTo((SCALE_LOW[c] + DOMAIN_COLOURS[1][c]) / 2, 5));
  });

  it('makes joints that differ by a few hundredths far apart in colour (the mix colour kept them alike)', () => {
    const w = new Float32Array([0.22, 0.42, 0.36, 0.22, 0.44, 0.34]);
    const s = jointScale(w);
    const dist = (a: ArrayLike<number>, b: ArrayLike<number>) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    const mix = [0, 1].map((j) => domainColour(w.subarray(3 * j, 3 * j + 3), contrastFor(w)));
    expect(dist(s.rgb.subarray(0, 3), s.rgb.subarray(3, 6))).toBeGreaterThan(0.5);
    expect(dist(mix[0], mix[1])).toBeLessThan(0.1);
  });

  it('puts every joint in the middle when they all have the same weights, and clamps outside the range', () => {
    const s = jointScale(new Float32Array([0.2, 0.5, 0.3, 0.2, 0.5, 0.3]));
    expect(s.lo).toBe(s.hi);
    expect(Array.from(s.rgb.subarray(0, 3))).toEqual(Array.from(s.rgb.subarray(3, 6)));
    scaleColour(0.5, 0.5, 0.5, 2).forEach((v, c) => expect(v).toBeCloseTo((SCALE_LOW[c] + DOMAIN_COLOURS[2][c]) / 2, 6));
    expect(scaleColour(0.9, 0.1, 0.2, 0)).toEqual(scaleColour(0.2, 0.1, 0.2, 0));
    expect(scaleColour(0.0, 0.1, 0.2, 0)).toEqual(scaleColour(0.1, 0.1, 0.2, 0));
  });
});
