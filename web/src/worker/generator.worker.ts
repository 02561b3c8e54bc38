/**
 * The generator worker: loads meta.json, the tokenizer and both ONNX models with onnxruntime-web,
 * then runs text encoding and the sampling loop off the main thread, posting every step. The files
 * are checked against meta.json's sha256; the models stream with byte progress and are kept in this
 * browser's Cache Storage for the next visit (model-files.ts).
 *
 * Backends: "webgpu" uses the WebGPU bundle when navigator.gpu gives an adapter; any failure to
 * create a session or to run a step falls back to the WASM bundle (and says so). "auto" tries
 * WebGPU first.
 *
 * User Timing (names in protocol.ts), read by scripts/bench_browser.ts: a SESSIONS_MARK when the
 * sessions are up and a DENOISE_MEASURE per denoiser call of the current generation.
 */
/// <reference lib="webworker" />
import { Tokenizer } from '@huggingface/tokenizers';
import type * as OrtTypes from 'onnxruntime-web';
import { keptLegFrames, planEdit, runEdit } from '../core/edit';
import { generate, type GenerateRequest, type Model } from '../core/generate';
import { shownJoints } from '../core/motion';
import { DEFAULT_SETTINGS } from '../core/settings';
import { canCheckDigests, type FileDigest } from '../core/integrity';
import { paddedFrames, parseMeta, secondsToFrames, type LoadedMeta } from '../core/meta';
import { BANK_FILES, parseBank, side, type MotionBank } from '../core/retrieval';
import { samplerTimesteps } from '../core/samplers';
import { tokenize, visibleChars } from '../core/text';
import { LoadError, fetchChecked, modelFile, modelSource, openModelCache } from './model-files';
import { sessionModel } from './ort-model';
import { DENOISE_MEASURE, JOB_DONE_MARK, JOB_RECEIVED_MARK, JOB_STARTED_MARK, SESSIONS_MARK, type BackendName, type FromWorker, type LoadFailure, type LoadStages, type Request, type SessionsMark, type ToWorker } from './protocol';

type Ort = typeof OrtTypes;

declare const self: DedicatedWorkerGlobalScope;

class Cancelled extends Error {}

/** `model` with every denoiser call recorded as a DENOISE_MEASURE. */
function timedDenoiser(model: Model): Model {
  return {
    ...model,
    denoise: async (batch) => {
      const start = performance.now();
      try {
        return await model.denoise(batch);
      } finally {
        performance.measure(DENOISE_MEASURE, { start });
      }
    },
  };
}

interface Loaded {
  meta: LoadedMeta;
  tokenizer: Tokenizer;
  backend: BackendName;
  ort: Ort;
  denoiser: OrtTypes.InferenceSession;
  textEncoder: OrtTypes.InferenceSession;
  /** the bundle's motion bank (retrieval), when meta.json names one */
  bank?: MotionBank;
}

let loaded: Loaded | null = null;
let modelBytes: { denoiser: ArrayBuffer; textEncoder: ArrayBuffer } | null = null;
let running: { id: number; cancel: boolean } | null = null;
/** generations run one after another: the sessions are not re-entrant */
let queue: Promise<void> = Promise.resolve();

const post = (m: FromWorker, transfer: Transferable[] = []) => self.postMessage(m, transfer);
const message = (e: unknown) => (e instanceof Error ? e.message : String(e));

async function fetchJson(baseUrl: string, name: string, files?: Record<string, FileDigest>): Promise<unknown> {
  const text = new TextDecoder().decode(await fetchChecked(baseUrl, name, files));
  try {
    return JSON.parse(text);
  } catch (e) {
    throw new LoadError('corrupt', `${name} is not valid JSON (${message(e)})`);
  }
}

async function importOrt(backend: BackendName): Promise<Ort> {
  const ort = (backend === 'webgpu' ? await import('onnxruntime-web/webgpu') : await import('onnxruntime-web/wasm')) as unknown as Ort;
  ort.env.wasm.numThreads = self.crossOriginIsolated ? Math.max(1, Math.min(4, navigator.hardwareConcurrency || 1)) : 1;
  return ort;
}

async function hasWebGpu(): Promise<boolean> {
  const gpu = (navigator as Navigator & { gpu?: { requestAdapter(): Promise<unknown> } }).gpu;
  if (!gpu) return false;
  try {
    return (await gpu.requestAdapter()) != null;
  } catch {
    return false;
  }
}

