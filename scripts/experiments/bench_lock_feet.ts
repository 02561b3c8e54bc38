// One-off measurement behind plantFeet and lockFeet per shown clip in Node: docs/performance.md, "Static shapes and other levers, tried and not kept" ("Where the page stands with locked feet").
/**
 * What the page's foot steps cost per shown clip (web/src/core/motion.ts plantFeet, lockFeet), in Node:
 *
 *     node -e "import('vite').then((v) => v.runnerImport('./scripts/experiments/bench_lock_feet.ts', { configFile: false }))" -- [--frames 196] [--calls 200]
 *
 * The clip is tests/golden/motion.json's "sliding" case (a real motion whose feet slide) repeated to
 * --frames frames; each function runs --calls times after 20 warm-up calls. A benchmark, not a test.
 */
import { readFileSync } from 'node:fs';
import { parseArgs } from 'node:util';
import { lockFeet, plantFeet } from '../../web/src/core/motion';

function fail(message: string): never {
  console.error(`bench_lock_feet: ${message}`);
  process.exit(2);
}
let values: { frames?: string; calls?: string } = {};
try {
  ({ values } = parseArgs({ args: process.argv.slice(1).filter((a) => a !== '--'), options: { frames: { type: 'string', default: '196' }, calls: { type: 'string', default: '200' } } }));
} catch (e) {
  fail((e as Error).message);
}
const F = Number(values.frames), calls = Number(values.calls);
if (!Number.isInteger(F) || F < 2 || F > 100_000) fail(`--frames must be an integer in 2..100000, got ${values.frames}`);
if (!Number.isInteger(calls) || calls < 1) fail(`--calls must be a positive integer, got ${values.calls}`);
const golden = JSON.parse(readFileSync(new URL('../../tests/golden/motion.json', import.meta.url), 'utf8'));
const c = golden.cases.find((x: { name: string }) => x.name === 'sliding');
const J = 22;
const joints = new Float32Array(F * J * 3), contacts = new Uint8Array(F * 4);
for (let f = 0; f < F; f++) {
  const g = f % c.frames;
  joints.set(c.planted.slice(g * J * 3, (g + 1) * J * 3), f * J * 3);
  contacts.set(c.contacts.slice(g * 4, (g + 1) * 4), f * 4);
}
const time = (fn: () => unknown) => {
  for (let i = 0; i < 20; i++) fn();
  const t0 = performance.now();
  for (let i = 0; i < calls; i++) fn();
  return (performance.now() - t0) / calls;
};
const lock = time(() => lockFeet(joints, contacts, F, J));
const plant = time(() => plantFeet(joints, contacts, F, J));
console.log(`${F} frames, ${calls} calls each: lockFeet ${lock.toFixed(3)} ms, plantFeet ${plant.toFixed(3)} ms per clip`);
