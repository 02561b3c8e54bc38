/**
 * Retrieval-augmented sampling in TypeScript (web/src/core/retrieval.ts) against the Python reference
 * (tests/golden/retrieval.json, python -m tricmotion.goldens retrieval): the same prompt embedding
 * and seed choose the same clip and start and lay the same reference; the pull is the same step math;
 * the stand-in model samples and edits the same motion with the same bank.
 */
import { describe, expect, it } from 'vitest';
import * as ort from 'onnxruntime-node';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { runEdit, betweenMask, editPlan } from '../../web/src/core/edit';
import { generate } from '../../web/src/core/generate';
import { parseMeta } from '../../web/src/core/meta';
import { parseBank, reference, retrievalX0, retrieve, side, stepWeights, type MotionBank } from '../../web/src/core/retrieval';
import type { SamplerKind } from '../../web/src/core/samplers';
import { sessionModel, type OrtLike } from '../../web/src/worker/ort-model';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const json = (path: string) => JSON.parse(readFileSync(`${REPO}${path}`, 'utf8'));
const golden = json('tests/golden/retrieval.json');

function loadBank(dir: string): MotionBank {
  const bin = readFileSync(`${REPO}${dir}/bank.bin`);
  return parseBank(json(`${dir}/bank.json`), bin.buffer.slice(bin.byteOffset, bin.byteOffset + bin.byteLength));
}

function maxAbs(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

describe('retrieval (core/retrieval.ts) against Python', () => {
  it('reads the side a text names as Python does', () => {
    for (const c of golden.sides) expect(side(c.text), c.text).toBe(c.side);
  });

  it('chooses the same caption, action, clip and start and lays the same reference', () => {
    const bank = loadBank('tests/fixtures/web/retrieval-bank');
    expect(golden.hits.length).toBeGreaterThan(5);
    expect(golden.hits.some((h: { clip: number }) => h.clip < 0)).toBe(true);      // an action with no clip
    expect(golden.hits.some((h: { start: number }) => h.start > 0)).toBe(true);    // a clip cut
    for (const [k, h] of golden.hits.entries()) {
      const hit = retrieve(bank, h.sentence, h.side, h.seed, h.frames - h.at);
      expect({ caption: hit.caption, label: hit.label, clip: hit.clip, start: hit.start, nearest: hit.nearestLabels }, `case ${k}`)
        .toEqual({ caption: h.caption, label: h.label, clip: h.clip, start: h.start, nearest: h.nearest_labels });
      expect(hit.similarity).toBeCloseTo(h.similarity, 12);
      const r = reference(bank, hit, h.frames, h.T, h.at);
      expect(maxAbs(r.ref, h.ref), `case ${k} reference`).toBeLessThan(1e-12);
      expect(Array.from(r.mask)).toEqual(h.mask);
    }
  });

  it('pulls x0 toward the reference with the same step math, the root by its own schedule', () => {
    const c = golden.x0;
    const bank = loadBank('tests/fixtures/web/retrieval-bank');
    const w = stepWeights(bank, c.t);
    expect(w[0]).not.toBe(w[4]);                                 // the root's channels differ from the pose's
    expect(maxAbs(retrievalX0(c.x0, c.ref, c.mask, w), c.out)).toBeLessThan(1e-15);
    expect(Array.from(retrievalX0(c.x0, c.ref, c.mask, new Float64Array(w.length)))).toEqual(c.x0);
  });

  it('refuses a bank whose files do not fit together, naming the problem', () => {
    const doc = json('tests/fixtures/web/retrieval-bank/bank.json');
    const bin = readFileSync(`${REPO}tests/fixtures/web/retrieval-bank/bank.bin`);
    const buf = bin.buffer.slice(bin.byteOffset, bin.byteOffset + bin.byteLength);
    expect(() => parseBank({ ...doc, format: 'x' }, buf)).toThrow(/format/);
    expect(() => parseBank(doc, buf.slice(0, 100))).toThrow(/too short/);
    expect(() => parseBank({ ...doc, clips: [{ ...doc.clips[0], label: 99 }] }, buf)).toThrow(/clips\[0\]/);
    expect(() => parseBank({ ...doc, weights: [2] }, buf)).toThrow(/weights/);
    expect(() => parseBank({ ...doc, weights: { pose: [0.5], root: [1.5] } }, buf)).toThrow(/weights/);
  });

  it('samples and edits the stand-in model like Python with the stand-in bank', async () => {
    const p = golden.pipeline;
    const dir = 'tests/fixtures/web/standin-model';
    const meta = parseMeta(json(`${dir}/meta.json`));
    const te = await ort.InferenceSession.create(`${REPO}${dir}/text_encoder.onnx`);
    const den = await ort.InferenceSession.create(`${REPO}${dir}/denoiser.onnx`);
    const model = sessionModel(ort as unknown as OrtLike, meta, te as never, den as never);
    const bank = loadBank('tests/fixtures/web/standin-bank');
    const retrieval = { bank, side: 0 };
    for (const run of p.runs) {
      const res = await generate(meta, model, { ids: p.ids, frames: p.frames, sampler: run.sampler as SamplerKind, steps: run.steps, guidance: p.guidance, seed: p.seed, retrieval });
      expect(res.retrieval?.guidedBy).toBe(bank.names[0]);
      expect(maxAbs(res.x2d, run.x2d), `${run.sampler} x2d`).toBeLessThan(1e-4);
      expect(maxAbs(res.joints, run.joints), `${run.sampler} joints`).toBeLessThan(1e-4);
      // and without the bank the sample is another
      const plain = await generate(meta, model, { ids: p.ids, frames: p.frames, sampler: run.sampler as SamplerKind, steps: run.steps, guidance: p.guidance, seed: p.seed });
      expect(maxAbs(plain.x2d, run.x2d)).toBeGreaterThan(0.1);
    }
    const first = await generate(meta, model, { ids: p.ids, frames: p.frames, sampler: 'dpm', steps: 8, guidance: p.guidance, seed: p.seed, retrieval });
    const J = meta.joints;
    const edited = await runEdit(meta, model, { ids: p.ids, sampler: 'dpm', steps: 8, guidance: p.guidance, seed: p.seed, retrieval },
      editPlan(meta, first.x2d, betweenMask(first.frames, p.edit.start, p.edit.stop, J)));
    expect(maxAbs(edited.x2d, p.edit.x2d), 'edit x2d').toBeLessThan(1e-4);
    await te.release();
    await den.release();
  });
});
