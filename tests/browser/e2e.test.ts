/**
 * End-to-end test of the built page (dist/) in headless Chromium.
 *
 * 1. The example clip (public/intro.json, made by the shipped model): it plays, the canvas is not blank, link settings and bad input give messages,
 *    the exports download; a missing model says so.
 * 2. The stand-in model (tests/fixtures/web/standin-model: untrained ONNX graphs with the real I/O
 *    contract): generation on WASM through the worker, progress, the S-Fus view, cancel, truncation,
 *    corrupt files, a worker crash; then WebGPU on SwiftShader against WASM.
 * 3. The shipped model (public/models, copied into dist/models by the build): generation on WASM.
 *    It runs when public/models/meta.json exists, and FAILS when TRICMOTION_REQUIRE_MODEL=1 and the
 *    files are missing (CI sets that once a model is shipped).
 * Every page opens as a first visit: no service worker (browser.ts blocks it) and no cached model
 * files; tests/browser/offline.test.ts covers the download progress and the caches.
 * Screenshots go to test-artifacts/.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileStem } from '../../web/src/core/filename';
import { MODEL_FILES } from '../../web/src/core/meta';
import { fileURLToPath } from 'node:url';
import type { Page } from 'playwright-core';
import { WEBGPU_FLAGS, launch, type Browser } from './browser';
import { serve, type StaticServer } from './server';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const DIST = `${REPO}dist-test`; // npm run build:test: the page with its test hooks
const ARTIFACTS = `${REPO}test-artifacts`;
const INTRO = JSON.parse(readFileSync(`${REPO}public/intro.json`, 'utf8'));
const INTRO_FRAMES: number = INTRO.frames;
const INTRO_TITLE: string = INTRO.title;
const STANDIN = [`${REPO}tests/fixtures/web/standin-model`, `${REPO}tests/fixtures/web/minilm-tokenizer`];
const SHIPPED = `${REPO}public/models`;
const REQUIRE_MODEL = process.env.TRICMOTION_REQUIRE_MODEL === '1';
const HAVE_MODEL = existsSync(`${SHIPPED}/meta.json`);

let server: StaticServer;
let standin: StaticServer;
let browser: Browser;

beforeAll(async () => {
  if (!existsSync(`${DIST}/index.html`)) throw new Error('dist-test/index.html is missing: run `npm run build:test` first (npm run test:browser does)');
  mkdirSync(ARTIFACTS, { recursive: true });
  server = await serve(DIST);
  standin = await serve(DIST, { '/models/': STANDIN });
  browser = await launch();
});

afterAll(async () => {
  await browser?.close();
  await server?.close();
  await standin?.close();
});

/** Mean and variance of the canvas luminance (0-255), read through a 2D canvas. */
async function canvasStats(page: Page): Promise<{ mean: number; variance: number; width: number }> {
  return page.evaluate(() => {
    const src = document.getElementById('viewer') as HTMLCanvasElement;
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const ctx = c.getContext('2d')!;
    ctx.drawImage(src, 0, 0);
    const px = ctx.getImageData(0, 0, c.width, c.height).data;
    let sum = 0; let sum2 = 0; const n = px.length / 4;
    for (let i = 0; i < px.length; i += 4) {
      const y = 0.299 * px[i] + 0.587 * px[i + 1] + 0.114 * px[i + 2];
      sum += y; sum2 += y * y;
    }
    const mean = sum / n;
    return { mean, variance: sum2 / n - mean * mean, width: c.width };
  });
}

/** Forget the model files this browser keeps for `on` (Cache Storage, core/model-cache.ts): each page
 * opens as a first visit, so an intercepted model file is the one read (tests/browser/offline.test.ts
 * covers the cache). */
async function clearModelCache(page: Page, on: StaticServer): Promise<void> {
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Storage.clearDataForOrigin', { origin: new URL(on.url).origin, storageTypes: 'cache_storage' });
  await cdp.detach();
}

async function openPage(hash = '', on: StaticServer = server, b: Browser = browser, setup?: (p: Page) => Promise<unknown>): Promise<{ page: Page; errors: string[] }> {
  const page = await b.context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await clearModelCache(page, on);
  if (setup) await setup(page);
  await page.goto(`${on.url}${hash}`);
  await page.waitForFunction(() => (window as any).tricmotion?.viewer?.clip != null, null, { timeout: 30_000 });
  return { page, errors };
}

async function downloadOf(page: Page, button: string, timeout = 30_000): Promise<{ name: string; body: Buffer }> {
  const [download] = await Promise.all([page.waitForEvent('download', { timeout }), page.click(button)]);
  const stream = await download.createReadStream();
  const parts: Buffer[] = [];
  for await (const chunk of stream) parts.push(chunk as Buffer);
  return { name: download.suggestedFilename(), body: Buffer.concat(parts) };
}

describe('page with the example motion', () => {
  it('plays the example clip on a non-blank canvas', async () => {
    const { page, errors } = await openPage();
    const frames = await page.evaluate(() => (window as any).tricmotion.viewer.clip.frames);
    expect(frames).toBe(INTRO_FRAMES);
    const f0 = await page.evaluate(() => (window as any).tricmotion.viewer.playback.position);
    await page.waitForTimeout(1500);
    const f1 = await page.evaluate(() => (window as any).tricmotion.viewer.playback.position);
    expect(f1).not.toBe(f0);
    const stats = await canvasStats(page);
    expect(stats.width).toBeGreaterThan(100);
    expect(stats.variance).toBeGreaterThan(20);
    await page.screenshot({ path: `${ARTIFACTS}/fixture.png` });
    expect(errors).toEqual([]);
    await page.close();
  });

  it('applies settings from the link and reports odd ones', async () => {
    const { page } = await openPage('#prompt=a%20person%20jumps&sampler=ddim&steps=500&seed=7');
    expect(await page.inputValue('#prompt')).toBe('a person jumps');
    expect(await page.inputValue('#sampler')).toBe('ddim');
    expect(await page.inputValue('#seed')).toBe('7');
    expect(await page.inputValue('#steps')).toBe('50');
    await expect.poll(() => page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/steps="500" is outside 1-50; using 50\./)]);
    await page.close();
  });

  it('refuses an empty prompt with a message', async () => {
    const { page } = await openPage('#prompt=');
    await page.click('#generate');
    await expect.poll(() => page.locator('#notices li.error').allTextContents()).toContainEqual(expect.stringMatching(/prompt is empty/));
    await page.close();
  });

  it('exports BVH, GLB, JSON, PNG and WebM of the shown clip', async () => {
    const { page } = await openPage();
    const bvh = await downloadOf(page, '#export-bvh');
    expect(bvh.name).toBe(`${fileStem(INTRO_TITLE, ['example', `${(INTRO_FRAMES / 20).toFixed(1)}s`])}.bvh`);
    expect(bvh.name).not.toMatch(/-\.bvh$/);
    expect(bvh.body.toString('utf8')).toMatch(new RegExp(`^HIERARCHY\nROOT pelvis\n[\\s\\S]*MOTION\nFrames: ${INTRO_FRAMES}\n`));
    const glb = await downloadOf(page, '#export-glb');
    expect(glb.name).toMatch(/\.glb$/);
    expect(glb.body.subarray(0, 4).toString('ascii')).toBe('glTF');
    expect(JSON.parse(glb.body.subarray(20, 20 + glb.body.readUInt32LE(12)).toString('utf8')).animations).toHaveLength(1);
    const json = await downloadOf(page, '#export-json');
    const parsed = JSON.parse(json.body.toString('utf8'));
    expect(parsed.joints).toHaveLength(INTRO_FRAMES);
    expect(parsed.joints[0]).toHaveLength(22);
    const png = await downloadOf(page, '#export-png');
    expect(png.body.subarray(1, 4).toString('ascii')).toBe('PNG');
    expect(png.body.length).toBeGreaterThan(10_000);
    const webm = await downloadOf(page, '#export-webm', 60_000);
    expect(webm.body.subarray(0, 4).toString('hex')).toBe('1a45dfa3'); // EBML header
    expect(webm.body.length).toBeGreaterThan(10_000);
    await page.close();
  });

  it('says clearly that no model is there', async () => {
    const { page } = await openPage('', server, browser, (p) => p.route('**/models/meta.json', (r) => r.fulfill({ status: 404, body: 'not found' })));
    await expect.poll(() => page.locator('#notices li.error').allTextContents(), { timeout: 20_000 }).toEqual([expect.stringMatching(/No model: meta.json is missing.*tricmotion export/)]);
    await page.click('#generate');
    await expect.poll(() => page.locator('#notices li.error').allTextContents()).toEqual([expect.stringMatching(/Cannot generate: No model/)]);
    await page.close();
  });
});

