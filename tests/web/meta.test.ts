/**
 * The bundle's names on the page's side (web/src/core/meta.ts) against the Python side
 * (python/tricmotion/bundle.py), through tests/golden/bundle-spec.json (python -m tricmotion.goldens bundle).
 */
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { checkDigest } from '../../web/src/core/integrity';
import { SAMPLER_KINDS } from '../../web/src/core/samplers';
import { DENOISER_INPUTS, DENOISER_OUTPUTS, GUIDANCE_INPUT, HASHED_FILES, META_FORMAT, MODEL_FILES, NULL_TEXT, TEXT_INPUTS, modelLine, parseMeta } from '../../web/src/core/meta';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const spec = JSON.parse(readFileSync(`${REPO}tests/golden/bundle-spec.json`, 'utf8'));

describe('the model bundle contract', () => {
  it('names the same files, format, null text and graph roles as tricmotion.bundle', () => {
    expect(META_FORMAT).toBe(spec.format);
    expect([...MODEL_FILES]).toEqual(spec.model_files);
    expect(NULL_TEXT).toBe(spec.null_text);
    expect([...DENOISER_INPUTS]).toEqual(spec.denoiser.inputs);
    expect([...DENOISER_OUTPUTS]).toEqual(spec.denoiser.outputs);
    expect(GUIDANCE_INPUT).toBe(spec.denoiser.guidance_input);
    expect([...TEXT_INPUTS]).toEqual(spec.text_encoder.inputs);
    expect([...SAMPLER_KINDS]).toEqual(spec.samplers);   // what diffusion.sampler may name
  });

  it('accepts the meta.json that tricmotion.bundle built for the fixture, and refuses a missing role', () => {
    const meta = JSON.parse(readFileSync(`${REPO}tests/fixtures/web/meta.json`, 'utf8'));
    expect(parseMeta(meta).frameMultiple).toBe(14);
    delete meta.onnx.denoiser.inputs[spec.denoiser.inputs[5]];
    expect(() => parseMeta(meta)).toThrow(/onnx\.denoiser\.inputs\.frame_mask/);
  });

  it('reads a student\'s guidance_max (the scales it learned) and refuses one out of range or below the default', () => {
    const meta = JSON.parse(readFileSync(`${REPO}tests/fixtures/web/meta.json`, 'utf8'));
    expect(parseMeta(meta).meta.diffusion.guidance_max).toBeUndefined();
    meta.diffusion.guidance = 2;
    meta.diffusion.guidance_max = 4;
    expect(parseMeta(meta).meta.diffusion.guidance_max).toBe(4);
    for (const bad of [0, 11, '4', null]) {
      meta.diffusion.guidance_max = bad;
      expect(() => parseMeta(meta)).toThrow(/diffusion\.guidance_max/);
    }
    meta.diffusion.guidance_max = 1.5;
    expect(() => parseMeta(meta)).toThrow(/must not pass diffusion\.guidance_max/);
  });

  it('refuses a files table that leaves a model file out, naming it (python bundle.read_meta says the same)', async () => {
    const meta = JSON.parse(readFileSync(`${REPO}tests/fixtures/web/standin-model/meta.json`, 'utf8'));
    expect([...HASHED_FILES]).toEqual(spec.model_files.slice(1));
    expect(Object.keys(parseMeta(meta).meta.files ?? {}).sort()).toEqual([...HASHED_FILES].sort());
    const tail = ': it must give the sha256 and size of every model file (denoiser.onnx, text_encoder.onnx, tokenizer.json, '
      + 'tokenizer_config.json), so that none is used unchecked (re-run tricmotion export)';
    expect(() => parseMeta({ ...meta, files: {} })).toThrow(`meta.json: files lacks denoiser.onnx, text_encoder.onnx, tokenizer.json, tokenizer_config.json${tail}`);
    const { 'denoiser.onnx': denoiser, ...rest } = meta.files;
    expect(() => parseMeta({ ...meta, files: rest })).toThrow(`meta.json: files lacks denoiser.onnx${tail}`);
    // the loader's check refuses an unlisted file too, and checks a listed one
    await expect(checkDigest(rest, 'denoiser.onnx', new ArrayBuffer(8))).rejects.toThrow('meta.json: files lacks denoiser.onnx');
    await expect(checkDigest(meta.files, 'denoiser.onnx', new ArrayBuffer(8))).rejects.toThrow(`denoiser.onnx is 8 bytes, meta.json says ${denoiser.bytes}`);
  });

  it('refuses a skeleton parent that is not a number (true would read as joint 1)', () => {
    const meta = JSON.parse(readFileSync(`${REPO}tests/fixtures/web/meta.json`, 'utf8'));
    for (const bad of [true, '0', null]) {
      meta.skeleton.parents[3] = bad;
      expect(() => parseMeta(meta)).toThrow(`meta.json: skeleton is invalid: skeleton.parents[3] = ${JSON.stringify(bad)} (joint spine1)`);
    }
  });
});

