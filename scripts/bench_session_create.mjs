// Session creation time of ONNX files on onnxruntime-web's WASM build (run in Node), the step of the
// page's model load between "files in memory" and "warm-up" (web/src/worker/generator.worker.ts
// createSessions), at the page's settings and with the graph optimisation off:
//     node scripts/bench_session_create.mjs public/models/denoiser.onnx [other.onnx ...] [--threads 2] [--repeats 4]
// A file written by onnxruntime's offline optimisation (python: SessionOptions.optimized_model_filepath)
// shows what shipping a pre-optimised graph would save at load. A benchmark, not a test: run it on
// an idle machine; it prints every repeat's milliseconds and the median.
import { parseArgs } from 'node:util';
import { readFileSync } from 'node:fs';
import { loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';

const { values, positionals } = parseArgs({ allowPositionals: true, options: { threads: { type: 'string', default: '2' }, repeats: { type: 'string', default: '4' } } });
if (!positionals.length) throw new Error('usage: node scripts/bench_session_create.mjs FILE.onnx [...] [--threads 2] [--repeats 4]');
const dist = new URL('../node_modules/onnxruntime-web/dist/', import.meta.url);
const ort = await import(new URL('ort.wasm.min.mjs', dist).href);
ort.env.wasm.wasmPaths = fileURLToPath(dist);
ort.env.wasm.numThreads = Number(values.threads);
const median = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)];
console.log(`onnxruntime-web ${ort.env.versions?.web ?? ''} WASM, ${values.threads} threads; load average ${loadavg().map((x) => x.toFixed(2)).join(', ')}`);
for (const file of positionals) {
  const bytes = readFileSync(file);
  // the page keeps the text encoder's DequantizeLinear nodes (docs/design.md, "Text")
  const extra = /text_encoder/.test(file) ? { extra: { session: { disable_quant_qdq: '1' } } } : {};
  for (const level of ['all', 'disabled']) {
    const ms = [];
    for (let i = 0; i < Number(values.repeats); i++) {
      const t0 = performance.now();
      const session = await ort.InferenceSession.create(new Uint8Array(bytes), { executionProviders: ['wasm'], graphOptimizationLevel: level, ...extra });
      ms.push(performance.now() - t0);
      await session.release();
    }
    console.log(`${file}  graphOptimizationLevel ${level.padEnd(8)}  ${ms.map((x) => x.toFixed(0)).join(' ')} ms  (median ${median(ms).toFixed(0)})`);
  }
}