/** Generate with the page's controls; resolves with what the app holds afterwards. `loadTimeout`:
 * how long the model may take to load (WebGPU on SwiftShader takes about a minute on a 2-core AMD EPYC). */
async function generateOn(page: Page, timeout = 120_000, loadTimeout = 60_000) {
  await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: loadTimeout });
  await page.click('#generate');
  await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout });
  return page.evaluate(() => {
    const app = (window as any).tricmotion;
    const clip = app.viewer.clip;
    return {
      frames: clip.frames,
      joints: Array.from(clip.joints as Float32Array),
      finite: (Array.from(clip.joints) as number[]).every(Number.isFinite),
      sfusFilled: app.sfus.history?.filled ?? 0,
      sfusTotal: app.sfus.history?.totalSteps ?? 0,
      backend: app.model.backend,
      status: document.getElementById('status')!.textContent,
      errors: Array.from(document.querySelectorAll('#notices li.error')).map((li) => li.textContent),
    };
  });
}

function maxAbsDiff(a: number[], b: number[]): number {
  expect(a.length).toBe(b.length);
  return a.reduce((m, v, i) => Math.max(m, Math.abs(v - b[i])), 0);
}

describe('generation with the stand-in model (untrained test graphs, real I/O contract)', () => {
  it('on software WebGL the stage draws only new previews, at most one per half second, while the model samples, and plays again after', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20walks&duration=3&sampler=dpm&steps=10&seed=5&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    await page.evaluate(() => {
      const app = (window as any).tricmotion;
      const w = window as any;
      w.draws = { renders: 0, during: 0, idleTicks: 0, idleDraws: 0, after: 0 };
      const render = app.viewer.stage.render.bind(app.viewer.stage);
      app.viewer.stage.render = () => { w.draws.renders += 1; w.draws[app.job ? 'during' : 'after'] += 1; render(); };
      const tick = app.tick.bind(app);
      app.tick = (dt: number) => {   // a frame of a running job with no new step: nothing to draw
        const idle = app.job !== null && app.preview === null;
        const before = w.draws.renders;
        tick(dt);
        if (idle) { w.draws.idleTicks += 1; w.draws.idleDraws += w.draws.renders - before; }
      };
    });
    const clicked = Date.now();
    await page.click('#generate');
    await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 120_000 });
    const jobMs = Date.now() - clicked;   // at least the job's own time
    const after = await page.evaluate(() => (window as any).draws.after);
    await page.waitForTimeout(600);
    const draws = await page.evaluate(() => (window as any).draws);
    expect(await page.evaluate(() => (window as any).tricmotion.viewer.stage.software)).toBe(true);
    expect(draws.idleTicks).toBeGreaterThan(0);   // frames passed between the click and the steps
    expect(draws.idleDraws).toBe(0);
    expect(draws.during).toBeLessThanOrEqual(Math.floor(jobMs / 500) + 1);   // SOFTWARE_PREVIEW_MS apart
    expect(draws.after - after).toBeGreaterThan(3);   // playback draws again
    expect(errors).toEqual([]);
  });

  it('generates on WASM in the worker: frames, finite joints, S-Fus data, live canvas', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20walks&duration=3&sampler=dpm&steps=8&seed=5&backend=wasm', standin);
    const r = await generateOn(page);
    expect(r.errors).toEqual([]);
    expect(r.backend).toBe('wasm');
    expect(r.frames).toBe(60);
    expect(r.joints).toHaveLength(60 * 22 * 3);
    expect(r.finite).toBe(true);
    expect([r.sfusFilled, r.sfusTotal]).toEqual([8, 8]);
    expect(await page.locator('#backend-badge').textContent()).toMatch(/Backend: WASM/);
    // headless Chromium draws WebGL with SwiftShader: the stage drops shadows and MSAA, and says so
    const gl = await page.evaluate(() => { const s = (window as any).tricmotion.viewer.stage; return { software: s.software, shadows: s.renderer.shadowMap.enabled }; });
    expect(gl).toEqual({ software: true, shadows: false });
    expect(await page.locator('#backend-badge').textContent()).toMatch(/3D drawn in software \(no GPU driver\): shadows and smoothing off/);
    // pick a heatmap cell: the joints take S-Fus colours and the legend says so
    const box = (await page.locator('#sfus-heatmap').boundingBox())!;
    await page.mouse.click(box.x + box.width * 0.5, box.y + box.height * 0.3);
    await expect.poll(() => page.locator('#joint-legend').isVisible()).toBe(true);
    expect(await page.locator('#sfus-caption').textContent()).toMatch(/^Step \d+\/8 \(t = \d+\), block \d: temporal/);
    // the joints are put on the clip's own range: the legend names the branch and the two ends, the
    // palest and the most coloured joint are far apart (the old mix colour kept them within 0.1)
    const legend = (await page.locator('#joint-legend').textContent())!;
    expect(legend).toMatch(/coloured by their (temporal|spatial|frequency) weight at step \d+, block \d/);
    const [lo, hi] = (await page.locator('#joint-legend .scale-bar').textContent())!.match(/\d\.\d{3}/g)!.map(Number);
    expect(hi).toBeGreaterThan(lo);
    const spread = await page.evaluate(() => {
      const joints = (window as any).tricmotion.viewer.skeleton.joints as { material: { color: { r: number; g: number; b: number } } }[];
      const c = joints.map((j) => j.material.color);
      let most = 0;
      for (const a of c) for (const b of c) most = Math.max(most, Math.hypot(a.r - b.r, a.g - b.g, a.b - b.b));
      return most;
    });
    expect(spread).toBeGreaterThan(0.3);
    // the terms and the note explain themselves, with the paper's section
    expect(await page.locator('#sfus-terms').textContent()).toMatch(/block.*step.*t.*α.*temporal.*spatial.*frequency/s);
    await page.click('#sfus-help summary');
    expect(await page.locator('#sfus-help-body').isVisible()).toBe(true);
    expect(await page.locator('#sfus-paper').textContent()).toMatch(/TriC-Motion paper, Sec\. 3\.3.*S-Fus/);
    await page.click('#sfus-help summary');   // closed again: it lies over the player bar
    expect(await page.locator('#sfus-help-body').isVisible()).toBe(false);
    expect((await canvasStats(page)).variance).toBeGreaterThan(20);
    await page.screenshot({ path: `${ARTIFACTS}/standin-wasm.png` });
    // the files are named by the prompt's words and the length; the "saved" line goes with the next run
    const bvh = await downloadOf(page, '#export-bvh');
    expect(bvh.name).toBe('a-person-walks-3.0s.bvh');
    expect(await page.locator('#notices li.info').allTextContents()).toEqual([expect.stringMatching(/^BVH saved/)]);
    // the same link gives the same motion
    const again = await generateOn(page);
    expect(await page.locator('#notices li').allTextContents()).toEqual([]);
    expect(maxAbsDiff(again.joints, r.joints)).toBe(0);
    expect(errors).toEqual([]);
    await page.close();
  });

  it('plants and locks the feet by default; the box redraws the clip unplanted (a whole-body shift in X and Z but the legs below the hips, whose bones keep their lengths) and back', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20walks&duration=3&sampler=dpm&steps=8&seed=5&backend=wasm', standin);
    const planted = await generateOn(page);
    const shown = () => page.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array));
    await page.uncheck('#plant-feet');
    expect(await page.evaluate(() => location.hash)).toMatch(/[#&]plant=0(&|$)/);   // the link says so
    const free = await shown();
    expect(maxAbsDiff(free, planted.joints)).toBeGreaterThan(1e-3);   // the stand-in's feet do slide
    const locked = new Set([4, 5, 7, 8, 10, 11]);                       // knees, ankles, toes: lockFeet's leg IK
    const bone = (joints: ArrayLike<number>, f: number, p: number, q: number) =>
      Math.hypot(...[0, 1, 2].map((a) => joints[(f * 22 + p) * 3 + a] - joints[(f * 22 + q) * 3 + a]));
    for (let f = 0; f < planted.frames; f++) {
      for (let j = 0; j < 22; j++)
        for (let a = 0; a < 3; a++) {
          if (locked.has(j)) continue;
          const shift = (k: number) => free[(f * 22 + k) * 3 + a] - planted.joints[(f * 22 + k) * 3 + a];
          expect(Math.abs(shift(j) - (a === 1 ? 0 : shift(0)))).toBeLessThan(1e-5);
        }
      for (const [p, q] of [[1, 4], [4, 7], [7, 10], [2, 5], [5, 8], [8, 11]])
        expect(Math.abs(bone(free, f, p, q) - bone(planted.joints, f, p, q))).toBeLessThan(1e-5);
    }
    // the worker makes the same unplanted clip; the box back on gives the planted one again
    const again = await generateOn(page);
    expect(maxAbsDiff(again.joints, free)).toBeLessThan(1e-6);
    await page.check('#plant-feet');
    expect(maxAbsDiff(await shown(), planted.joints)).toBeLessThan(1e-6);
    expect(await page.evaluate(() => location.hash)).toMatch(/[#&]plant=1(&|$)/);
    // a link that says plant=0, edited in place, redraws the shown clip unplanted
    await page.evaluate(() => { location.hash = location.hash.replace('plant=1', 'plant=0'); });
    await page.waitForFunction(() => !(document.getElementById('plant-feet') as HTMLInputElement).checked);
    expect(maxAbsDiff(await shown(), free)).toBeLessThan(1e-6);
    expect(errors).toEqual([]);
    await page.close();
  });

  it('opens a link with plant=0 with the box off, and makes the clip unplanted', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20walks&duration=3&sampler=dpm&steps=8&seed=5&backend=wasm&plant=0', standin);
    expect(await page.isChecked('#plant-feet')).toBe(false);
    const free = await generateOn(page);
    await page.check('#plant-feet');
    const planted = await page.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array));
    expect(maxAbsDiff(free.joints, planted)).toBeGreaterThan(1e-3);
    expect(errors).toEqual([]);
    await page.close();
  });

  it('cancels, and generates again afterwards', async () => {
    const { page } = await openPage('#sampler=ddpm&backend=wasm&duration=9.8', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    // Cancel takes effect at once (the page does not wait for the worker's step to end)
    const atOnce = await page.evaluate(() => {
      const app = (window as any).tricmotion;
      app.generate();
      const running = app.job !== null;
      app.cancel();
      return { running, job: app.job, status: document.getElementById('status')!.textContent, generate: (document.getElementById('generate') as HTMLButtonElement).disabled };
    });
    expect(atOnce).toEqual({ running: true, job: null, status: 'Cancelled.', generate: false });
    expect(await page.isEnabled('#generate')).toBe(true);
    const r = await generateOn(page);
    expect(r.frames).toBe(196);
    expect(r.sfusFilled).toBe(50);
    // cancelled after its preview has shown a few steps: the clip from before is shown again, not the preview
    const shown = () => page.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array));
    const before = await shown();
    await page.fill('#seed', '9');
    await page.evaluate(() => {
      const app = (window as any).tricmotion;
      app.generate();
      const watch = () => {   // cancel once the stage shows a step's x0 estimate (previews are drawn at a displayed frame)
        const title = app.viewer.clip.title as string;
        if (/x0 estimate/.test(title)) { (window as any).previewTitle = title; app.cancel(); }
        else if (app.job) requestAnimationFrame(watch);
      };
      requestAnimationFrame(watch);
    });
    await page.waitForFunction(() => document.getElementById('status')!.textContent === 'Cancelled.', null, { timeout: 60_000 });
    expect(await page.evaluate(() => (window as any).previewTitle)).toMatch(/x0 estimate/);   // the preview was on screen
    expect(maxAbsDiff(await shown(), before)).toBe(0);
    expect(await page.evaluate(() => (window as any).tricmotion.viewer.clip.title)).not.toMatch(/x0 estimate/);
    await page.close();
  });

  it('queues a click made while the model loads and runs it once the model is ready', async () => {
    const { page, errors } = await openPage('#steps=3&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    const atClick = await page.evaluate(() => {
      const app = (window as any).tricmotion;
      app.loadModel();   // what choosing another backend does: the sessions are made again
      app.generate();
      return { state: app.model.state, queued: app.queued, notice: document.querySelector('#notices li.info')?.textContent ?? null };
    });
    expect(atClick).toEqual({ state: 'loading', queued: true, notice: expect.stringMatching(/^Queued: “a person walks forward and waves with the right hand” is made as soon as the model has loaded\./) });
    await page.waitForFunction(() => /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 60_000 });
    expect(await page.evaluate(() => (window as any).tricmotion.queued)).toBe(false);
    expect(await page.locator('#notices li').allTextContents()).toEqual([]);
    // a preview is put on the stage at a displayed frame, once per step that came since the last frame
    // (none when the steps and the finished clip came in one burst), never again for the same step
    const previews = await page.evaluate(() => performance.getEntriesByName('tricmotion:page:preview').length);
    expect(previews).toBeLessThanOrEqual(3);
    expect(await page.evaluate(() => (window as any).tricmotion.viewer.clip.title)).not.toMatch(/x0 estimate/);
    expect(errors).toEqual([]);
    await page.close();
  });

  it('samples a few-step student with its own sampler and steps unless the link names others', async () => {
    const dir = mkdtempSync(join(tmpdir(), 'tricmotion-fewstep-'));
    const meta = JSON.parse(readFileSync(`${STANDIN[0]}/meta.json`, 'utf8'));
    meta.diffusion.sampler = 'ddim';      // what `tricmotion export` writes for train.fewstep (4, 10)
    meta.diffusion.sampler_steps = 4;
    writeFileSync(join(dir, 'meta.json'), JSON.stringify(meta));
    const few = await serve(DIST, { '/models/': [dir, ...STANDIN] });
    try {
      const { page, errors } = await openPage('#backend=wasm&duration=2', few);
      const r = await generateOn(page);
      expect(await page.evaluate(() => [(document.getElementById('sampler') as HTMLSelectElement).value, (document.getElementById('steps') as HTMLInputElement).value])).toEqual(['ddim', '4']);
      expect(r.sfusTotal).toBe(4);
      expect(await page.evaluate(() => (window as any).tricmotion.viewer.clip.title)).toMatch(/DDIM 4 steps/);
      // the 10-step path is one setting away: DPM-Solver++ starts at its 10 steps, the model's DDIM at its 4
      const form = () => page.evaluate(() => [(document.getElementById('sampler') as HTMLSelectElement).value, (document.getElementById('steps') as HTMLInputElement).value]);
      await page.selectOption('#sampler', 'dpm');
      expect(await form()).toEqual(['dpm', '10']);
      await page.selectOption('#sampler', 'ddim');
      expect(await form()).toEqual(['ddim', '4']);
      await page.fill('#steps', '6');   // a count the user typed stays
      await page.selectOption('#sampler', 'dpm');
      expect(await form()).toEqual(['dpm', '6']);
      expect(errors).toEqual([]);
      await page.close();
      const linked = await openPage('#backend=wasm&duration=2&sampler=dpm&steps=10', few);   // a link's own choice stays
      expect((await generateOn(linked.page)).sfusTotal).toBe(10);
      await linked.page.close();
    } finally {
      await few.close();
      rmSync(dir, { recursive: true, force: true });
    }
  });

  it('truncates a prompt over the token limit and says so', async () => {
    const long = encodeURIComponent('a person walks forward and then '.repeat(20));
    const { page } = await openPage(`#prompt=${long}&steps=2&backend=wasm`, standin);
    const r = await generateOn(page);
    expect(r.finite).toBe(true);
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/has 1\d\d tokens; the model reads only the first 77/)]);
    await page.close();
  });

  it('says when a prompt has no English word, and still generates; a paste past 2000 characters is cut and said', async () => {
    const { page } = await openPage(`#prompt=${encodeURIComponent('😀🕺💃')}&steps=2&backend=wasm`, standin);
    const r = await generateOn(page);
    expect(r.finite).toBe(true);
    expect(r.status).toMatch(/^Done/);
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/no English word the model knows.*Generated anyway/)]);
    // Japanese too; one English word takes the notice away
    for (const [prompt, warned] of [['人が歩く', true], ['a person walks 走る', false]] as const) {
      await page.fill('#prompt', prompt);
      await generateOn(page);
      expect(await page.locator('#notices li.warn', { hasText: 'no English word' }).count(), prompt).toBe(warned ? 1 : 0);
    }
    // the issue's 5,439-character paste: cut to 2000 with a notice at once, before any run
    await page.fill('#prompt', '');
    await page.locator('#prompt').focus();
    await page.keyboard.insertText('a person walks forward and then '.repeat(170).slice(0, 5439));
    expect((await page.inputValue('#prompt')).length).toBe(2000);
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/cut to 2000 characters, the most the page takes: the last 3439 characters were left out/)]);
    const cut = await generateOn(page);   // then the token limit says its part; the cut stays said
    expect(cut.finite).toBe(true);
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual([
      expect.stringMatching(/cut to 2000 characters/), expect.stringMatching(/tokens; the model reads only the first 77/)]);
    // an edit that fits takes the cut notice away
    await page.fill('#prompt', 'a person walks');
    expect(await page.locator('#notices li.warn', { hasText: 'cut to 2000' }).count()).toBe(0);
    await page.close();
  });

  it('Follow keeps a fast run in a circle in view over the whole clip', async () => {
    const { page } = await openPage('#prompt=a%20person%20runs&duration=2&steps=2&backend=wasm', standin);
    await generateOn(page);
    // the clip's first pose carried round a 5 m circle at 6 m/s for 9.8 s, played at 2x
    const most = await page.evaluate(async () => {
      const app = (window as any).tricmotion;
      const clip = app.viewer.clip;
      const J = clip.skeleton.parents.length, frames = 196, fps = clip.fps;
      const joints = new Float32Array(frames * J * 3);
      for (let f = 0; f < frames; f++) {
        const a = (6 * f / fps) / 5;
        const [cx, cz] = [5 * Math.cos(a) - 5, 5 * Math.sin(a)];
        for (let j = 0; j < J; j++) {
          joints[(f * J + j) * 3] = clip.joints[j * 3] - clip.joints[0] + cx;
          joints[(f * J + j) * 3 + 1] = clip.joints[j * 3 + 1];
          joints[(f * J + j) * 3 + 2] = clip.joints[j * 3 + 2] - clip.joints[2] + cz;
        }
      }
      app.viewer.setClip({ ...clip, joints, frames, title: 'a run in a circle' });
      app.viewer.playback = { ...app.viewer.playback, speed: 2, playing: true, loop: false };
      const { camera } = app.viewer.stage;
      const root = camera.position.clone();
      let worst = 0;
      while (app.viewer.playback.playing) {
        await new Promise((r) => setTimeout(r, 50));
        const f = app.viewer.frame;
        root.set(joints[f * J * 3], joints[f * J * 3 + 1], joints[f * J * 3 + 2]).project(camera);
        worst = Math.max(worst, Math.abs(root.x), Math.abs(root.y));
      }
      return worst;
    });
    expect(most).toBeLessThan(0.8);   // the root never nears the picture's edge (1)
    await page.close();
  });

  it('reports corrupt model files by name', async () => {
    const cases: [string, string | Buffer, RegExp][] = [
      ['**/models/meta.json', '{"format": "tricmotion-web-model/1", "model": 3', /meta.json is not valid JSON/],
      ['**/models/denoiser.onnx', Buffer.from('this is not an onnx file'), /denoiser.onnx is 24 bytes, meta.json says \d+/],
      // fetched side by side with the models: its error is the one shown
      ['**/models/tokenizer.json', Buffer.from('{}'), /tokenizer.json is 2 bytes, meta.json says \d+/],
    ];
    for (const [url, body, want] of cases) {
      const { page, errors } = await openPage('#backend=wasm', standin, browser, (p) => p.route(url, (r) => r.fulfill({ status: 200, body, contentType: 'application/octet-stream' })));
      await expect.poll(() => page.locator('#notices li.error').allTextContents(), { timeout: 30_000 }).toEqual([expect.stringMatching(want)]);
      expect(await page.locator('#notices li.error').textContent()).toMatch(/model files are broken/);
      expect(errors).toEqual([]);
      await page.close();
    }
  });

  it('survives a worker crash: restarts the worker, stays usable', async () => {
    const { page } = await openPage('#steps=3&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    await page.evaluate(() => (window as any).tricmotion.client.crashForTest());
    await expect.poll(() => page.locator('#notices li.error').allTextContents(), { timeout: 20_000 }).toEqual([expect.stringMatching(/generator crashed .* was restarted/)]);
    const r = await generateOn(page);
    expect(r.finite).toBe(true);
    await page.close();
  });
});