interface MetaCase { name: string; edits: { path: (string | number)[]; value?: unknown; delete?: boolean }[]; refused: boolean; subject: string | null }
const cases = JSON.parse(readFileSync(`${REPO}tests/golden/meta-cases.json`, 'utf8'));
const base = JSON.parse(readFileSync(`${REPO}${cases.base}`, 'utf8'));

/** `meta` with the case's edits made (a deep copy), as python -m tricmotion.goldens meta applies them. */
function edited(meta: unknown, c: MetaCase): Record<string, unknown> {
  const out = structuredClone(meta) as Record<string, unknown>;
  for (const e of c.edits) {
    const where = e.path.slice(0, -1).reduce<any>((node, key) => node[key], out);   // eslint-disable-line @typescript-eslint/no-explicit-any
    const last = e.path[e.path.length - 1];
    if (e.delete) delete where[last]; else where[last] = e.value;
  }
  return out;
}

describe('meta.json cases against Python (tests/golden/meta-cases.json, bundle.read_meta)', () => {
  it('has the cases of the integrity holes', () => {
    expect(cases.cases.filter((c: MetaCase) => c.refused).length).toBeGreaterThanOrEqual(10);
  });
  for (const c of cases.cases as MetaCase[]) {
    it(`${c.refused ? 'refuses' : 'reads'} ${c.name}`, () => {
      const meta = edited(base, c);
      if (c.refused) expect(() => parseMeta(meta)).toThrow(c.subject as string);
      else expect(() => parseMeta(meta)).not.toThrow();
    });
  }
});

describe('the model line under the controls (modelLine)', () => {
  const shipped = JSON.parse(readFileSync(`${REPO}public/models/meta.json`, 'utf8'));
  it('says how the shipped student was made, from its meta.json: steps, config and teacher', () => {
    const line = modelLine(shipped);
    const p = shipped.provenance;
    expect(p.teacher).toBeTypeOf('string');
    expect(line).toContain(`a student distilled in ${p.train_steps.toLocaleString('en-US')} steps (config “${p.config}”) from the teacher ${p.teacher}`);
    expect(line).toMatch(new RegExp(`^Model “${shipped.model.name}” · ${shipped.model.blocks} blocks`));
    expect(line).not.toMatch(/\d training steps/);   // a student's steps are not its training's
  });

  it('follows meta.json, not a fixed text: a model without a teacher, another step count', () => {
    const guided = { ...shipped, provenance: { ...shipped.provenance, train_steps: 11000, teacher: undefined, config: 'demo' } };
    expect(modelLine(guided)).toContain('· 11,000 training steps (config “demo”) ·');
    const bare = { ...shipped, provenance: { ...shipped.provenance, train_steps: 0, teacher: undefined, config: undefined } };
    expect(modelLine(bare)).toContain('· 0 training steps · data');
  });
});
