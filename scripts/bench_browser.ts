/**
 * Benchmark of the page on WASM in headless Chromium (this machine), next to onnxruntime-node on the
 * same model in the same run:
 *
 *     npm run bench:browser [-- --demo-checkpoint CKPT] [-- --models NAME=DIR ...]
 *
 * By default it exports two models to a temp folder: `demo` (the newest runs/demo/checkpoints/step_*.pt)
 * and `base` (an untrained configs/base.json model on the two-clip fixture dataset, made with the
 * helpers of tricmotion.goldens.export_fixture: timing needs no trained weights). `--models NAME=DIR`
 * benchmarks exported folders instead. The page is built once into the temp folder and served with
 * the COOP/COEP headers of `vite preview` (tests/browser/server.ts), so onnxruntime-web gets its WASM
 * threads as a user's browser would.
 *
 * Per model, in one fresh page: the worker's load time (meta.json, tokenizer, both ONNX sessions) and
 * the page's (open -> model ready); then clicks on Generate for a 9.8 s clip (T = 196, B = 2, a
 * guidance-distilled model B = 1): the model's own sampler twice (the first click is cold; a few-step
 * student's DDIM-4, else DPM-Solver++ 10 steps), DPM-Solver++ 10 steps when that is another, DDPM 50
 * steps once; the model's own sampler again drawn as on a GPU (shadows on and every frame drawn: on
 * the software WebGL here the page otherwise draws without shadows and only new previews while it
 * samples) and with the stage's draw a no-op; then a second visit (a
 * new page in the same profile: the models from Cache Storage, the bundles and the .wasm from the
 * HTTP cache) and its load. Click -> motion is the
 * click to the moment the page shows the finished clip ("Done" in #status). Text encode ms comes from
 * the worker's `done` message, denoiser ms per call from its User Timing measures (protocol.ts). Then
 * onnxruntime-node runs the same denoiser.onnx through the same adapter (web/src/worker/ort-model.ts)
 * at the same B, T, L and thread count. The page runs at the viewport a user's laptop shows it
 * (tests/browser/browser.ts: 1400x900). During each click the page main thread's long tasks (> 50 ms)
 * are split by who ran them, from the page's User Timing measures (web/src/ui/timing.ts): the three.js
 * render (pose, trail and the WebGL draw: software rendering here), the x0 previews, the S-Fus view,
 * the worker's messages, and the rest (what no measure covers: GC, layout, structured clones).
 *
 * A benchmark, not a test: run it by hand, read the load it prints.
 */