/** Click an edit button; resolves with the motion shown afterwards and the run's timing. */
async function editOn(page: Page, button: string, timeout = 240_000) {
  await page.click(button);
  await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done|failed/.test(document.getElementById('status')!.textContent!), null, { timeout });
  return page.evaluate(() => {
    const app = (window as any).tricmotion;
    return {
      frames: app.viewer.clip.frames as number,
      joints: Array.from(app.viewer.clip.joints as Float32Array),
      lastRun: app.lastRun,
      status: document.getElementById('status')!.textContent,
      errors: Array.from(document.querySelectorAll('#notices li.error')).map((li) => li.textContent),
      sfusFilled: app.sfus.history?.filled ?? 0,
    };
  });
}

/** Largest change of the given joints over frames [0, frames) between two (frames, 22, 3) motions. */
function keptDiff(a: number[], b: number[], frames: number, joints: readonly number[] = Array.from({ length: 22 }, (_, j) => j)): number {
  let m = 0;
  for (let f = 0; f < frames; f++) for (const j of joints) for (let k = 0; k < 3; k++) m = Math.max(m, Math.abs(a[(f * 22 + j) * 3 + k] - b[(f * 22 + j) * 3 + k]));
  return m;
}

const LOWER_BODY = [0, 1, 2, 4, 5, 7, 8, 10, 11]; // body_parts.json "lower" in the t2m joint order