function checkNames(session: OrtTypes.InferenceSession, file: string, inputs: Record<string, string | undefined>, outputs: Record<string, string>): void {
  const missingIn = Object.entries(inputs).filter(([, n]) => n !== undefined && !session.inputNames.includes(n!));
  const missingOut = Object.entries(outputs).filter(([, n]) => !session.outputNames.includes(n));
  if (missingIn.length || missingOut.length)
    throw new LoadError('corrupt',
      `${file} does not match meta.json: the graph has inputs [${session.inputNames.join(', ')}] and outputs [${session.outputNames.join(', ')}], ` +
      `meta.json names ${[...missingIn, ...missingOut].map(([role, n]) => `${role}="${n}"`).join(', ')}`);
}

async function createSessions(meta: LoadedMeta, backend: BackendName): Promise<Pick<Loaded, 'ort' | 'denoiser' | 'textEncoder' | 'backend'>> {
  const t0 = performance.now();
  const ort = await importOrt(backend);
  const t1 = performance.now();
  const opts: OrtTypes.InferenceSession.SessionOptions = { executionProviders: [backend], graphOptimizationLevel: 'all' };
  const create = async (bytes: ArrayBuffer, file: string, extra?: OrtTypes.InferenceSession.SessionOptions) => {
    try {
      // a copy: the session may take ownership of the buffer, and a fallback needs it again
      return await ort.InferenceSession.create(new Uint8Array(bytes.slice(0)), { ...opts, ...extra });
    } catch (e) {
      throw new LoadError(backend === 'wasm' ? 'corrupt' : 'runtime', `${file} could not be loaded on ${backend}: ${message(e)}`);
    }
  };
  const names = meta.meta.onnx;
  // the "w8" text encoder must keep its DequantizeLinear nodes (docs/design.md, "Text": else 3x slower on WASM)
  const textEncoder = await create(modelBytes!.textEncoder, 'text_encoder.onnx', { extra: { session: { disable_quant_qdq: '1' } } } as OrtTypes.InferenceSession.SessionOptions);
  const t2 = performance.now();
  const denoiser = await create(modelBytes!.denoiser, 'denoiser.onnx');
  const ms = { runtime: t1 - t0, textEncoder: t2 - t1, denoiser: performance.now() - t2 };
  checkNames(textEncoder, 'text_encoder.onnx', names.text_encoder.inputs, names.text_encoder.outputs);
  checkNames(denoiser, 'denoiser.onnx', names.denoiser.inputs, names.denoiser.outputs);
  // onnxruntime sets numThreads to 1 when it cannot use threads (no cross-origin isolation)
  performance.mark(SESSIONS_MARK, { detail: { backend, wasmThreads: ort.env.wasm.numThreads ?? 1, ms } satisfies SessionsMark });
  return { ort, denoiser, textEncoder, backend };
}

