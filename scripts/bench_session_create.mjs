// Session creation time of ONNX files on onnxruntime-web's WASM build (run in Node), the step of the
// page's model load between "files in memory" and "warm-up" (web/src/worker/generator.worker.ts
// createSessions), at the page's settings and with the graph optimisation off:
//     node scripts/bench_session_create.mjs public/models/denoiser.onnx [other.onnx ...] [--threads 2] [--repeats 4] [--fixed B=1,T=196,L=16]
// --fixed also times each file with those free dimensions fixed (freeDimensionOverrides: static shapes;
// docs/design.md, "Runtime facts").
// A file written by onnxruntime's offline optimisation (python: SessionOptions.optimized_model_filepath)
// shows what shipping a pre-optimised graph would save at load. A benchmark, not a test: run it on
// an idle machine; it prints every repeat's milliseconds and the median.
import { parseArgs } from 'node:util';
import { readFileSync } from 'node:fs';
import { loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';

const { values, positionals } = parseArgs({ allowPositionals: true, options: { threads: { type: 'string', default: '2' }, repeats: { type: 'string', default: '4' }, fixed: { type: 'string' } } });
const fixed = values.fixed ? Object.fromEntries(values.fixed.split(',').map((kv) => { const [k, v] = kv.split('='); if (!k || !(Number(v) > 0)) throw new Error(`--fixed ${values.fixed}: want NAME=N,...`); return [k, Number(v)]; })) : undefined;
if (!positionals.length) throw new Error('usage: node scripts/bench_session_create.mjs FILE.onnx [...] [--threads 2] [--repeats 4] [--fixed B=1,T=196,L=16]');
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
  const variants = [['all'], ['disabled'], ...(fixed ? [['all', fixed]] : [])];
  for (const [level, overrides] of variants) {
    const ms = [];
    for (let i = 0; i < Number(values.repeats); i++) {
      const t0 = performance.now();
      const session = await ort.InferenceSession.create(new Uint8Array(bytes), { executionProviders: ['wasm'], graphOptimizationLevel: level, ...extra,
        ...(overrides ? { freeDimensionOverrides: overrides } : {}) });
      ms.push(performance.now() - t0);
      await session.release();
    }
    console.log(`${file}  graphOptimizationLevel ${level.padEnd(8)}${overrides ? `  fixed ${values.fixed}` : ''}  ${ms.map((x) => x.toFixed(0)).join(' ')} ms  (median ${median(ms).toFixed(0)})`);
  }
}