describe('edits with the stand-in model', () => {
  it('extends a clip twice, regenerates its upper body, exports the whole chain; kept frames and joints unchanged; the link remakes it', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20walks%20forward&duration=3&sampler=dpm&steps=4&seed=5&backend=wasm', standin);
    const base = await generateOn(page);
    expect(base.frames).toBe(60);
    await page.fill('#prompt', 'a person turns left');
    await page.fill('#extend-seconds', '4');
    const e1 = await editOn(page, '#edit-extend');
    expect(e1.errors).toEqual([]);
    expect(e1.frames).toBe(140);
    expect(keptDiff(e1.joints, base.joints, 60)).toBeLessThan(1e-4);
    // the Plant feet box off and on again shows the same chain (its planted joints: the kept feet stay kept)
    await page.uncheck('#plant-feet');
    await page.check('#plant-feet');
    expect(maxAbsDiff(await page.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array)), e1.joints)).toBe(0);
    await page.fill('#prompt', 'a person sits down');
    await page.fill('#extend-seconds', '7.8');
    const e2 = await editOn(page, '#edit-extend');
    expect(e2.frames).toBe(296);   // past 9.8 s
    expect(keptDiff(e2.joints, e1.joints, 140)).toBeLessThan(1e-4);
    await page.fill('#prompt', 'a person waves with both hands');
    await page.selectOption('#edit-part', 'upper');
    const e3 = await editOn(page, '#edit-part-run');
    expect(e3.frames).toBe(296);
    expect(e3.lastRun.windows).toBe(2);
    expect(e3.sfusFilled).toBe(4);   // the S-Fus view follows the edit's windows
    expect(keptDiff(e3.joints, e2.joints, 296, LOWER_BODY)).toBeLessThan(1e-4);
    expect(keptDiff(e3.joints, e2.joints, 296)).toBeGreaterThan(1e-3);   // the upper body did change
    console.log(`[edit timing, stand-in model, WASM] extend 3->7 s: ${e1.lastRun.waitedMs.toFixed(0)} ms · extend 7->14.8 s: ${e2.lastRun.waitedMs.toFixed(0)} ms · ` +
      `upper body of 14.8 s (2 windows): ${e3.lastRun.waitedMs.toFixed(0)} ms (click to clip; model ${e3.lastRun.modelMs.toFixed(0)} ms)`);
    expect(await page.locator('#chain-info').textContent()).toMatch(/Chain: 4 segments, 14.8 s/);
    const bvh = await downloadOf(page, '#export-bvh');
    expect(bvh.name).toBe('a-person-walks-forward-part-upper-14.8s.bvh');   // the generation's prompt, the last edit, the length
    expect(bvh.body.toString('utf8')).toMatch(/\nMOTION\nFrames: 296\n/);
    const json = JSON.parse((await downloadOf(page, '#export-json')).body.toString('utf8'));
    expect(json.joints).toHaveLength(296);
    const glb = await downloadOf(page, '#export-glb');
    expect(JSON.parse(glb.body.subarray(20, 20 + glb.body.readUInt32LE(12)).toString('utf8')).asset.extras.frames).toBe(296);
    // the link lists the chain; opening it and remaking the chain gives the same motion
    const hash = await page.evaluate(() => location.hash);
    expect(new URLSearchParams(hash.slice(1)).getAll('seg').map((v) => v.split('~')[0])).toEqual(['gen', 'extend', 'extend', 'part']);
    const { page: again } = await openPage(hash, standin);
    await again.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    expect(await again.locator('#chain-info').textContent()).toMatch(/link holds a chain of 4 segments \(14.8 s\)/);
    // the message area (in sight at any size) offers the remake too; the button with the edits is the same
    expect(await again.locator('#notices li[data-key="link-chain"]').textContent()).toMatch(/^This link holds a chain of 4 segments \(14\.8 s\)\. Remake the chain/);
    expect(await again.isVisible('#chain-replay')).toBe(true);
    await again.click('#notices li[data-key="link-chain"] button.action');
    expect(await again.locator('#notices li[data-key="link-chain"]').count()).toBe(0);
    await again.waitForFunction(() => (window as any).tricmotion.job === null && (window as any).tricmotion.chain?.segments.length === 4, null, { timeout: 480_000 });
    const remade = await again.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array));
    expect(maxAbsDiff(remade, e3.joints)).toBe(0);
    const segs = (h: string) => new URLSearchParams(h.slice(1)).getAll('seg');
    expect(segs(await again.evaluate(() => location.hash))).toEqual(segs(hash));
    await again.close();
    expect(errors).toEqual([]);
    await page.close();
  });

  it('says clearly why an edit cannot run: no motion, empty range, range past the clip, nothing to add, too many segments, too long', async () => {
    const { page } = await openPage('#prompt=a%20person%20jumps&duration=2&steps=2&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    const refusal = async (button: string) => {
      await page.click(button);
      await expect.poll(() => page.locator('#notices li.error').allTextContents()).toHaveLength(1);
      expect(await page.evaluate(() => (window as any).tricmotion.job)).toBe(null);
      return (await page.locator('#notices li.error').allTextContents())[0];
    };
    expect(await refusal('#edit-extend')).toMatch(/Cannot edit: there is no generated motion yet/);
    await generateOn(page);
    await page.evaluate(() => (window as any).tricmotion.player.setRange(10, 10));
    expect(await refusal('#edit-between')).toMatch(/range 0.50-0.50 s is empty: nothing left to generate/);
    await page.evaluate(() => (window as any).tricmotion.player.setRange(0, 40));
    expect(await refusal('#edit-between')).toMatch(/covers the whole clip, so nothing is kept/);
    await page.fill('#extend-seconds', '0');
    expect(await refusal('#edit-extend')).toBe('Cannot edit: adding 0 s is outside the 1-7.8 s an extension adds.×');
    await page.fill('#extend-seconds', '');   // no "got NaN": the page says the field is empty
    expect(await refusal('#edit-extend')).toBe('Cannot edit: the seconds to add are empty: type how many seconds to add (1-7.8).×');
    await page.fill('#extend-seconds', '4');
    await page.evaluate(() => {   // a chain at its limits (only its segment list matters to the checks)
      const app = (window as any).tricmotion;
      app.chain.segments.push(...Array.from({ length: 23 }, () => ({ kind: 'part', prompt: 'x', seed: 1, part: 'arms' })));
    });
    expect(await refusal('#edit-extend')).toMatch(/the chain would have 25 segments \(at most 24\)/);
    await page.evaluate(() => {
      const app = (window as any).tricmotion;
      app.chain.segments.splice(1, 23, ...Array.from({ length: 15 }, () => ({ kind: 'extend', prompt: 'x', seed: 1, seconds: 7.8 })));
    });
    expect(await refusal('#edit-extend')).toMatch(/the chain would be 123 s long \(at most 120 s\)/);
    await page.close();
    // from a link: a range past the clip, and 200 segments
    const { page: p2 } = await openPage(`#${['gen~1~2,dpm,2,4~walks', 'between~1~1-5~jumps'].map((v) => `seg=${encodeURIComponent(v)}`).join('&')}`);
    expect(await p2.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/segment 2 .* range ends at 5.00 s, past the clip \(2.00 s\)/)]);
    await p2.close();
    const many = ['gen~1~2,dpm,2,4~walks', ...Array.from({ length: 199 }, () => 'part~1~arms~waves')].map((v) => `seg=${encodeURIComponent(v)}`).join('&');
    const { page: p3 } = await openPage(`#${many}`);
    expect(await p3.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/chain has 200 segments \(at most 24\); using the first 24/)]);
    expect(await p3.locator('#chain-info').textContent()).toMatch(/link holds a chain of 24 segments/);
    await p3.close();
  });
});

