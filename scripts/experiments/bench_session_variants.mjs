// One-off measurement behind both sessions side by side, and the session options: docs/performance.md, "Static shapes and other levers, tried and not kept".
// Two questions about the page's model load (web/src/worker/generator.worker.ts createSessions), on
// onnxruntime-web's WASM build in Node; a benchmark, not a test (run it on an idle machine):
//     node scripts/experiments/bench_session_variants.mjs options  [--repeats 5]   session options, interleaved
//     node scripts/experiments/bench_session_variants.mjs parallel [--repeats 3]   both sessions in one thread vs two
//     node scripts/experiments/bench_session_variants.mjs order    [--repeats 5]   text encoder first vs denoiser first
// "options": the shipped denoiser's session created with each SessionOptions variant below, round
// robin after one warm session (so the wasm code is warm: in the browser the first session is cold),
// every time in ms, sorted. "parallel": each repeat in a fresh process image (a worker thread) that
// starts onnxruntime and creates the text encoder's and then the denoiser's session, against two
// worker threads that start it and create one session each at once (the text encoder on one
// thread, as a second page worker would); wall ms from start to both sessions up.
import { parseArgs } from 'node:util';
import { existsSync, readFileSync } from 'node:fs';
import { loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import { Worker, isMainThread, parentPort, workerData } from 'node:worker_threads';

const dist = new URL('../../node_modules/onnxruntime-web/dist/', import.meta.url);
const models = new URL('../../public/models/', import.meta.url);
const DENOISER = fileURLToPath(new URL('denoiser.onnx', models)), TEXT = fileURLToPath(new URL('text_encoder.onnx', models));
// the page keeps the text encoder's DequantizeLinear nodes (docs/design.md, "Text")
const optionsFor = (file) => ({ executionProviders: ['wasm'], graphOptimizationLevel: 'all',
  ...(file === TEXT ? { extra: { session: { disable_quant_qdq: '1' } } } : {}) });

async function startOrt(threads) {
  const ort = await import(new URL('ort.wasm.min.mjs', dist).href);
  ort.env.wasm.wasmPaths = fileURLToPath(dist);
  ort.env.wasm.numThreads = threads;
  return ort;
}

if (!isMainThread) {                       // one "parallel" worker: start onnxruntime, create its sessions
  const t0 = performance.now();
  const ort = await startOrt(workerData.threads);
  for (const file of workerData.files) await ort.InferenceSession.create(new Uint8Array(readFileSync(file)), optionsFor(file));
  parentPort.postMessage(performance.now() - t0);
} else {
  const { values, positionals } = parseArgs({ allowPositionals: true, options: { repeats: { type: 'string' } } });
  const mode = positionals[0];
  if (!['options', 'parallel', 'order'].includes(mode)) throw new Error('usage: node scripts/experiments/bench_session_variants.mjs options|parallel|order [--repeats N]');
  const repeats = Number(values.repeats ?? (mode === 'options' ? 5 : 3));
  if (!Number.isInteger(repeats) || repeats < 1) throw new Error(`--repeats ${values.repeats}: want a whole number, 1 or more`);
  for (const f of [DENOISER, TEXT]) if (!existsSync(f)) throw new Error(`${f}: no such file (the shipped model; run from a checkout with public/models)`);
  const row = (name, ms) => console.log(`${name.padEnd(34)} ${[...ms].sort((a, b) => a - b).map((x) => x.toFixed(0)).join(' ')} ms`);
  console.log(`onnxruntime-web WASM, load average ${loadavg().map((x) => x.toFixed(2)).join(', ')}`);
  if (mode === 'options') {
    const variants = {
      'as the page (level all)': {},
      'graphOptimizationLevel basic': { graphOptimizationLevel: 'basic' },
      'enableMemPattern false': { enableMemPattern: false },
      'enableCpuMemArena false': { enableCpuMemArena: false },
      'session.disable_prepacking': { extra: { session: { disable_prepacking: '1' } } },
      'freeDimensionOverrides B1 T196 L16': { freeDimensionOverrides: { B: 1, T: 196, L: 16 } },
    };
    const ort = await startOrt(2);
    const bytes = readFileSync(DENOISER);
    await (await ort.InferenceSession.create(new Uint8Array(bytes), optionsFor(DENOISER))).release();   // warm code
    const ms = Object.fromEntries(Object.keys(variants).map((k) => [k, []]));
    for (let r = 0; r < repeats; r++) {
      for (const [name, v] of Object.entries(variants)) {
        const t0 = performance.now();
        const session = await ort.InferenceSession.create(new Uint8Array(bytes), { ...optionsFor(DENOISER), ...v });
        ms[name].push(performance.now() - t0);
        await session.release();
      }
    }
    console.log(`denoiser.onnx session creation, 2 threads, ${repeats} rounds:`);
    for (const [name, a] of Object.entries(ms)) row(name, a);
  } else {
    const run = (files, threads) => new Promise((resolve, reject) => {
      const w = new Worker(new URL(import.meta.url), { workerData: { files, threads } });
      w.once('message', resolve);
      w.once('error', reject);
    });
    if (mode === 'order') {   // one thread each time, a fresh worker; the two orders alternate
      const textFirst = [], denoiserFirst = [];
      for (let r = 0; r < repeats; r++) {
        for (const [files, ms] of [[[TEXT, DENOISER], textFirst], [[DENOISER, TEXT], denoiserFirst]]) {
          const t0 = performance.now();
          await run(files, 2);
          ms.push(performance.now() - t0);
        }
      }
      row('text encoder, then denoiser', textFirst);
      row('denoiser, then text encoder', denoiserFirst);
      process.exit(0);
    }
    const one = [], two = [];
    for (let r = 0; r < repeats; r++) {
      let t0 = performance.now();
      await run([TEXT, DENOISER], 2);
      one.push(performance.now() - t0);
      t0 = performance.now();
      await Promise.all([run([TEXT], 1), run([DENOISER], 2)]);
      two.push(performance.now() - t0);
    }
    row('one thread: text, then denoiser', one);
    row('two threads side by side', two);
  }
  process.exit(0);
}
