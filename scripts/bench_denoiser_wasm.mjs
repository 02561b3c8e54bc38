// Denoiser call time of ONNX files on onnxruntime-web's WASM build (run in Node: the page's kernels
// without the page) next to onnxruntime-node, at the page's shapes (B = 2, T = 196, L = 8; B = 1 and the
// scale 2 for a guidance-distilled denoiser, one with a `guidance` input, as the page runs it):
//     node scripts/bench_denoiser_wasm.mjs public/models/denoiser.onnx [other.onnx ...] [--threads 2] [--calls 20] [--static] [--no-spin] [--inter-op N]
// --static adds a row per file with the session's free dimensions fixed to these shapes
// (freeDimensionOverrides: B, T, L), so onnxruntime can fold the graph's Shape/Gather/Concat chains.
// --no-spin: the intra-op threads sleep between work instead of spinning (session.intra_op.allow_spinning 0).
// --inter-op N: both runtimes run independent nodes side by side on N inter-op threads
// (executionMode 'parallel'; the three branches of a block are independent).
// A benchmark, not a test: run it on an idle machine; it prints the median and min per call and the
// largest difference of x0 from the first file's (parity of a quantised or rewritten graph).
import * as ortNode from 'onnxruntime-node';
import { parseArgs } from 'node:util';
import { readFileSync } from 'node:fs';
import { loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';

const { values, positionals } = parseArgs({ allowPositionals: true, options: { threads: { type: 'string', default: '2' }, calls: { type: 'string', default: '20' }, static: { type: 'boolean', default: false }, 'no-spin': { type: 'boolean', default: false }, 'inter-op': { type: 'string' } } });
const threads = Number(values.threads), calls = Number(values.calls);
if (values['inter-op'] !== undefined && !(Number.isInteger(Number(values['inter-op'])) && Number(values['inter-op']) >= 1))
  throw new Error(`--inter-op ${values['inter-op']}: want a whole number of threads, 1 or more`);
// the WASM-only build, loaded from its files (the bundle would fetch its .wasm over http)
const dist = new URL('../node_modules/onnxruntime-web/dist/', import.meta.url);
const ortWeb = await import(new URL('ort.wasm.min.mjs', dist).href);
ortWeb.env.wasm.wasmPaths = fileURLToPath(dist);
ortWeb.env.wasm.numThreads = threads;
const T = 196, L = 8, J = 22, C = 384;
let seed = 1;
const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
function feeds(ort, B, guided) {
  const f32 = (n) => Float32Array.from({ length: n }, rand);
  return {
    ...(guided ? { guidance: new ort.Tensor('float32', new Float32Array(B).fill(2), [B]) } : {}),
    x_t: new ort.Tensor('float32', f32(B * T * J * 12), [B, T, J, 12]),
    t: new ort.Tensor('int64', new BigInt64Array(B).fill(30n), [B]),
    words: new ort.Tensor('float32', f32(B * L * C), [B, L, C]),
    word_mask: new ort.Tensor('bool', Uint8Array.from({ length: B * L }, () => 1), [B, L]),
    sentence: new ort.Tensor('float32', f32(B * C), [B, C]),
    frame_mask: new ort.Tensor('bool', Uint8Array.from({ length: B * T }, () => 1), [B, T]),
  };
}
const batchOf = (session) => (session.inputNames.includes('guidance') ? 1 : 2);
async function time(ort, session) {
  seed = 1;
  const inputs = feeds(ort, batchOf(session), session.inputNames.includes('guidance'));
  for (let i = 0; i < 3; i++) await session.run(inputs);
  const ms = [];
  let x0;
  for (let i = 0; i < calls; i++) {
    const t0 = performance.now();
    x0 = (await session.run(inputs)).x0.data;
    ms.push(performance.now() - t0);
  }
  ms.sort((a, b) => a - b);
  return { median: ms[ms.length >> 1], min: ms[0], x0 };
}
console.log(`load ${loadavg().map((v) => v.toFixed(2)).join(' ')}; ${threads} threads${values['no-spin'] ? ', no spinning' : ''}${values['inter-op'] ? `, parallel execution on ${values['inter-op']} inter-op threads` : ''}, ${calls} calls, T=${T} L=${L}`);
let reference;
for (const file of positionals) {
  const bytes = readFileSync(file);
  const B = batchOf(await ortNode.InferenceSession.create(bytes));
  for (const fixed of values.static ? [false, true] : [false]) {
    const extra = { ...(fixed ? { freeDimensionOverrides: { B, T, L } } : {}),
      ...(values['no-spin'] ? { extra: { session: { intra_op: { allow_spinning: '0' } } } } : {}),
      ...(values['inter-op'] ? { executionMode: 'parallel', interOpNumThreads: Number(values['inter-op']) } : {}) };
    const web = await time(ortWeb, await ortWeb.InferenceSession.create(bytes, { executionProviders: ['wasm'], graphOptimizationLevel: 'all', ...extra }));
    const node = await time(ortNode, await ortNode.InferenceSession.create(bytes, { intraOpNumThreads: threads, graphOptimizationLevel: 'all', ...extra }));
    reference ??= web.x0;
    let diff = reference.length === web.x0.length ? 0 : NaN;   // NaN: another batch (a student against a guided graph)
    for (let i = 0; i < reference.length && !Number.isNaN(diff); i++) diff = Math.max(diff, Math.abs(reference[i] - web.x0[i]));
    console.log(`${file}${fixed ? ' static B,T,L' : ''} (${(bytes.length / 1e6).toFixed(2)} MB, B=${B}): wasm median ${web.median.toFixed(1)} ms (min ${web.min.toFixed(1)}), node median ${node.median.toFixed(1)} ms (min ${node.min.toFixed(1)}), wasm/node ${(web.median / node.median).toFixed(2)}x; x0 max abs diff vs the first ${diff.toExponential(2)}`);
  }
}