/**
 * fuzz: the page's share of the fuzz suite (tests/python/test_fuzz.py has the CLI's). Each case names
 * its verdict: a notice that says what was refused or broken, the value the page uses instead, and
 * the link rewritten to match; or, for model files, the error that names the file.
 */
const LINK_CASES: [string, string, RegExp | null, Record<string, string>][] = [
  // [id, hash, the warn notice (null: none), control values after]
  ['guidance past the limit', '#guidance=-1', /guidance="-1" is outside 0-10; using 0\./, { guidance: '0' }],
  ['guidance NaN', '#guidance=NaN', /guidance="NaN" is not a number/, { guidance: '2' }],
  ['guidance off the grid', '#guidance=3.33', null, { guidance: '3.3' }],
  ['duration past the limit', '#duration=9.84', /duration="9.84" is outside 2-9.8 s; using 9.8 s\./, { duration: '9.8' }],
  ['duration 1e9', '#duration=1e9', /duration="1e9" is outside 2-9.8 s; using 9.8 s\./, { duration: '9.8' }],
  ['duration Infinity', '#duration=Infinity', /duration="Infinity" is not a number/, { duration: '6' }],
  ['duration off the grid', '#duration=6.04', null, { duration: '6' }],
  ['steps text', '#steps=abc', /steps="abc" is not a whole number/, { steps: '10' }],
  ['steps zero', '#steps=0', /steps="0" is outside 1-50; using 1\./, { steps: '1' }],
  ['steps a fraction', '#steps=2.5', /steps="2.5" is not a whole number; using the default 10\./, { steps: '10' }],
  ['seed negative', '#seed=-1', /seed="-1" is outside 0-4294967295; using 0\./, { seed: '0' }],
  ['seed past 2^32', '#seed=4294967296', /seed="4294967296" is outside 0-4294967295; using 4294967295\./, { seed: '4294967295' }],
  ['sampler unknown', '#sampler=euler', /sampler="euler" is not one of ddpm, ddim, dpm/, { sampler: 'dpm' }],
  ['backend unknown', '#backend=cuda', /backend="cuda" is not one of auto, webgpu, wasm/, { backend: 'auto' }],
  ['plant not 1 or 0', '#plant=yes', /plant="yes" is not 1 \(on\) or 0 \(off\); using the default 1/, {}],
  ['unknown key', '#colour=red', /Ignored unknown setting "colour"/, {}],
  ['duplicate key', '#seed=1&seed=2', /"seed" appears twice in the link; using the first/, { seed: '1' }],
  ['prompt too long', `#prompt=${'w'.repeat(2001)}`, /prompt="w{40}…" is longer than 2000 characters/, {}],
  ['junk link of 100 KB', `#${'%zz&'.repeat(25_000)}`, /characters long \(at most 24000\); using defaults/, { seed: '42' }],
  ['500 junk keys', `#${Array.from({ length: 500 }, (_, i) => `k${i}=v`).join('&')}`, /495 more entries of the link were ignored/, {}],
  ['script in the prompt', `#prompt=${encodeURIComponent('<img src=x onerror=alert(1)>')}`, null, { prompt: '<img src=x onerror=alert(1)>' }],
];