import * as ortNode from 'onnxruntime-node';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { loadavg, tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';
import type { Page, Worker } from 'playwright-core';
import { PAGE_MEASURES, type PageSource } from '../web/src/ui/timing';
import { launch, type Browser } from '../tests/browser/browser';
import { serve } from '../tests/browser/server';
import type { DenoiserBatch } from '../web/src/core/generate';
import { paddedFrames, parseMeta, secondsToFrames } from '../web/src/core/meta';
import { GaussianRNG } from '../web/src/core/rng';
import { sessionModel, type OrtLike } from '../web/src/worker/ort-model';
import { DENOISE_MEASURE, JOB_DONE_MARK, JOB_RECEIVED_MARK, JOB_STARTED_MARK, SESSIONS_MARK, type FromWorker, type LoadStages, type SessionsMark } from '../web/src/worker/protocol';

const REPO = fileURLToPath(new URL('..', import.meta.url));
const PYTHON = `${REPO}.venv/bin/python`;
const PROMPT = 'a person walks forward';
const SECONDS = 9.8;
const SEED = 1;
const NODE_WARMUP = 3;
const NODE_CALLS = 20;

/** One Generate click: which sampler, and what the page and the worker said about it. */
interface Click {
  label: string;
  sampler: 'dpm' | 'ddpm' | 'ddim';
  steps: number;
  clickToMotionMs: number;
  /** click -> the worker's "started" message, and -> its first step message (the first x0 preview) */
  clickToStartedMs: number;
  clickToFirstPreviewMs: number;
  /** the same click split by the worker's marks (protocol.ts), on one clock: click -> the worker has
   * the message; its message -> "started" posted (tokenize); "started" posted -> the page has it;
   * "done" posted -> the page has it; the page's handling of it until #status says Done (the clip shown) */
  split: { toWorkerMs: number; tokenizeMs: number; startedBackMs: number; doneBackMs: number; doneHandlerMs: number };
  /** the page main thread's long tasks between the click and Done: how many, their sum and the longest */
  longTasks: { count: number; ms: number; maxMs: number };
  /** the long tasks' time by who ran it (PAGE_MEASURES), and what no measure covers */
  longTaskMs: Record<PageSource | 'other', number>;
  textMs: number;
  denoiseMs: number[];
  tokens: number;
  frames: number;
}

/** The second visit's load (benchRevisit). */
interface Revisit {
  workerLoadMs: number;
  stages: LoadStages;
  sessionMs: Record<string, number>;
  pageLoadMs: number;
  /** both model files came from Cache Storage */
  cached: boolean;
}

interface Result {
  name: string;
  model: string;
  params: string;
  workerLoadMs: number;
  /** where the worker's load went (protocol.ts LoadStages) */
  stages: LoadStages;
  /** the sessions stage's parts (protocol.ts SessionsMark.ms) */
  sessionMs: Record<string, number>;
  pageLoadMs: number;
  wasmThreads: number;
  crossOriginIsolated: boolean;
  clicks: Click[];
  revisit: Revisit;
  /** a DDPM-50 run cancelled at its 5th step's message: click Cancel -> #status says "Cancelled.", ms; and the
   * worker's step time then (the target: at most one step plus 100 ms) */
  cancel: { ms: number; stepMs: number };
  nodeMs: number[];
  nodeThreads: number;
  loadBefore: string;
  loadAfter: string;
}

const median = (xs: number[]) => {
  if (xs.length === 0) throw new Error('median of nothing');
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};
const load = () => loadavg().map((x) => x.toFixed(2)).join(', ');

function run(cmd: string, args: string[]): string {
  return execFileSync(cmd, args, { cwd: REPO, encoding: 'utf8', stdio: ['ignore', 'pipe', 'inherit'] });
}

/** The newest step_*.pt of a run. */
function newestCheckpoint(dir: string): string {
  const steps = existsSync(dir) ? readdirSync(dir).filter((f) => /^step_\d+\.pt$/.test(f)).sort() : [];
  if (steps.length === 0) throw new Error(`no step_*.pt in ${dir}: train the demo model first or pass --demo-checkpoint`);
  return join(dir, steps[steps.length - 1]);
}

/** An untrained `config` checkpoint on the fixture dataset (tricmotion.goldens.export_fixture's helpers); its path. */
function untrainedCheckpoint(config: string, dir: string): string {
  const code = [
    'import sys; from pathlib import Path',
    'from tricmotion.goldens.export_fixture import untrained_checkpoint, write_dataset',
    'root = Path(sys.argv[2])',
    'print(untrained_checkpoint(root / "run", write_dataset(root / "data"), sys.argv[1]))',
  ].join('\n');
  return run(PYTHON, ['-c', code, config, dir]).trim().split('\n').pop()!;
}

function exportModel(checkpoint: string, out: string): string {
  console.log(`exporting ${checkpoint} -> ${out}`);
  process.stdout.write(run(`${REPO}.venv/bin/tricmotion`, ['export', '--checkpoint', checkpoint, '--out', out]));
  return out;
}

/** Before any page script: record the generator worker's messages (without their arrays) with their
 * arrival time, and the page main thread's long tasks (> 50 ms: what holds those messages back). */
function recordWorkerMessages(): void {
  const log: Array<Record<string, unknown>> = [];
  (window as unknown as { benchMessages: typeof log }).benchMessages = log;
  const longTasks: Array<{ start: number; ms: number }> = [];
  (window as unknown as { benchLongTasks: typeof longTasks }).benchLongTasks = longTasks;
  new PerformanceObserver((list) => { for (const e of list.getEntries()) longTasks.push({ start: e.startTime, ms: e.duration }); })
    .observe({ type: 'longtask', buffered: true });
  const Base = window.Worker;
  window.Worker = class extends Base {
    constructor(url: string | URL, options?: WorkerOptions) {
      super(url, options);
      this.addEventListener('message', (e: MessageEvent) => {
        const m = e.data as Record<string, unknown>;
        const kept: Record<string, unknown> = { at: performance.now() };
        for (const [k, v] of Object.entries(m)) if (typeof v !== 'object' || k === 'stepMs' || k === 'stages') kept[k] = v;
        log.push(kept);
      });
    }
  };
}

type Logged<T extends FromWorker['type']> = Omit<Extract<FromWorker, { type: T }>, 'joints' | 'alpha' | 'meta'> & { at: number };

async function messages<T extends FromWorker['type']>(page: Page, type: T): Promise<Logged<T>[]> {
  return page.evaluate((t) => (window as unknown as { benchMessages: Array<{ type: string }> }).benchMessages.filter((m) => m.type === t), type) as Promise<Logged<T>[]>;
}

/** Click Generate; resolves when #status says Done, with the click -> Done time (ms, page clock). */
async function clickGenerate(page: Page): Promise<{ clickAt: number; doneAt: number }> {
  return page.evaluate(() => new Promise<{ clickAt: number; doneAt: number }>((resolve, reject) => {
    const status = document.getElementById('status')!;
    const watch = new MutationObserver(() => {
      const text = status.textContent ?? '';
      if (/^Done/.test(text)) { watch.disconnect(); resolve({ clickAt, doneAt: performance.now() }); }
      else if (/failed|error|Cancelled/i.test(text)) { watch.disconnect(); reject(new Error(`generation ended with: ${text}`)); }
    });
    watch.observe(status, { childList: true, characterData: true, subtree: true });
    const clickAt = performance.now();
    (document.getElementById('generate') as HTMLButtonElement).click();
  }));
}

/** A DDPM-50 generation cancelled (the #cancel button) when its 5th step message reaches the page. */
async function cancelRun(page: Page): Promise<{ ms: number; stepMs: number }> {
  await page.selectOption('#sampler', 'ddpm');
  return page.evaluate(() => new Promise<{ ms: number; stepMs: number }>((resolve, reject) => {
    const app = (window as any).tricmotion;
    const status = document.getElementById('status')!;
    const onWorker = app.onWorker.bind(app);
    app.onWorker = (m: { type: string; i: number; ms: number }) => {
      onWorker(m);
      if (m.type !== 'step' || m.i !== 4) return;
      app.onWorker = onWorker;
      const at = performance.now();
      (document.getElementById('cancel') as HTMLButtonElement).click();
      const check = () => status.textContent === 'Cancelled.' ? resolve({ ms: performance.now() - at, stepMs: m.ms })
        : performance.now() - at > 30_000 ? reject(new Error(`cancel: the status says "${status.textContent}"`)) : setTimeout(check, 1);
      check();
    };
    (document.getElementById('generate') as HTMLButtonElement).click();
  }));
}

/** A job's worker marks (JOB_*_MARK) as page-clock times. */
async function jobMarks(page: Page, worker: Worker, id: number): Promise<{ received: number; started: number; done: number }> {
  const pageOrigin = await page.evaluate(() => performance.timeOrigin);
  const w = await worker.evaluate(([names, job]) => ({
    origin: performance.timeOrigin,
    at: (names as readonly string[]).map((n) => (performance.getEntriesByName(n) as PerformanceMark[]).filter((e) => e.detail === job).at(-1)?.startTime ?? NaN),
  }), [[JOB_RECEIVED_MARK, JOB_STARTED_MARK, JOB_DONE_MARK], id] as const);
  const [received, started, done] = w.at.map((t) => t + w.origin - pageOrigin);
  if (![received, started, done].every(Number.isFinite)) throw new Error(`job ${id}: the worker set no ${JOB_RECEIVED_MARK}/${JOB_STARTED_MARK}/${JOB_DONE_MARK} marks`);
  return { received, started, done };
}

/** The page opened and its model loaded: the worker's load (its `loaded` message and SESSIONS_MARK)
 * and the page's, open -> model ready. */
async function openPage(browser: Browser, url: string) {
  const page = await browser.context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.addInitScript(recordWorkerMessages);
  const opened = Date.now();
  await page.goto(`${url}#prompt=${encodeURIComponent(PROMPT)}&duration=${SECONDS}&seed=${SEED}&backend=wasm`);   // the model's own sampler and steps
  await page.waitForFunction(() => ['ready', 'missing', 'failed'].includes((window as any).tricmotion?.model?.state), null, { timeout: 300_000 });
  const pageLoadMs = Date.now() - opened;
  const state = await page.evaluate(() => (window as any).tricmotion.model.state as string);
  if (state !== 'ready') throw new Error(`the model did not load: ${await page.locator('#notices').textContent()}`);
  const [loaded] = await messages(page, 'loaded');
  if (loaded.backend !== 'wasm') throw new Error(`the page runs on ${loaded.backend}, not wasm`);
  const worker = page.workers().find((w) => w.url().includes('generator.worker'));
  if (!worker) throw new Error(`no generator worker among ${page.workers().map((w) => w.url()).join(', ')}`);
  const sessions = await worker.evaluate((name) => (performance.getEntriesByName(name).at(-1) as PerformanceMark | undefined)?.detail, SESSIONS_MARK) as SessionsMark | undefined;
  if (!sessions) throw new Error(`the worker set no ${SESSIONS_MARK} mark`);
  return { page, worker, errors, loaded, sessions, pageLoadMs };
}

/** A second visit in the same browser profile after the first page closed: the models come from
 * Cache Storage, the bundles and onnxruntime's .wasm from the HTTP cache (the server marks /assets/
 * immutable, as a static host does), V8's code cache may hold the compiled wasm. */
async function benchRevisit(browser: Browser, url: string): Promise<Revisit> {
  const { page, errors, loaded, sessions, pageLoadMs } = await openPage(browser, url);
  if (errors.length) throw new Error(`page errors on the second visit: ${errors.join(' | ')}`);
  await page.close();
  return { workerLoadMs: loaded.loadMs, stages: loaded.stages, sessionMs: sessions.ms, pageLoadMs, cached: loaded.cached };
}

async function benchPage(browser: Browser, url: string): Promise<Omit<Result, 'name' | 'nodeMs' | 'nodeThreads' | 'loadBefore' | 'loadAfter' | 'revisit'>> {
  const { page, worker, errors, loaded, sessions, pageLoadMs } = await openPage(browser, url);

  const clicks: Click[] = [];
  const own = await page.evaluate(() => ({ sampler: (document.getElementById('sampler') as HTMLSelectElement).value, steps: Number((document.getElementById('steps') as HTMLInputElement).value) }));
  const name = `${own.sampler}-${own.steps}`;
  const runs: Array<[string, string, number]> = [[`${name} first click`, own.sampler, own.steps], [name, own.sampler, own.steps]];
  if (name !== 'dpm-10') runs.push(['dpm-10', 'dpm', 10]);
  runs.push(['ddpm-50', 'ddpm', 50]);   // DDPM runs the whole chain
  runs.push([`${name}, GPU-style draw`, own.sampler, own.steps]);   // software WebGL drawn as on a GPU: shadows on, every frame drawn
  runs.push([`${name}, no WebGL draw`, own.sampler, own.steps]);   // the stage's render() a no-op: what the draw costs the main thread
  for (const [label, sampler, steps] of runs) {
    if (label.endsWith('GPU-style draw')) await page.evaluate(() => {
      const stage = (window as any).tricmotion.viewer.stage;
      Object.defineProperty(stage, 'software', { value: false });   // App.tick draws every frame again
      stage.renderer.shadowMap.enabled = true;
      stage.sun.castShadow = true;
    });
    if (label.endsWith('no WebGL draw')) await page.evaluate(() => { (window as any).tricmotion.viewer.stage.render = () => {}; });
    await page.selectOption('#sampler', sampler);
    if (sampler !== 'ddpm') await page.fill('#steps', String(steps));
    await page.evaluate(() => performance.clearMeasures());
    const { clickAt, doneAt } = await clickGenerate(page);
    const denoiseMs = await worker.evaluate((name) => performance.getEntriesByName(name).map((e) => e.duration), DENOISE_MEASURE);
    const started = (await messages(page, 'started')).at(-1)!;
    const done = (await messages(page, 'done')).at(-1)!;
    const firstStep = (await messages(page, 'step')).find((m) => m.id === done.id && m.i === 0)!;
    if (done.stepMs.length !== denoiseMs.length) throw new Error(`${label}: ${done.stepMs.length} steps but ${denoiseMs.length} denoiser measures`);
    const marks = await jobMarks(page, worker, done.id);
    const split = { toWorkerMs: marks.received - clickAt, tokenizeMs: marks.started - marks.received, startedBackMs: started.at - marks.started, doneBackMs: done.at - marks.done, doneHandlerMs: doneAt - done.at };
    const tasks = (await page.evaluate(() => (window as unknown as { benchLongTasks: Array<{ start: number; ms: number }> }).benchLongTasks))
      .filter((t) => t.start + t.ms > clickAt && t.start < doneAt);
    const longTasks = { count: tasks.length, ms: tasks.reduce((a, t) => a + t.ms, 0), maxMs: Math.max(0, ...tasks.map((t) => t.ms)) };
    const measures = await page.evaluate((names) => Object.fromEntries(Object.entries(names).map(([k, n]) =>
      [k, performance.getEntriesByName(n).map((e) => ({ start: e.startTime, ms: e.duration }))])), PAGE_MEASURES);
    clicks.push({ label, sampler: sampler as Click['sampler'], steps: done.stepMs.length, clickToMotionMs: doneAt - clickAt, clickToStartedMs: started.at - clickAt, clickToFirstPreviewMs: firstStep.at - clickAt, split, longTasks,
      longTaskMs: bySource(tasks, measures as Record<PageSource, Array<{ start: number; ms: number }>>),
      textMs: done.textMs, denoiseMs, tokens: started.kept, frames: done.frames });
  }
  const cancel = await cancelRun(page);
  const coi = await page.evaluate(() => self.crossOriginIsolated);
  const model = await page.evaluate(() => (window as any).tricmotion.model.meta.model as { name: string; D: number; blocks: number });
  if (errors.length) throw new Error(`page errors: ${errors.join(' | ')}`);
  await page.close();
  return { model: model.name, params: `D=${model.D}, ${model.blocks} blocks`, cancel, workerLoadMs: loaded.loadMs, stages: loaded.stages, sessionMs: sessions.ms, pageLoadMs, wasmThreads: sessions.wasmThreads, crossOriginIsolated: coi, clicks };
}

/** The long tasks' time split by the measures inside them (a measure's overlap with a task counts
 * for its source; what is left of the task is "other"). */
function bySource(tasks: Array<{ start: number; ms: number }>, measures: Record<PageSource, Array<{ start: number; ms: number }>>): Record<PageSource | 'other', number> {
  const out = { render: 0, preview: 0, sfus: 0, message: 0, other: 0 };
  for (const t of tasks) {
    let covered = 0;
    for (const [source, list] of Object.entries(measures) as Array<[PageSource, Array<{ start: number; ms: number }>]>) {
      for (const m of list) {
        const overlap = Math.min(t.start + t.ms, m.start + m.ms) - Math.max(t.start, m.start);
        if (overlap > 0) { out[source] += overlap; covered += overlap; }
      }
    }
    out.other += Math.max(0, t.ms - covered);
  }
  return out;
}

/** onnxruntime-node on the same denoiser.onnx, B as the page runs it (2, or 1 for a guidance-distilled
 * model), T and L as the page ran them; ms per call. */
async function benchNode(dir: string, tokens: number, threads: number): Promise<number[]> {
  const meta = parseMeta(JSON.parse(readFileSync(join(dir, 'meta.json'), 'utf8')));
  const den = await ortNode.InferenceSession.create(join(dir, 'denoiser.onnx'), { graphOptimizationLevel: 'all', intraOpNumThreads: threads, interOpNumThreads: 1 });
  const model = sessionModel(ortNode as unknown as OrtLike, meta, null as never, den as never);
  const frames = Math.min(secondsToFrames(SECONDS, meta.meta.fps), meta.meta.model.max_frames);
  const T = paddedFrames(meta, frames);
  const C = meta.meta.text.dim;
  const rng = new GaussianRNG(SEED);
  const B = meta.guidanceInput ? 1 : 2;
  const batch: DenoiserBatch = {
    B, T, L: tokens,
    x_t: Float32Array.from(rng.normal(B * T * meta.joints * 12)),
    t: new Array<number>(B).fill(meta.schedule.T >> 1),
    words: Float32Array.from(rng.normal(B * tokens * C)),
    word_mask: new Uint8Array(B * tokens).fill(1),
    sentence: Float32Array.from(rng.normal(B * C)),
    frame_mask: Uint8Array.from({ length: B * T }, (_, i) => Number(i % T < frames)),
    guidance: meta.guidanceInput ? [meta.meta.diffusion.guidance] : undefined,
  };
  const ms: number[] = [];
  for (let i = 0; i < NODE_WARMUP + NODE_CALLS; i++) {
    const t0 = performance.now();
    await model.denoise(batch);
    if (i >= NODE_WARMUP) ms.push(performance.now() - t0);
  }
  await den.release();
  return ms;
}

const f0 = (x: number) => x.toFixed(0);

function report(results: Result[]): void {
  const head = ['config', 'load ms (worker / page)', 'second visit load ms (worker / page)', 'text encode ms', 'denoiser ms/step (T=196; B=2, distilled B=1)',
    'steps (the model\'s own sampler)', 'click->motion, own sampler (9.8 s; 1400x900)', 'page long tasks in a warm click, ms (all / the same click without the WebGL draw)', 'the same click drawn GPU-style (shadows, every frame): click->motion, long tasks ms', 'click->motion dpm-10 (9.8 s)', 'click->motion ddpm-50 (9.8 s)', 'onnxruntime-node ms/step (same model, same T)'];
  const rows = results.map((r) => {
    const [cold, own] = r.clicks;
    const dpm = r.clicks.find((c) => c.label === 'dpm-10') ?? own;
    const ddpm = r.clicks.find((c) => c.sampler === 'ddpm')!;
    const bare = r.clicks.find((c) => c.label.endsWith('no WebGL draw'))!;
    const gpu = r.clicks.find((c) => c.label.endsWith('GPU-style draw'))!;
    return [`${r.name} (${r.params})`, `${f0(r.workerLoadMs)} / ${f0(r.pageLoadMs)}`, `${f0(r.revisit.workerLoadMs)} / ${f0(r.revisit.pageLoadMs)}`, f0(median(r.clicks.map((c) => c.textMs))),
      f0(median(r.clicks.slice(1).flatMap((c) => c.denoiseMs))), `${own.steps} (${own.label})`, `${f0(own.clickToMotionMs)} (first click ${f0(cold.clickToMotionMs)})`,
      `${f0(own.longTasks.ms)} / ${f0(bare.longTasks.ms)}`, `${f0(gpu.clickToMotionMs)}, ${f0(gpu.longTasks.ms)}`, f0(dpm.clickToMotionMs), f0(ddpm.clickToMotionMs), `${f0(median(r.nodeMs))} (${r.nodeThreads} threads)`];
  });
  console.log(`\n| ${head.join(' | ')} |\n|${head.map(() => '---').join('|')}|`);
  for (const row of rows) console.log(`| ${row.join(' | ')} |`);
  console.log();
  for (const r of results) {
    console.log(`${r.name}: model "${r.model}"; WASM threads ${r.wasmThreads} (crossOriginIsolated ${r.crossOriginIsolated}); load average (1, 5, 15 min) ${r.loadBefore} before, ${r.loadAfter} after`);
    console.log(`  load, worker       ${Object.entries(r.stages).map(([k, v]) => `${k} ${f0(v)} ms`).join(', ')} (total ${f0(r.workerLoadMs)} ms); sessions: ${Object.entries(r.sessionMs).map(([k, v]) => `${k} ${f0(v)} ms`).join(', ')}`);
    const v = r.revisit;
    console.log(`  second visit       ${Object.entries(v.stages).map(([k, x]) => `${k} ${f0(x)} ms`).join(', ')} (total ${f0(v.workerLoadMs)} ms); sessions: ${Object.entries(v.sessionMs).map(([k, x]) => `${k} ${f0(x)} ms`).join(', ')}; models ${v.cached ? 'from Cache Storage' : 'downloaded again'}`);
    for (const c of r.clicks) {
      console.log(`  ${c.label.padEnd(18)} ${c.steps} steps, ${c.frames} frames, ${c.tokens} tokens: click->motion ${f0(c.clickToMotionMs)} ms, click->worker started ${f0(c.clickToStartedMs)} ms, click->first preview ${f0(c.clickToFirstPreviewMs)} ms, ` +
        `text ${f0(c.textMs)} ms, denoiser median ${f0(median(c.denoiseMs))} ms (min ${f0(Math.min(...c.denoiseMs))}, max ${f0(Math.max(...c.denoiseMs))})`);
      console.log(`  ${''.padEnd(18)} click->worker has it ${f0(c.split.toWorkerMs)} ms, tokenize ${f0(c.split.tokenizeMs)} ms, "started" back to the page ${f0(c.split.startedBackMs)} ms, "done" back to the page ${f0(c.split.doneBackMs)} ms, page: done -> Done ${f0(c.split.doneHandlerMs)} ms; ` +
        `page main thread: ${c.longTasks.count} long tasks, ${f0(c.longTasks.ms)} ms in all, longest ${f0(c.longTasks.maxMs)} ms: ` +
        Object.entries(c.longTaskMs).map(([k, v]) => `${k} ${f0(v)}`).join(', ') + ' ms');
    }
    console.log(`  cancel             a DDPM-50 run at its 5th step: Cancel -> "Cancelled." ${f0(r.cancel.ms)} ms (a step took ${f0(r.cancel.stepMs)} ms)`);
    console.log(`  onnxruntime-node   ${NODE_CALLS} calls after ${NODE_WARMUP} warm-up: median ${f0(median(r.nodeMs))} ms (min ${f0(Math.min(...r.nodeMs))}, max ${f0(Math.max(...r.nodeMs))}), ${r.nodeThreads} intra-op threads`);
  }
  console.log('denoiser ms/step: median over the warm clicks\' timed denoiser calls in the worker (tensors in and out included)');
  console.log('long tasks: render = three.js (pose, trail, the WebGL draw: software GL here), once per displayed frame; the page\'s own = previews, S-Fus view, messages and the rest');
}

async function main(): Promise<void> {
  const { values } = parseArgs({ args: process.argv.slice(1).filter((a) => a !== '--'), options: {
    'demo-checkpoint': { type: 'string' },
    models: { type: 'string', multiple: true },
  } });
  const tmp = mkdtempSync(join(tmpdir(), 'tricmotion-bench-'));
  try {
    const models: [string, string][] = values.models?.length
      ? values.models.map((m) => { const [name, dir] = m.split('='); if (!dir || !existsSync(join(dir, 'meta.json'))) throw new Error(`--models ${m}: want NAME=DIR with DIR/meta.json`); return [name, dir]; })
      : [['demo', exportModel(values['demo-checkpoint'] ?? newestCheckpoint(`${REPO}runs/demo/checkpoints`), join(tmp, 'demo'))],
         ['base', exportModel(untrainedCheckpoint('base', join(tmp, 'base-run')), join(tmp, 'base'))]];
    const dist = join(tmp, 'dist');
    run('npx', ['vite', 'build', '--config', 'web/vite.config.ts', '--outDir', dist, '--emptyOutDir', '--logLevel', 'warn']);
    const browser = await launch();
    const results: Result[] = [];
    try {
      for (const [name, dir] of models) {
        const server = await serve(dist, { '/models/': [dir] }, { cacheAssets: true });
        const loadBefore = load();
        try {
          console.log(`benchmarking ${name} (${dir}) ...`);
          const page = await benchPage(browser, server.url);
          const revisit = await benchRevisit(browser, server.url);
          const nodeMs = await benchNode(dir, page.clicks[0].tokens, page.wasmThreads);
          results.push({ name, ...page, revisit, nodeMs, nodeThreads: page.wasmThreads, loadBefore, loadAfter: load() });
        } finally {
          await server.close();
        }
      }
    } finally {
      await browser.close();
    }
    report(results);
    console.log(`\nuptime: ${run('uptime', []).trim()}  (${readFileSync('/proc/cpuinfo', 'utf8').match(/^processor/gm)?.length} CPUs)`);
  } finally {
    rmSync(tmp, { recursive: true, force: true });
  }
}

await main();
