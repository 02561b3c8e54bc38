// One-off measurement behind the operator-by-operator table: docs/performance.md, "Roofline: where a denoiser call goes".
// Where a denoiser call's time goes, operator by operator, on onnxruntime-web's WASM build (in Node)
// and on onnxruntime-node, both with onnxruntime's own profiler, at the page's shapes (B = 1 and the
// scale 2 for a guidance-distilled denoiser, else B = 2; T = 196, L = 8):
//     node scripts/experiments/profile_denoiser_ops.mjs [public/models/denoiser.onnx] [--threads 1] [--calls 12] [--top 16]
// Prints, per operator type, ms per call on each runtime and their ratio (docs/performance.md, "Roofline"). The
// profiler adds its own cost, so the totals are above bench_denoiser_wasm.mjs's; the first call is
// left out. A benchmark, not a test: run it on an idle machine.
import * as ortNode from 'onnxruntime-node';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const { values, positionals } = parseArgs({ allowPositionals: true, options: {
  threads: { type: 'string', default: '1' }, calls: { type: 'string', default: '12' }, top: { type: 'string', default: '16' }, child: { type: 'boolean', default: false } } });
const file = positionals[0] ?? fileURLToPath(new URL('../../public/models/denoiser.onnx', import.meta.url));
const threads = Number(values.threads), calls = Number(values.calls);
for (const [name, v] of [['threads', threads], ['calls', calls], ['top', Number(values.top)]])
  if (!Number.isInteger(v) || v < 1) { console.error(`--${name} ${values[name]}: want a whole number, 1 or more`); process.exit(2); }
if (!existsSync(file)) { console.error(`${file}: no such file (want an exported denoiser.onnx)`); process.exit(2); }
const T = 196, L = 8, J = 22, C = 384;

function feeds(ort, inputNames) {
  const guided = inputNames.includes('guidance'), B = guided ? 1 : 2;
  let seed = 1;
  const f32 = (n) => Float32Array.from({ length: n }, () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1);
  return {
    ...(guided ? { guidance: new ort.Tensor('float32', new Float32Array(B).fill(2), [B]) } : {}),
    x_t: new ort.Tensor('float32', f32(B * T * J * 12), [B, T, J, 12]),
    t: new ort.Tensor('int64', new BigInt64Array(B).fill(25n), [B]),
    words: new ort.Tensor('float32', f32(B * L * C), [B, L, C]),
    word_mask: new ort.Tensor('bool', new Uint8Array(B * L).fill(1), [B, L]),
    sentence: new ort.Tensor('float32', f32(B * C), [B, C]),
    frame_mask: new ort.Tensor('bool', new Uint8Array(B * T).fill(1), [B, T]),
  };
}

async function profiled(ort, session) {
  const inputs = feeds(ort, session.inputNames);
  for (let i = 0; i < calls + 1; i++) await session.run(inputs);
  session.endProfiling();
}

/** onnxruntime's trace events -> { op type: ms per call }, the first model_run left out */
function perOp(events) {
  const runs = events.filter((e) => e.name === 'model_run').sort((a, b) => a.ts - b.ts);
  const from = runs[1].ts, out = {};
  for (const e of events)
    if (e.cat === 'Node' && e.name.endsWith('_kernel_time') && e.ts >= from) out[e.args.op_name] = (out[e.args.op_name] ?? 0) + e.dur / 1000 / (runs.length - 1);
  return out;
}

if (values.child) {
  // onnxruntime-web writes its trace to stdout; the parent reads it
  const dist = new URL('../../node_modules/onnxruntime-web/dist/', import.meta.url);
  const ort = await import(new URL('ort.wasm.min.mjs', dist).href);
  ort.env.wasm.wasmPaths = fileURLToPath(dist);
  ort.env.wasm.numThreads = threads;
  await profiled(ort, await ort.InferenceSession.create(new Uint8Array(readFileSync(file)), { executionProviders: ['wasm'], graphOptimizationLevel: 'all', enableProfiling: true }));
  await new Promise((r) => setTimeout(r, 200));
  process.exit(0);
}

const out = execFileSync(process.execPath, [fileURLToPath(import.meta.url), file, '--child', '--threads', String(threads), '--calls', String(calls)], { encoding: 'utf8', maxBuffer: 1 << 30 });
const start = out.indexOf('[');
if (start < 0) throw new Error('onnxruntime-web printed no profile');
let depth = 0, end = start;
for (; end < out.length; end++) { if (out[end] === '[') depth++; else if (out[end] === ']' && --depth === 0) break; }
const wasm = perOp(JSON.parse(out.slice(start, end + 1)));

const dir = mkdtempSync(join(tmpdir(), 'tricmotion-profile-'));
let native;
try {
  await profiled(ortNode, await ortNode.InferenceSession.create(file, { intraOpNumThreads: threads, graphOptimizationLevel: 'all', enableProfiling: true, profileFilePrefix: join(dir, 'node') }));
  const [trace] = readdirSync(dir);
  native = perOp(JSON.parse(readFileSync(join(dir, trace), 'utf8')));
} finally {
  rmSync(dir, { recursive: true, force: true });
}
const sum = (o) => Object.values(o).reduce((a, b) => a + b, 0);
console.log(`${file}, ${threads} thread(s), ${calls} profiled calls each; ms per call by operator type (onnxruntime's profiler)`);
console.log(`| op | WASM ms | share | node ms | share | WASM / node |\n|---|---|---|---|---|---|`);
for (const op of Object.keys(wasm).sort((a, b) => wasm[b] - wasm[a]).slice(0, Number(values.top)))
  console.log(`| ${op} | ${wasm[op].toFixed(2)} | ${(100 * wasm[op] / sum(wasm)).toFixed(1)}% | ${(native[op] ?? 0).toFixed(2)} | ${(100 * (native[op] ?? 0) / sum(native)).toFixed(1)}% | ${native[op] ? (wasm[op] / native[op]).toFixed(1) + 'x' : '-'} |`);
console.log(`| all | ${sum(wasm).toFixed(1)} | | ${sum(native).toFixed(1)} | | ${(sum(wasm) / sum(native)).toFixed(1)}x |`);