describe('fuzz: the page', () => {
  for (const [id, hash, notice, values] of LINK_CASES) {
    it(`link: ${id}`, async () => {
      const { page, errors } = await openPage(hash);
      const warns = await page.locator('#notices li.warn').allTextContents();
      if (notice) expect(warns).toEqual([expect.stringMatching(notice)]);
      else expect(warns).toEqual([]);
      for (const [field, value] of Object.entries(values)) expect(await page.inputValue(`#${field}`), field).toBe(value);
      if (id.startsWith('plant')) expect(await page.isChecked('#plant-feet')).toBe(true);   // the default, on
      if (notice) {  // the link now says what the page uses: reading it back gives no notice
        const rewritten = await page.evaluate(() => location.hash);
        expect(rewritten.length).toBeLessThan(hash.length + 2000);
        const { page: again } = await openPage(rewritten);
        expect(await again.locator('#notices li.warn').allTextContents()).toEqual([]);
        await again.close();
      }
      expect(errors).toEqual([]);
      await page.close();
    });
  }

  // a guidance-distilled student learned scales up to its guidance_max; a guided model has none (0-10 above)
  const studentTop: number | undefined = HAVE_MODEL ? JSON.parse(readFileSync(`${SHIPPED}/meta.json`, 'utf8')).diffusion.guidance_max : undefined;
  it.runIf(studentTop !== undefined)('link: a guidance past the scales the shipped student learned (meta.json diffusion.guidance_max)', async () => {
    const top = studentTop!;
    const { page, errors } = await openPage(`#guidance=${top + 2}`);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    expect(await page.locator('#notices li.warn').allTextContents())
      .toEqual([expect.stringMatching(new RegExp(`For this model: .*guidance="${top + 2}" is outside 0-${top}; using ${top}\\.`))]);
    expect(await page.inputValue('#guidance')).toBe(String(top));
    expect(await page.getAttribute('#guidance', 'max')).toBe(String(top));
    expect(await page.evaluate(() => location.hash)).toMatch(new RegExp(`guidance=${top}(&|$)`));
    expect(errors).toEqual([]);
    await page.close();
  });

  it.runIf(studentTop !== undefined)('link: a chain made past the shipped student\'s guidance_max is refused once the model loads', async () => {
    const top = studentTop!;
    const seg = (s: string) => `seg=${encodeURIComponent(s)}`;
    const { page, errors } = await openPage(`#${seg(`gen~3~4,dpm,10,${top + 2}~a person walks`)}&${seg('extend~4~2~and waves')}`);
    expect(await page.evaluate(() => (window as any).tricmotion.linkChain.length)).toBe(2);   // fine for limits.json's 0-10
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    expect(await page.locator('#notices li.warn').allTextContents())
      .toEqual([expect.stringMatching(new RegExp(`For this model: Chain segment 1 .* its guidance ${top + 2} is outside 0-${top}; it and the 1 after it were dropped`))]);
    expect(await page.evaluate(() => (window as any).tricmotion.linkChain.length)).toBe(0);
    expect(await page.isHidden('#chain-replay')).toBe(true);
    expect(await page.evaluate(() => location.hash)).not.toMatch(/seg=/);
    expect(errors).toEqual([]);
    await page.close();
  });

  it('typed values: an empty field keeps its last valid value, a number past its range takes the nearest end, and the fields show what is used; the prompt stops at 2000 characters', async () => {
    const { page } = await openPage('#seed=7');
    // the loaded model's limits put the fields again (ui/app.ts applyModel): typing starts after
    await page.waitForFunction(() => (window as any).tricmotion.model.state !== 'loading', null, { timeout: 60_000 });
    await page.evaluate(() => {   // what a browser's number field holds after junk typing: '' (invalid)
      const seed = document.getElementById('seed') as HTMLInputElement;
      seed.value = '';
      seed.dispatchEvent(new Event('input', { bubbles: true }));
    });
    await page.fill('#steps', '-3');
    expect(await page.evaluate(() => (window as any).tricmotion.controls.get())).toMatchObject({ seed: 7, steps: 1 });
    await page.press('#steps', 'Tab');   // leaving a field: it shows the value in use, and a notice says why
    expect([await page.inputValue('#seed'), await page.inputValue('#steps')]).toEqual(['7', '1']);
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual(['Steps -3 is outside 1-50; using 1. The seed field is empty; using 7.×']);
    await page.fill('#steps', '51');   // typed as "5", then "51": 50 is used, not the 5 on the way
    expect(await page.evaluate(() => (window as any).tricmotion.controls.get().steps)).toBe(50);
    await page.press('#steps', 'Tab');
    expect(await page.inputValue('#steps')).toBe('50');
    expect(await page.locator('#notices li.warn').allTextContents()).toEqual(['Steps 51 is outside 1-50; using 50.×']);
    await page.fill('#steps', '12');
    await page.press('#steps', 'Tab');
    expect(await page.locator('#notices li').count()).toBe(0);   // nothing left to say
    expect(await page.evaluate(() => location.hash)).toMatch(/steps=12(&|$)/);
    await page.fill('#prompt', 'x'.repeat(2500));
    expect((await page.inputValue('#prompt')).length).toBe(2000);
    await page.close();
  });

  it('locks the settings a run depends on, and labels the clip with the settings it was made with', async () => {
    const { page } = await openPage('#prompt=a%20person%20jumps&sampler=ddpm&duration=9.8&seed=11&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    const during = await page.evaluate(() => {
      (window as any).tricmotion.generate();
      const state = Object.fromEntries(['seed', 'sampler', 'prompt', 'duration', 'guidance', 'steps', 'backend', 'plant-feet', 'generate', 'cancel']
        .map((id) => [id, (document.getElementById(id) as HTMLInputElement).disabled]));
      // a script (or a stale event) changing the form mid-run does not relabel the result
      const seed = document.getElementById('seed') as HTMLInputElement;
      seed.value = '99';
      seed.dispatchEvent(new Event('input', { bubbles: true }));
      return state;
    });
    expect(during).toEqual({ seed: true, sampler: true, prompt: true, duration: true, guidance: true, steps: true, backend: true, 'plant-feet': true, generate: true, cancel: false });
    // nor does a link edited mid-run: it is put back, with a notice
    await page.evaluate(() => { location.hash = location.hash.replace('seed=11', 'seed=5').replace('plant=1', 'plant=0'); });
    await expect.poll(() => page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/link was changed while a motion was being made; it was put back/)]);
    expect(await page.evaluate(() => location.hash)).toMatch(/seed=11.*plant=1/);
    await page.waitForFunction(() => (window as any).tricmotion.job === null, null, { timeout: 120_000 });
    expect(await page.locator('#clip-title').textContent()).toMatch(/DDPM 50 steps · g 2 · seed 11/);
    expect(await page.evaluate(() => location.hash)).toMatch(/seed=11/);   // the link too
    expect(await page.isChecked('#plant-feet')).toBe(true);
    expect(await page.isEnabled('#seed')).toBe(true);
    await page.close();
  });

  it('one run at a time: while a run goes, 20 form.requestSubmit() calls, Generate, an edit and the link\'s Remake start nothing', async () => {
    const { page, errors } = await openPage('#prompt=a%20person%20jumps&sampler=ddpm&duration=9.8&seed=11&backend=wasm', standin);
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 60_000 });
    await page.evaluate(() => {   // count what reaches the worker
      const { client } = (window as any).tricmotion;
      const sent = ((window as any).sent = { generate: 0, edit: 0 });
      const generate = client.generate.bind(client), edit = client.edit.bind(client);
      client.generate = (m: unknown) => { sent.generate++; generate(m); };
      client.edit = (m: unknown) => { sent.edit++; edit(m); };
    });
    await page.press('#seed', 'Enter');   // Enter in a field submits the form: one run
    await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 120_000 });
    expect(await page.evaluate(() => (window as any).sent)).toEqual({ generate: 1, edit: 0 });
    const during = await page.evaluate(() => {
      const app = (window as any).tricmotion;
      const form = document.getElementById('controls') as HTMLFormElement;
      form.requestSubmit();   // a run starts
      const running = app.job?.id;
      for (let i = 0; i < 19; i++) form.requestSubmit();
      (document.getElementById('generate') as HTMLButtonElement).click();
      app.generate();
      app.editExtend();   // the first run's clip is there to extend
      app.linkChain = app.chain.segments;   // as if the link held a chain
      app.remakeChain();
      return { running, now: app.job?.id, sent: { ...(window as any).sent }, busy: Array.from(document.querySelectorAll('#notices li.info'), (li) => li.textContent) };
    });
    expect(during.running).toBeDefined();
    expect(during.now).toBe(during.running);
    expect(during.sent).toEqual({ generate: 2, edit: 0 });
    expect(during.busy).toEqual([expect.stringMatching(/A motion is being made: wait for it to finish, or press Cancel/)]);
    await page.waitForFunction(() => (window as any).tricmotion.job === null, null, { timeout: 120_000 });
    expect(await page.locator('#status').textContent()).toMatch(/^Done/);
    expect(await page.evaluate(() => (window as any).sent)).toEqual({ generate: 2, edit: 0 });
    expect(await page.locator('#notices li.info').count()).toBe(0);   // the busy note goes with the run
    expect(errors).toEqual([]);
    await page.close();
  });

  const FILE_CASES: [string, string, (b: Buffer) => Buffer | null, RegExp][] = [
    ['denoiser.onnx with 400 flipped bytes', 'denoiser.onnx', (b) => flip(b, 400), /denoiser.onnx does not match its sha256/],
    ['text_encoder.onnx cut in half', 'text_encoder.onnx', (b) => b.subarray(0, b.length >> 1), /text_encoder.onnx is \d+ bytes, meta.json says \d+/],
    ['tokenizer.json with flipped bytes', 'tokenizer.json', (b) => flip(b, 16), /tokenizer.json does not match its sha256/],
    ['tokenizer_config.json swapped', 'tokenizer_config.json', () => Buffer.from('{"model_max_length": 3}'), /tokenizer_config.json is \d+ bytes/],
    ['denoiser.onnx missing', 'denoiser.onnx', () => null, /No model: denoiser.onnx is missing/],
    ['meta.json with a cyclic skeleton', 'meta.json', (b) => { const m = JSON.parse(b.toString()); m.skeleton.parents[2] = 5; return Buffer.from(JSON.stringify(m)); }, /skeleton/],
  ];
  for (const [id, file, damage, want] of FILE_CASES) {
    it(`model file: ${id}`, async () => {
      const dir = file.startsWith('tokenizer') ? STANDIN[1] : STANDIN[0];
      const body = damage(readFileSync(`${dir}/${file}`));
      const { page } = await openPage('#backend=wasm', standin, browser, (p) => p.route(`**/models/${file}`, (r) =>
        body === null ? r.fulfill({ status: 404, body: 'not found' }) : r.fulfill({ status: 200, body, contentType: 'application/octet-stream' })));
      await expect.poll(() => page.locator('#notices li.error').allTextContents(), { timeout: 30_000 }).toEqual([expect.stringMatching(want)]);
      expect(await page.evaluate(() => (window as any).tricmotion.model.state)).not.toBe('ready');
      await page.click('#generate');   // and the page says why it cannot generate, once
      await expect.poll(() => page.locator('#notices li.error').allTextContents()).toEqual([expect.stringMatching(/Cannot generate|No model|broken/)]);
      await page.close();
    });
  }
});

