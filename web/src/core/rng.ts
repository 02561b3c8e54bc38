/**
 * The seeded Gaussian generator shared with Python (python/tricmotion/rng.py, whose docstring is the
 * specification): Threefry-2x32-20 counter blocks, u = (w + 0.5) / 2^32, Box-Muller with both
 * outputs, rounded to float32. tests/golden/rng.json ties the two.
 */

const ROTATIONS = [13, 15, 26, 6, 17, 29, 16, 24];
const PARITY = 0x1bd11bda;
const TWO_POW_32 = 4294967296;

const rotl = (x: number, r: number) => ((x << r) | (x >>> (32 - r))) >>> 0;

/** Threefry-2x32 with 20 rounds: key (k0, k1), counter (c0, c1) -> two uint32 words. */
export function threefry2x32(k0: number, k1: number, c0: number, c1: number): [number, number] {
  const ks = [k0 >>> 0, k1 >>> 0, (k0 ^ k1 ^ PARITY) >>> 0];
  let x0 = (c0 + ks[0]) >>> 0;
  let x1 = (c1 + ks[1]) >>> 0;
  for (let r = 0; r < 20; r++) {
    x0 = (x0 + x1) >>> 0;
    x1 = rotl(x1, ROTATIONS[r % 8]);
    x1 = (x1 ^ x0) >>> 0;
    if (r % 4 === 3) {
      const s = (r >> 2) + 1;
      x0 = (x0 + ks[s % 3]) >>> 0;
      x1 = (x1 + ks[(s + 1) % 3] + s) >>> 0;
    }
  }
  return [x0, x1];
}

/** (w + 0.5) / 2^32: uniform in the open interval (0, 1). */
export function uniformFromUint32(w: number): number {
  return (w + 0.5) / TWO_POW_32;
}

export class GaussianRNG {
  readonly key: [number, number];
  /** next block index */
  counter: number;

  constructor(readonly seed: number, counter = 0) {
    if (!Number.isInteger(seed) || seed < 0 || seed >= TWO_POW_32) throw new Error(`GaussianRNG: seed must be an integer in [0, 2^32), got ${seed}`);
    if (!Number.isSafeInteger(counter) || counter < 0) throw new Error(`GaussianRNG: counter must be an integer in [0, 2^53), got ${counter}`);
    this.key = [seed, 0];
    this.counter = counter;
  }

  /** n blocks from the current counter, as their (x0, x1) words interleaved. */
  private blocks(nBlocks: number): Uint32Array {
    const out = new Uint32Array(2 * nBlocks);
    for (let b = 0; b < nBlocks; b++) {
      const i = this.counter + b;
      const [x0, x1] = threefry2x32(this.key[0], this.key[1], i % TWO_POW_32, Math.floor(i / TWO_POW_32));
      out[2 * b] = x0;
      out[2 * b + 1] = x1;
    }
    this.counter += nBlocks;
    return out;
  }

  private static count(n: number): number {
    if (!Number.isInteger(n) || n < 0) throw new Error(`GaussianRNG: the number of values must be a non-negative integer, got ${n}`);
    return n;
  }

  /** The next n raw words (consumes ceil(n / 2) blocks). */
  uint32(n: number): Uint32Array {
    GaussianRNG.count(n);
    return this.blocks(Math.ceil(n / 2)).subarray(0, n);
  }

  /** n samples of N(0, 1) as float32 values, row-major (consumes ceil(n / 2) blocks). */
  normal(n: number): Float32Array {
    GaussianRNG.count(n);
    const words = this.blocks(Math.ceil(n / 2));
    const out = new Float32Array(n);
    for (let b = 0; 2 * b < n; b++) {
      const r = Math.sqrt(-2 * Math.log(uniformFromUint32(words[2 * b])));
      const theta = 2 * Math.PI * uniformFromUint32(words[2 * b + 1]);
      out[2 * b] = r * Math.cos(theta);
      if (2 * b + 1 < n) out[2 * b + 1] = r * Math.sin(theta);
    }
    return out;
  }
}
