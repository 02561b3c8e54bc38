/**
 * The exported denoiser from Node: tests/fixtures/export (python -m tricmotion.goldens export_fixture) holds a tiny
 * model as `tricmotion export` writes it (meta.json, denoiser.onnx) and PyTorch's outputs on fixed
 * inputs (golden.json). onnxruntime-node and onnxruntime-web (WASM, the page's runtime) must load the
 * graph (IR version) and give PyTorch's x0 and alpha to the golden tolerance (1e-4 max abs), at two
 * batch sizes and two lengths; the meta.json must pass the page's contract check.
 */
import { describe, expect, it } from 'vitest';
import * as ortNode from 'onnxruntime-node';
import * as ortWeb from 'onnxruntime-web';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { parseMeta } from '../../web/src/core/meta';

const DIR = fileURLToPath(new URL('../fixtures/export/', import.meta.url));

interface TensorJson { dtype: 'float32' | 'int64' | 'bool'; shape: number[]; data: string }
interface Golden {
  format: string;
  model: string;
  tolerance: number;
  cases: { inputs: Record<string, TensorJson>; outputs: Record<string, TensorJson> }[];
}

const golden: Golden = JSON.parse(readFileSync(`${DIR}golden.json`, 'utf8'));
const meta = parseMeta(JSON.parse(readFileSync(`${DIR}meta.json`, 'utf8')));

/** The typed array of a golden tensor (little-endian bytes in base64). */
function values(t: TensorJson): Float32Array | BigInt64Array | Uint8Array {
  const bytes = Buffer.from(t.data, 'base64');
  const copy = new Uint8Array(bytes.length);
  copy.set(bytes);
  const n = t.shape.reduce((a, b) => a * b, 1);
  const out = t.dtype === 'float32' ? new Float32Array(copy.buffer) : t.dtype === 'int64' ? new BigInt64Array(copy.buffer) : copy;
  expect(out.length, `golden tensor of shape ${t.shape}`).toBe(n);
  return out;
}

type Ort = typeof ortNode | typeof ortWeb;

async function maxDiffs(ort: Ort): Promise<{ B: number; T: number; x0: number; alpha: number }[]> {
  const session = await ort.InferenceSession.create(new Uint8Array(readFileSync(`${DIR}denoiser.onnx`)));
  const names = meta.meta.onnx.denoiser;
  const results = [];
  try {
    for (const c of golden.cases) {
      const feeds: Record<string, ortNode.Tensor> = {};
      for (const [role, name] of Object.entries(names.inputs)) {
        const t = c.inputs[role];
        feeds[name] = new ort.Tensor(t.dtype, t.dtype === 'bool' ? Uint8Array.from(values(t) as Uint8Array) : values(t), t.shape) as ortNode.Tensor;
      }
      const out = await session.run(feeds as never);
      const diff: Record<string, number> = {};
      for (const [role, name] of Object.entries(names.outputs)) {
        const want = c.outputs[role];
        const got = out[name];
        expect([...got.dims], role).toEqual(want.shape);
        const a = got.data as Float32Array;
        const b = values(want) as Float32Array;
        let m = 0;
        for (let i = 0; i < b.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
        diff[role] = m;
      }
      results.push({ B: c.inputs.x_t.shape[0], T: c.inputs.x_t.shape[1], x0: diff.x0, alpha: diff.alpha });
    }
  } finally {
    await session.release();
  }
  return results;
}

describe('exported denoiser (tests/fixtures/export) vs PyTorch', () => {
  it('the golden file covers two batch sizes and two lengths of the exported model', () => {
    expect(golden.format).toBe('tricmotion-golden-export/1');
    expect(golden.model).toBe(meta.meta.model.name);
    expect(golden.tolerance).toBeLessThanOrEqual(1e-4);
    expect(new Set(golden.cases.map((c) => c.inputs.x_t.shape[0])).size).toBe(2);
    expect(new Set(golden.cases.map((c) => c.inputs.x_t.shape[1])).size).toBe(2);
    for (const c of golden.cases) {
      expect(c.inputs.x_t.shape[1] % meta.frameMultiple).toBe(0);
      const [B, K, R, J, D] = c.outputs.alpha.shape;
      expect([B, K, R, J, D]).toEqual([c.inputs.x_t.shape[0], meta.meta.model.blocks, c.inputs.x_t.shape[1] / meta.meta.model.s + 2, meta.joints, 3]);
    }
  });

  it('onnxruntime-node matches to 1e-4 max abs (x0 and alpha)', async () => {
    const diffs = await maxDiffs(ortNode);
    console.log('onnxruntime-node vs PyTorch (max abs):', JSON.stringify(diffs));
    for (const d of diffs) {
      expect(d.x0, `x0 B=${d.B} T=${d.T}`).toBeLessThanOrEqual(golden.tolerance);
      expect(d.alpha, `alpha B=${d.B} T=${d.T}`).toBeLessThanOrEqual(golden.tolerance);
    }
  });

  it('onnxruntime-web (WASM, the page\'s runtime) loads the graph and matches to 1e-4', async () => {
    ortWeb.env.wasm.numThreads = 1;
    const diffs = await maxDiffs(ortWeb);
    console.log('onnxruntime-web (wasm) vs PyTorch (max abs):', JSON.stringify(diffs));
    for (const d of diffs) {
      expect(d.x0, `x0 B=${d.B} T=${d.T}`).toBeLessThanOrEqual(golden.tolerance);
      expect(d.alpha, `alpha B=${d.B} T=${d.T}`).toBeLessThanOrEqual(golden.tolerance);
    }
  });
});