async function load(baseUrl: string, choice: 'auto' | BackendName): Promise<void> {
  const t0 = performance.now();
  post({ type: 'loading', text: 'Reading meta.json…' });
  let meta: LoadedMeta;
  try {
    meta = parseMeta(await fetchJson(baseUrl, 'meta.json'));
  } catch (e) {
    if (e instanceof LoadError) throw e;
    throw new LoadError('corrupt', message(e));
  }
  // every file is checked against meta.json's sha256 before it is used; without SubtleCrypto (a page
  // served over plain http to another machine) the check cannot run, and the page says so
  const files = canCheckDigests() ? meta.meta.files : undefined;
  const unchecked = meta.meta.files === undefined ? 'meta.json lists no file hashes, so the model files were not checked for damage'
    : files === undefined ? 'this page is not in a secure context (no SubtleCrypto), so the model files were not checked for damage' : undefined;
  const tMeta = performance.now();
  // the tokenizer and the two models come side by side (the models' download is what the user waits for)
  const tokenizerRead = Promise.all([fetchJson(baseUrl, 'tokenizer.json', files), fetchJson(baseUrl, 'tokenizer_config.json', files)]);
  const modelsRead = loadModels(baseUrl, files, meta.meta.retrieval !== undefined);
  modelsRead.catch(() => undefined);   // awaited below: an early failure is not unhandled meanwhile
  // a broken tokenizer is said at once; the downloads still running then end unheard (the page
  // takes no progress once the load has failed)
  const [tokJson, tokConfig] = await tokenizerRead;
  let tokenizer: Tokenizer;
  try {
    tokenizer = new Tokenizer(tokJson as object, tokConfig as object);
  } catch (e) {
    throw new LoadError('corrupt', `tokenizer.json could not be read: ${message(e)}`);
  }
  const { denoiser, textEncoder, bank: bankBytes, cached } = await modelsRead;
  modelBytes = { denoiser, textEncoder };
  let bank: MotionBank | undefined;
  if (bankBytes) {
    try {
      bank = parseBank(JSON.parse(new TextDecoder().decode(bankBytes[0])), bankBytes[1]);
    } catch (e) {
      throw new LoadError('corrupt', `the motion bank could not be read: ${message(e)}`);
    }
  }
  const tFiles = performance.now();

  let fallback: string | undefined;
  let sessions: Awaited<ReturnType<typeof createSessions>> | undefined;
  const wantGpu = choice !== 'wasm';
  if (wantGpu) {
    if (await hasWebGpu()) {
      post({ type: 'loading', text: 'Starting WebGPU…' });
      try {
        sessions = await createSessions(meta, 'webgpu');
      } catch (e) {
        fallback = `WebGPU failed (${message(e)}); using WASM`;
      }
    } else if (choice === 'webgpu') {
      fallback = 'this browser has no WebGPU adapter; using WASM';
    }
  }
  if (!sessions) {
    post({ type: 'loading', text: 'Starting WASM…' });
    sessions = await createSessions(meta, 'wasm');
  }
  const tSessions = performance.now();
  post({ type: 'loading', text: 'Warming up…' });
  await warmUp(meta, tokenizer, sessions);
  loaded = { meta, tokenizer, ...sessions, bank };
  const tEnd = performance.now();
  const stages: LoadStages = { meta: tMeta - t0, files: tFiles - tMeta, sessions: tSessions - tFiles, warmup: tEnd - tSessions };
  post({ type: 'loaded', backend: sessions.backend, meta: meta.meta, loadMs: tEnd - t0, stages, fallback, unchecked, cached, actions: bank?.names });
}

const DOWNLOADING = 'Downloading the models…';
const FROM_CACHE = "Loading the models from this browser's cache…";

/** Both ONNX files and, with `withBank`, the motion bank's two files, from this browser's cache where it
 * holds a checked copy, else downloaded (and then kept there); a progress message per file as the bytes come. */
async function loadModels(baseUrl: string, files: Record<string, FileDigest> | undefined, withBank: boolean):
  Promise<{ denoiser: ArrayBuffer; textEncoder: ArrayBuffer; bank?: [ArrayBuffer, ArrayBuffer]; cached: boolean }> {
  // no digests, no cache: an unchecked copy could outlive a changed file under the same URL
  const store = files ? await openModelCache() : undefined;
  const names = ['denoiser.onnx', 'text_encoder.onnx', ...(withBank ? BANK_FILES : [])];
  const sources = await Promise.all(names.map((f) => modelSource(store, baseUrl, f, files)));
  const hits = sources.filter((s) => s.copy).map((s) => s.name);
  let status = hits.length === sources.length ? FROM_CACHE : hits.length ? `Downloading the models (${hits.join(', ')} from this browser's cache)…` : DOWNLOADING;
  post({ type: 'loading', text: status });
  const [denoiser, textEncoder, ...bank] = await Promise.all(sources.map((s) => modelFile(store, s, files, (p) => {
    // a damaged cached copy is fetched again: the status says so, the notices do not
    if (!p.cached && status === FROM_CACHE) post({ type: 'loading', text: (status = DOWNLOADING) });
    post({ type: 'progress', ...p });
  })));
  return { denoiser: denoiser.bytes, textEncoder: textEncoder.bytes, bank: withBank ? [bank[0].bytes, bank[1].bytes] : undefined,
    cached: denoiser.cached && textEncoder.cached && bank.every((b) => b.cached) };
}

/**
 * One text-encoder call and one denoiser call on the default prompt's and clip's shapes before the
 * page says "ready": onnxruntime's first run of a session allocates its buffers and (WASM) compiles
 * kernel paths, which otherwise lands on the user's first click (scripts/bench_browser.ts: "first").
 */