function flip(b: Buffer, n: number): Buffer {
  const out = Buffer.from(b);
  const start = out.length >> 1;
  for (let i = start; i < Math.min(out.length, start + n); i++) out[i] ^= 0xff;
  return out;
}

describe('WebGPU (SwiftShader) against WASM, stand-in model', () => {
  it('gives the same motion as WASM (correctness only)', async () => {
    const gpu = await launch(WEBGPU_FLAGS);
    try {
      const hash = '#prompt=a%20person%20jumps&duration=2&sampler=ddim&steps=6&seed=9';
      const { page: p1 } = await openPage(`${hash}&backend=wasm`, standin, gpu);
      const wasm = await generateOn(p1);
      await p1.close();
      const { page: p2 } = await openPage(`${hash}&backend=webgpu`, standin, gpu);
      const webgpu = await generateOn(p2, 240_000);
      const notices = await p2.locator('#notices li').allTextContents();
      await p2.screenshot({ path: `${ARTIFACTS}/standin-webgpu.png` });
      await p2.close();
      expect(webgpu.backend, `WebGPU did not run: ${notices.join(' | ')}`).toBe('webgpu');
      expect(maxAbsDiff(webgpu.joints, wasm.joints)).toBeLessThan(1e-3);
    } finally {
      await gpu.close();
    }
  });
});

