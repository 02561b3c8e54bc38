/** Messages between the page and the generator worker. */
import type { FileProgress } from '../core/download';
import type { EditSpec } from '../core/edit';
import type { GenerateRequest } from '../core/generate';
import type { ModelMeta } from '../core/meta';
import type { RetrievalInfo } from '../core/retrieval';
import type { StepAlpha } from '../core/sfus';

export type BackendName = 'webgpu' | 'wasm';

export type ToWorker =
  | { type: 'load'; baseUrl: string; backend: 'auto' | BackendName }
  | { type: 'generate'; id: number; prompt: string; request: Request }
  /** an edit of `base` (the shown motion or chain: normalised 2D layout (frames, J, 12), and its planted
   * and locked joints (frames, J, 3), whose legs the edit keeps where it keeps them) by core/edit.ts runEdit */
  | { type: 'edit'; id: number; prompt: string; request: Omit<Request, 'frames'>; edit: EditSpec; base: { x2d: Float64Array; frames: number; planted: Float32Array } }
  | { type: 'cancel'; id: number }
  | TestHook;

/** A generation's settings as the page sends them (the clip's length in frames); retrieval: guide it with the bundle's motion bank
 * when it has one (core/retrieval.ts; default true); the worker adds the bank and the prompt's side. */
export type Request = Omit<GenerateRequest, 'ids' | 'known' | 'knownMask' | 'retrieval'> & { retrieval?: boolean };

/** What an edit regenerates, in frames (core/edit.ts, whose planEdit the worker runs). */
export type { EditSpec };

/** Test builds only (`npm run build:test`, Vite mode "test"): throw outside any handler so the page
 * sees a worker crash. A production build drops its handler (`import.meta.env.MODE` is constant). */
export type TestHook = { type: 'crash' };

/** Why loading failed: missing files (no model exported yet), corrupt files, or the runtime. */
export type LoadFailure = 'missing' | 'corrupt' | 'runtime';

export type FromWorker =
  | { type: 'loading'; text: string }
  /** bytes of one ONNX model file read so far (network or this browser's cache, worker/model-files.ts) */
  | ({ type: 'progress' } & FileProgress)
  /** unchecked: why the files could not be checked against meta.json's sha256 (undefined: they were);
   * cached: both model files came from this browser's cache */
  /** stages: where loadMs went, in ms (LoadStages) */
  | { type: 'loaded'; backend: BackendName; meta: ModelMeta; loadMs: number; stages: LoadStages; fallback?: string; unchecked?: string; cached: boolean;
      /** the actions the model was trained on, in words (the motion bank's), when the bundle has a bank */
      actions?: string[] }
  | { type: 'load-error'; kind: LoadFailure; message: string }
  /** a generation began: its prompt's token count (before/after truncation), whether it has an English
   * word for the model to read, frames and timesteps;
   * an edit posts one per window (window k of windows, frames of that window) */
  | { type: 'started'; id: number; numTokens: number; kept: number; truncated: boolean; english: boolean; frames: number; timesteps: number[]; window?: { k: number; of: number } }
  | { type: 'step'; id: number; i: number; total: number; t: number; joints: Float32Array; alpha: StepAlpha; ms: number }
  /** x2d: the motion's normalised 2D layout (frames, J, 12), what an edit of it starts from; joints: as asked
   * (plantFeet on or off); planted: with planted and locked feet either way (the chain keeps them); windows: an edit's */
  | { type: 'done'; id: number; joints: Float32Array; planted: Float32Array; frames: number; x2d: Float64Array; backend: BackendName; textMs: number; stepMs: number[]; totalMs: number;
      windows?: [number, number][]; offset?: { before: { metres: number; degrees: number }; after: { metres: number; degrees: number } };
      /** what retrieval found for the prompt (the last window's, for an edit), when the bundle has a bank */
      retrieval?: RetrievalInfo }
  | { type: 'cancelled'; id: number }
  | { type: 'backend-fallback'; from: BackendName; to: BackendName; reason: string }
  | { type: 'error'; id: number; message: string };

/** User Timing entries in the worker (scripts/bench_browser.ts reads them) */
export const SESSIONS_MARK = 'tricmotion:sessions';      // detail: SessionsMark
export const DENOISE_MEASURE = 'tricmotion:denoise';     // one per denoiser call of the current generation
/** worker marks of a job (detail: the job id): its message arrived; its "started" message was posted;
 * scripts/bench_browser.ts puts them on the page's clock (performance.timeOrigin) to split click -> started. */
export const JOB_RECEIVED_MARK = 'tricmotion:job-received';
export const JOB_STARTED_MARK = 'tricmotion:job-started';
export const JOB_DONE_MARK = 'tricmotion:job-done';   // its "done" message is about to be posted
/** ms: the session creation's parts (importing onnxruntime's JS; the first session, which also
 * fetches and compiles onnxruntime's .wasm; the second) */
export interface SessionsMark { backend: BackendName; wasmThreads: number; ms: { runtime: number; textEncoder: number; denoiser: number } }

/** The worker's load, stage by stage (ms, in this order; they add up to loadMs): meta.json; the
 * tokenizer and both ONNX files, fetched (or read from the cache) and checked side by side; the two
 * onnxruntime sessions (a failed WebGPU try included); the warm-up calls. */
export interface LoadStages { meta: number; files: number; sessions: number; warmup: number }