async function warmUp(meta: LoadedMeta, tokenizer: Tokenizer, s: Pick<Loaded, 'ort' | 'denoiser' | 'textEncoder'>): Promise<void> {
  const model = sessionModel(s.ort, meta, s.textEncoder, s.denoiser);
  const ids = tokenize(tokenizer, DEFAULT_SETTINGS.prompt, meta.meta.text.max_tokens).ids;
  await model.encodeText(ids);
  const T = paddedFrames(meta, Math.min(secondsToFrames(DEFAULT_SETTINGS.duration, meta.meta.fps), meta.meta.model.max_frames));   // the default control's
  const B = meta.guidanceInput ? 1 : 2, L = ids.length, C = meta.meta.text.dim;   // as core/generate runs it
  await model.denoise({
    B, T, L, x_t: new Float32Array(B * T * meta.joints * 12), t: new Array<number>(B).fill(0), words: new Float32Array(B * L * C),
    word_mask: new Uint8Array(B * L).fill(1), sentence: new Float32Array(B * C), frame_mask: new Uint8Array(B * T).fill(1),
    guidance: meta.guidanceInput ? [DEFAULT_SETTINGS.guidance] : undefined,
  });
}

type Hooks = Parameters<typeof generate>[3];
interface JobResult { joints: Float32Array; planted: Float32Array; frames: number; x2d: Float64Array; textMs: number; stepMs: number[]; extra?: Pick<Extract<FromWorker, { type: 'done' }>, 'windows' | 'offset' | 'retrieval'> }

/** The core request of a page's request: the bank and the prompt's side when retrieval is on and the bundle has a bank. */
function coreRequest<R extends { retrieval?: boolean }>(r: R, prompt: string): Omit<R, 'retrieval'> & Pick<GenerateRequest, 'retrieval'> {
  const { retrieval, ...rest } = r;
  return { ...rest, retrieval: (retrieval ?? true) && loaded?.bank ? { bank: loaded.bank, side: side(prompt) } : undefined };
}

/** A generation or an edit: tokenize, run `work` (once more on WASM if WebGPU fails), post started/step/done/cancelled. */
async function runJob(id: number, prompt: string, request: { sampler: GenerateRequest['sampler']; steps: number }, frames: number, windows: number,
  work: (model: Model, ids: number[], hooks: Hooks) => Promise<JobResult>): Promise<void> {
  if (!loaded) throw new Error('no model is loaded');
  if (visibleChars(prompt) === '') throw new Error('the prompt is empty');
  const job = { id, cancel: false };
  running = job;
  performance.clearMeasures(DENOISE_MEASURE);
  const t0 = performance.now();
  const tokens = tokenize(loaded.tokenizer, prompt, loaded.meta.meta.text.max_tokens);
  const timesteps = samplerTimesteps(request.sampler, loaded.meta.schedule.T, request.steps);
  const started = (k: number, f: number) => post({ type: 'started', id, numTokens: tokens.numTokens, kept: tokens.ids.length, truncated: tokens.truncated, english: tokens.english,
    frames: f, timesteps, window: windows > 1 ? { k, of: windows } : undefined });
  started(0, frames);
  performance.mark(JOB_STARTED_MARK, { detail: id });
  let lastStep = performance.now();
  const attempt = async () => {
    let k = 0;
    return work(timedDenoiser(sessionModel(loaded!.ort, loaded!.meta, loaded!.textEncoder, loaded!.denoiser)), tokens.ids, {
      checkpoint: async () => {
        await new Promise((r) => setTimeout(r, 0)); // let a cancel message in
        if (job.cancel) throw new Cancelled();
      },
      onStep: (s) => {
        // an edit's next window: the S-Fus view and the preview start again on its frames
        if (s.i === 0 && k++ > 0) started(k - 1, s.joints.length / (3 * loaded!.meta.joints));
        const now = performance.now();
        post({ type: 'step', id, i: s.i, total: s.total, t: s.t, joints: s.joints, alpha: s.alpha, ms: now - lastStep },
          [s.joints.buffer, s.alpha.data.buffer]);
        lastStep = now;
      },
    });
  };
  try {
    let result;
    try {
      result = await attempt();
    } catch (e) {
      if (e instanceof Cancelled || loaded.backend !== 'webgpu') throw e;
      // a failed WebGPU run: same request again on WASM (same seed, same result)
      post({ type: 'backend-fallback', from: 'webgpu', to: 'wasm', reason: message(e) });
      loaded = { ...loaded, ...(await createSessions(loaded.meta, 'wasm')) };
      result = await attempt();
    }
    performance.mark(JOB_DONE_MARK, { detail: id });
    const buffers = result.planted === result.joints ? [result.joints.buffer, result.x2d.buffer] : [result.joints.buffer, result.planted.buffer, result.x2d.buffer];
    post({ type: 'done', id, joints: result.joints, planted: result.planted, frames: result.frames, x2d: result.x2d, backend: loaded.backend, textMs: result.textMs,
      stepMs: result.stepMs, totalMs: performance.now() - t0, ...result.extra }, buffers);
  } catch (e) {
    if (e instanceof Cancelled) post({ type: 'cancelled', id });
    else throw e;
  } finally {
    if (running === job) running = null;
  }
}