describe('the shipped model (public/models)', () => {
  it(HAVE_MODEL ? 'generates a 9.8 s clip on WASM' : 'is not shipped yet (fails when TRICMOTION_REQUIRE_MODEL=1)', async () => {
    const missing = MODEL_FILES.filter((f) => !existsSync(`${SHIPPED}/${f}`));
    if (REQUIRE_MODEL || HAVE_MODEL) expect(missing, 'public/models is incomplete').toEqual([]);
    if (!HAVE_MODEL) return; // nothing shipped and nothing required: the fixture and stand-in tests above cover the app
    // the model's own sampler and steps, as a user gets them (a few-step student: DDIM, 4; docs/fewstep.md)
    const { page, errors } = await openPage('#prompt=a%20person%20walks%20forward&duration=9.8&seed=1&backend=wasm');
    const r = await generateOn(page, 280_000);
    const meta = JSON.parse(readFileSync(`${SHIPPED}/meta.json`, 'utf8'));
    const steps = meta.diffusion.sampler_steps ?? 10;
    expect(r.errors).toEqual([]);
    expect(await page.locator('#model-info').textContent()).toMatch(/a student distilled in [\d,]+ steps \(config “[^”]+”\) from the teacher /);   // meta.json's provenance
    expect(r.frames).toBe(196);
    expect(r.finite).toBe(true);
    expect(r.sfusFilled).toBe(steps);
    expect(await page.evaluate(() => (window as any).tricmotion.viewer.clip.title)).toContain(`${(meta.diffusion.sampler ?? 'dpm').toUpperCase()} ${steps} steps`);
    expect((await canvasStats(page)).variance).toBeGreaterThan(20);
    await page.screenshot({ path: `${ARTIFACTS}/shipped-wasm.png` });
    expect(errors).toEqual([]);
    await page.close();
  });

  it(HAVE_MODEL ? 'gives the same motion on WebGPU (SwiftShader) as on WASM: the pre-optimised graph runs on both' : 'WebGPU: not shipped yet', async () => {
    if (!HAVE_MODEL) return;
    const gpu = await launch(WEBGPU_FLAGS);
    try {
      const hash = '#prompt=a%20person%20jumps&duration=2&sampler=dpm&steps=2&seed=3';
      const { page: p1 } = await openPage(`${hash}&backend=wasm`, undefined, gpu);
      const wasm = await generateOn(p1, 280_000);
      await p1.close();
      const { page: p2 } = await openPage(`${hash}&backend=webgpu`, undefined, gpu);
      const webgpu = await generateOn(p2, 280_000, 240_000);
      const notices = await p2.locator('#notices li').allTextContents();
      await p2.close();
      expect(webgpu.backend, `WebGPU did not run: ${notices.join(' | ')}`).toBe('webgpu');
      expect(maxAbsDiff(webgpu.joints, wasm.joints)).toBeLessThan(1e-3);
    } finally {
      await gpu.close();
    }
  }, 600_000);

  it(HAVE_MODEL ? 'retrieval: a jump guided by a training clip is the CLI\'s motion for the seed; an unknown action gets a notice; the trained actions are listed' : 'retrieval: not shipped yet', async () => {
    if (!HAVE_MODEL) return;
    // both at their defaults: the model's own sampler and steps (a few-step student's DDIM-4)
    const { page, errors } = await openPage('#prompt=a%20person%20jumps&duration=2&seed=3&backend=wasm');
    const r = await generateOn(page, 280_000);
    expect(r.status).toMatch(/guided by a training clip of “[^”]+”/);
    const out = `${ARTIFACTS}/cli-jump-seed3.json`;
    execFileSync(`${REPO}.venv/bin/tricmotion`, ['sample', 'a person jumps', '--seconds', '2', '--seed', '3', '--out', out], { stdio: 'pipe' });
    const cli = (JSON.parse(readFileSync(out, 'utf8')).joints as number[][][]).flat(2);
    expect(maxAbsDiff(r.joints, cli)).toBeLessThan(1e-3);              // metres; the JSON keeps 0.01 mm
    expect(await page.locator('#notices li[data-key="novelty"]').count()).toBe(0);
    expect(await page.locator('#actions-list li').count()).toBe(60);
    await page.fill('#prompt', 'a person sits down on a chair');
    await generateOn(page, 280_000);
    await expect.poll(() => page.locator('#notices li[data-key="novelty"]').textContent()).toMatch(/far from every action the model was trained on.*“/);
    expect(errors).toEqual([]);
    await page.close();
  });

  it(HAVE_MODEL ? 'edits keep what they keep where it was shown, with planted feet: an in-between (from the link), then a body part and an extension inside that chain (1 cm, world)' : 'edits kept: not shipped yet', async () => {
    if (!HAVE_MODEL) return;
    const { page: first } = await openPage('#prompt=a%20person%20walks%20forward&duration=6&sampler=dpm&steps=10&guidance=2&seed=42&backend=wasm');
    const walk = (await generateOn(first, 280_000)).joints;
    await first.close();
    const { page, errors } = await openPage('#prompt=a+person+walks+forward&seed=42&backend=wasm&seg=gen~42~6,dpm,10,2~a+person+walks+forward&seg=between~42~2.00-4.00~a+person+jumps');
    await page.waitForFunction(() => (window as any).tricmotion.model.state === 'ready', null, { timeout: 120_000 });
    await page.click('#chain-replay');
    await page.waitForFunction(() => (window as any).tricmotion.job === null && (window as any).tricmotion.chain?.segments.length === 2, null, { timeout: 280_000 });
    const between = await page.evaluate(() => Array.from((window as any).tricmotion.viewer.clip.joints as Float32Array));
    const framesDiff = (a: number[], b: number[], from: number, to: number, joints?: readonly number[]) =>
      keptDiff(a.slice(from * 66, to * 66), b.slice(from * 66, to * 66), to - from, joints);
    expect(framesDiff(between, walk, 0, 40)).toBeLessThan(0.01);
    expect(framesDiff(between, walk, 80, 120)).toBeLessThan(0.01);
    expect(framesDiff(between, walk, 40, 80)).toBeGreaterThan(0.05);
    await page.fill('#prompt', 'a person waves both hands');
    await page.selectOption('#edit-part', 'upper');
    const upper = await editOn(page, '#edit-part-run');
    expect(framesDiff(upper.joints, between, 0, 120, LOWER_BODY)).toBeLessThan(0.01);
    await page.fill('#prompt', 'a person turns left');
    await page.fill('#extend-seconds', '4');
    const longer = await editOn(page, '#edit-extend');
    expect(longer.frames).toBe(200);
    expect(framesDiff(longer.joints, upper.joints, 0, 120)).toBeLessThan(0.01);
    expect(errors).toEqual([]);
    await page.close();
  });

  it(HAVE_MODEL ? 'extends a 6 s clip past 9.8 s and regenerates its upper body on WASM (time per edit)' : 'edits: not shipped yet', async () => {
    if (!HAVE_MODEL) return;
    const { page, errors } = await openPage('#prompt=a%20person%20walks%20forward&duration=6&sampler=dpm&steps=10&seed=1&backend=wasm');
    const base = await generateOn(page, 280_000);
    await page.fill('#prompt', 'a person turns left');
    await page.fill('#extend-seconds', '4');
    const e1 = await editOn(page, '#edit-extend', 280_000);
    expect(e1.errors).toEqual([]);
    expect(e1.frames).toBe(200);
    expect(keptDiff(e1.joints, base.joints, 120)).toBeLessThan(1e-4);
    await page.fill('#prompt', 'a person waves with the right hand');
    await page.selectOption('#edit-part', 'upper');
    const e2 = await editOn(page, '#edit-part-run', 280_000);
    expect(e2.errors).toEqual([]);
    expect(keptDiff(e2.joints, e1.joints, 200, LOWER_BODY)).toBeLessThan(1e-4);
    const gen = await page.evaluate(() => (window as any).tricmotion.lastRun);
    console.log(`[edit timing, shipped model, WASM, DPM 10 steps] generate 6 s: ${base.status} · extend 6->10 s (${e1.lastRun.windows} window): ` +
      `${e1.lastRun.waitedMs.toFixed(0)} ms click to clip (model ${e1.lastRun.modelMs.toFixed(0)} ms) · upper body of 10 s (${e2.lastRun.windows} windows): ` +
      `${e2.lastRun.waitedMs.toFixed(0)} ms (model ${e2.lastRun.modelMs.toFixed(0)} ms); last ${gen.kind}`);
    expect(errors).toEqual([]);
    await page.close();
  });
});
