/**
 * The whole TypeScript pipeline (core/generate + the worker's onnxruntime adapter) on onnxruntime-node
 * against the Python pipeline on onnxruntime (tests/golden/pipeline-*.json from
 * python -m tricmotion.goldens pipeline): the stand-in model always; the shipped model once public/models
 * holds one (then its golden must exist: `python -m tricmotion.goldens pipeline public/models
 * tests/golden/pipeline-shipped.json`).
 */
import { describe, expect, it } from 'vitest';
import * as ort from 'onnxruntime-node';
import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { generate } from '../../web/src/core/generate';
import { parseMeta, secondsToFrames } from '../../web/src/core/meta';
import type { SamplerKind } from '../../web/src/core/samplers';
import { sessionModel, type OrtLike } from '../../web/src/worker/ort-model';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const json = (path: string) => JSON.parse(readFileSync(`${REPO}${path}`, 'utf8'));

function relErr(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]) / (1 + Math.abs(b[i])));
  return m;
}

async function checkAgainst(modelDir: string, goldenPath: string, tolerance: number): Promise<number[]> {
  const golden = json(goldenPath);
  expect(golden.format).toBe('tricmotion-golden-pipeline/1');
  const meta = parseMeta(json(`${modelDir}/meta.json`));
  expect(golden.model).toBe(meta.meta.model.name);
  // the page's session options for the "w8" text encoder (web/src/worker/generator.worker.ts)
  const te = await ort.InferenceSession.create(`${REPO}${modelDir}/text_encoder.onnx`, { extra: { session: { disable_quant_qdq: '1' } } } as never);
  const den = await ort.InferenceSession.create(`${REPO}${modelDir}/denoiser.onnx`);
  const model = sessionModel(ort as unknown as OrtLike, meta, te as never, den as never);
  const errors: number[] = [];
  for (const run of golden.runs) {
    let firstX0: Float64Array | null = null;
    const res = await generate(meta, model,
      { ids: golden.ids, frames: secondsToFrames(golden.duration, meta.meta.fps), sampler: run.sampler as SamplerKind, steps: run.steps, guidance: golden.guidance, seed: golden.seed },
      { onStep: (s) => { if (s.i === 0) firstX0 = s.x0; } });
    expect(res.frames, run.sampler).toBe(golden.frames);
    const x0 = (firstX0 as Float64Array | null)!.subarray(0, run.first_x0.length);
    expect(relErr(x0, run.first_x0), `${run.sampler}: x0 of step 0`).toBeLessThan(tolerance);
    const e = relErr(res.joints, run.joints);
    expect(e, `${run.sampler} ${run.steps}: final joints`).toBeLessThan(tolerance);
    errors.push(e);
  }
  await te.release();
  await den.release();
  return errors;
}

describe('TypeScript pipeline on onnxruntime-node vs the Python pipeline', () => {
  it('matches on the stand-in model (dpm 8, ddim 6, ddpm 50) to 1e-5 relative', async () => {
    const errors = await checkAgainst('tests/fixtures/web/standin-model', 'tests/golden/pipeline-standin.json', 1e-5);
    expect(errors).toHaveLength(3);
  });

  it('matches on the guidance-distilled stand-in (one row per step, the scale as an input) to 1e-5 relative', async () => {
    const meta = parseMeta(json('tests/fixtures/web/standin-distilled/meta.json'));
    expect(meta.guidanceInput).toBe(true);
    expect(parseMeta(json('tests/fixtures/web/standin-model/meta.json')).guidanceInput).toBe(false);
    const errors = await checkAgainst('tests/fixtures/web/standin-distilled', 'tests/golden/pipeline-standin-distilled.json', 1e-5);
    expect(errors).toHaveLength(3);
  });

  it('matches on the shipped model when public/models holds one', async () => {
    if (!existsSync(`${REPO}public/models/meta.json`)) {
      expect(process.env.TRICMOTION_REQUIRE_MODEL, 'TRICMOTION_REQUIRE_MODEL=1 but public/models/meta.json is missing').not.toBe('1');
      return;
    }
    expect(existsSync(`${REPO}tests/golden/pipeline-shipped.json`), 'run python -m tricmotion.goldens pipeline public/models tests/golden/pipeline-shipped.json').toBe(true);
    await checkAgainst('public/models', 'tests/golden/pipeline-shipped.json', 1e-4);
  });
});