async function runGenerate(id: number, prompt: string, request: Request): Promise<void> {
  if (!loaded) throw new Error('no model is loaded');
  await runJob(id, prompt, request, request.frames, 1, async (model, ids, hooks) => {
    const r = await generate(loaded!.meta, model, { ...coreRequest(request, prompt), ids }, hooks);
    const planted = (request.plantFeet ?? true) ? r.joints : shownOf(loaded!.meta, r.x2d, r.frames, true);
    return { joints: r.joints, planted, frames: r.frames, x2d: r.x2d, textMs: r.timings.textMs, stepMs: r.timings.stepMs, extra: { retrieval: r.retrieval } };
  });
}

/** The joints shown for a clip's x2d (core/motion.ts shownJoints on the loaded model's skeleton). */
function shownOf(meta: LoadedMeta, x2d: Float64Array, frames: number, plant: boolean, kept?: Parameters<typeof shownJoints>[7]): Float32Array {
  const { mean, std } = meta.meta.normalisation;
  return shownJoints(x2d, frames, meta.joints, mean, std, { parents: meta.skeleton.parents, offsets: meta.meta.skeleton.offsets }, plant, kept);
}

async function runEditJob(m: Extract<ToWorker, { type: 'edit' }>): Promise<void> {
  if (!loaded) throw new Error('no model is loaded');
  const meta = loaded.meta;
  const plan = planEdit(meta, m.edit, m.base);
  const { frames, mask, runs } = plan;
  await runJob(m.id, m.prompt, m.request, runs[0][1] - runs[0][0], runs.length, async (model, ids, hooks) => {
    const r = await runEdit(meta, model, { ...coreRequest(m.request, m.prompt), ids }, plan, hooks);
    const { stepMs, textMs } = r.last.timings;
    // the legs the edit keeps stay as the chain has them, planted and locked (core/motion.ts shownJoints, kept)
    const planted = shownOf(meta, r.x2d, frames, true, { joints: m.base.planted, frames: keptLegFrames(mask, frames, meta.joints) });
    const joints = (m.request.plantFeet ?? true) ? planted : shownOf(meta, r.x2d, frames, false);
    return { joints, planted, frames, x2d: r.x2d, textMs, stepMs,
      extra: { windows: r.windows, offset: { before: r.offsetBefore, after: r.offsetAfter }, retrieval: r.last.retrieval } };
  });
}

self.onmessage = (ev: MessageEvent<ToWorker>) => {
  const m = ev.data;
  if (m.type === 'generate' || m.type === 'edit') performance.mark(JOB_RECEIVED_MARK, { detail: m.id });
  switch (m.type) {
    case 'load':
      load(m.baseUrl, m.backend).catch((e: unknown) => {
        const kind: LoadFailure = e instanceof LoadError ? e.kind : 'runtime';
        post({ type: 'load-error', kind, message: message(e) });
      });
      break;
    case 'generate':
      if (running) running.cancel = true;
      queue = queue.then(() => runGenerate(m.id, m.prompt, m.request).catch((e: unknown) => post({ type: 'error', id: m.id, message: message(e) })));
      break;
    case 'edit':
      if (running) running.cancel = true;
      queue = queue.then(() => runEditJob(m).catch((e: unknown) => post({ type: 'error', id: m.id, message: message(e) })));
      break;
    case 'cancel':
      if (running?.id === m.id) running.cancel = true;
      break;
    case 'crash':
      if (import.meta.env.MODE === 'test') setTimeout(() => { throw new Error('crash requested by the test hook'); });
      break;
  }
};

