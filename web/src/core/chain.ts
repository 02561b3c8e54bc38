/**
 * A chain of segments: one generation, then edits of its result (core/edit.ts), in the URL hash as
 * repeated `seg` entries so that a link reproduces the chain:
 *
 *   seg=gen~SEED~SECONDS,SAMPLER,STEPS,GUIDANCE~PROMPT     (first, exactly once)
 *   seg=extend~SEED~SECONDS~PROMPT                         (continue for SECONDS more)
 *   seg=between~SEED~FROM-TO~PROMPT                        (regenerate [FROM, TO) seconds)
 *   seg=part~SEED~PART~PROMPT                              (regenerate a body part, body_parts.json)
 *
 * The prompt comes last, so it may hold '~'. Every edit runs with the chain's sampler, steps and
 * guidance (the gen segment's). `parseChain` never throws: a bad entry is refused with a notice, and
 * the entries after it are dropped (each edit works on the motion the ones before it made).
 *
 * Seconds are the link's unit; the worker runs frames: `genFrames` and `editSpec` turn a segment into
 * what it runs (meta.ts secondsToFrames, the one place the page does that).
 */
import BODY_PARTS from '../../../python/tricmotion/body_parts.json';
import { DEFAULT_LIMITS, LIMITS, MAX_PROMPT_CHARS, MAX_SEED, SAMPLERS, onGrid, parseNumber, type Limits, type SamplerName } from './settings';
import type { EditSpec } from './edit';
import { secondsToFrames } from './meta';
import { visibleChars } from './text';

export const CHAIN_KEY = 'seg';
export const PART_NAMES = Object.keys(BODY_PARTS.parts);
export const MAX_SEGMENTS = LIMITS.chain_segments.max;
export const MAX_CHAIN_SECONDS = LIMITS.chain_seconds.max;

export interface RunSettings { sampler: SamplerName; steps: number; guidance: number }

export type Segment =
  | { kind: 'gen'; prompt: string; seed: number; seconds: number; run: RunSettings }
  | { kind: 'extend'; prompt: string; seed: number; seconds: number }
  | { kind: 'between'; prompt: string; seed: number; from: number; to: number }
  | { kind: 'part'; prompt: string; seed: number; part: string };

/** Seconds of the motion after every segment (extend adds, the others keep the length). */
export function chainSeconds(segments: readonly Segment[]): number {
  let s = 0;
  for (const seg of segments) if (seg.kind === 'gen') s = seg.seconds; else if (seg.kind === 'extend') s += seg.seconds;
  return onGrid(s, 0.01);
}

/** The frames a generation makes at the model's `fps`, at most its maxFrames. */
export function genFrames(seg: Extract<Segment, { kind: 'gen' }>, fps: number, maxFrames: number): number {
  return Math.min(secondsToFrames(seg.seconds, fps), maxFrames);
}

/** An edit segment as the worker runs it, in frames at the model's `fps` (core/edit.ts planEdit). */
export function editSpec(seg: Exclude<Segment, { kind: 'gen' }>, fps: number): EditSpec {
  switch (seg.kind) {
    case 'extend': return { kind: 'extend', frames: secondsToFrames(seg.seconds, fps) };
    case 'between': return { kind: 'between', start: secondsToFrames(seg.from, fps), stop: secondsToFrames(seg.to, fps) };
    case 'part': return { kind: 'part', part: seg.part };
  }
}

const num = parseNumber;
const int = (t: string) => { const v = parseNumber(t); return v !== null && Number.isInteger(v) && v >= 0 ? v : null; };

/** Why a segment cannot follow `before` (null: it can). Shared by the link and the page's buttons. */
export function segmentProblem(seg: Segment, before: readonly Segment[]): string | null {
  if (seg.kind === 'gen') return before.length ? 'a generation can only start the chain' : null;
  if (!before.length) return 'an edit needs a generated motion before it';
  if (before.length + 1 > MAX_SEGMENTS) return `the chain would have ${before.length + 1} segments (at most ${MAX_SEGMENTS})`;
  const length = chainSeconds(before);
  if (visibleChars(seg.prompt) === '') return 'the prompt is empty';
  switch (seg.kind) {
    case 'extend': {
      const { min, max } = LIMITS.extend_seconds;
      if (!(seg.seconds >= min && seg.seconds <= max)) return `adding ${seg.seconds} s is outside the ${min}-${max} s an extension adds`;
      const total = onGrid(length + seg.seconds, 0.01);
      if (total > MAX_CHAIN_SECONDS) return `the chain would be ${total} s long (at most ${MAX_CHAIN_SECONDS} s)`;
      return null;
    }
    case 'between':
      if (!(seg.to > seg.from)) return `the range ${seg.from.toFixed(2)}-${seg.to.toFixed(2)} s is empty: nothing left to generate (select a range on the player bar)`;
      if (seg.from < 0) return `the range starts at ${seg.from} s, before the clip`;
      if (seg.to > length + 1e-9) return `the range ends at ${seg.to.toFixed(2)} s, past the clip (${length.toFixed(2)} s)`;
      if (seg.from <= 1e-9 && seg.to >= length - 1e-9) return 'the range covers the whole clip, so nothing is kept: generate a new motion instead';
      return null;
    case 'part':
      if (!PART_NAMES.includes(seg.part)) return `unknown body part "${seg.part}" (one of ${PART_NAMES.join(', ')})`;
      return null;
  }
}

export function serializeSegment(seg: Segment): string {
  const arg = seg.kind === 'gen' ? `${seg.seconds},${seg.run.sampler},${seg.run.steps},${seg.run.guidance}`
    : seg.kind === 'extend' ? String(seg.seconds)
      : seg.kind === 'between' ? `${seg.from.toFixed(2)}-${seg.to.toFixed(2)}` : seg.part;
  return `${seg.kind}~${seg.seed}~${arg}~${seg.prompt}`;
}

/** The hash entries (without '#', each `seg=...`), to append to serializeSettings'. */
export function serializeChain(segments: readonly Segment[]): string {
  const p = new URLSearchParams();
  for (const s of segments) p.append(CHAIN_KEY, serializeSegment(s));
  return p.toString();
}

function parseSegment(raw: string, limits: Limits): Segment | string {
  const parts = raw.split('~');
  if (parts.length < 4) return 'not kind~seed~argument~prompt';
  const [kind, seedText, arg] = parts;
  const prompt = parts.slice(3).join('~');
  if (prompt.length > MAX_PROMPT_CHARS) return `its prompt is longer than ${MAX_PROMPT_CHARS} characters`;
  const seed = int(seedText);
  if (seed === null || seed > MAX_SEED) return `its seed "${seedText}" is not a whole number in 0-${MAX_SEED}`;
  switch (kind) {
    case 'gen': {
      const [s, sampler, steps, g, ...rest] = arg.split(',');
      const seconds = num(s ?? '');
      const st = int(steps ?? '');
      const gv = num(g ?? '');
      if (rest.length || seconds === null || st === null || gv === null || !(SAMPLERS as readonly string[]).includes(sampler))
        return `its settings "${arg}" are not SECONDS,SAMPLER,STEPS,GUIDANCE`;
      if (seconds < limits.minDuration || seconds > limits.maxDuration) return `its length ${seconds} s is outside ${limits.minDuration}-${limits.maxDuration} s`;
      if (st < 1 || st > limits.maxSteps) return `its steps ${st} are outside 1-${limits.maxSteps}`;
      if (gv < LIMITS.guidance.min || gv > limits.maxGuidance) return `its guidance ${gv} is outside ${LIMITS.guidance.min}-${limits.maxGuidance}`;
      return { kind, prompt, seed, seconds: onGrid(seconds, LIMITS.seconds.step), run: { sampler: sampler as SamplerName, steps: st, guidance: onGrid(gv, LIMITS.guidance.step) } };
    }
    case 'extend': {
      const seconds = num(arg);
      if (seconds === null) return `its seconds "${arg}" are not a number`;
      return { kind, prompt, seed, seconds: onGrid(seconds, LIMITS.extend_seconds.step) };
    }
    case 'between': {
      const m = /^(\d+(?:\.\d+)?)-(\d+(?:\.\d+)?)$/.exec(arg);
      if (!m) return `its range "${arg}" is not FROM-TO in seconds`;
      return { kind, prompt, seed, from: Number(m[1]), to: Number(m[2]) };
    }
    case 'part':
      return { kind, prompt, seed, part: arg };
    default:
      return `its kind "${kind}" is not one of gen, extend, between, part`;
  }
}

const shorten = (t: string, n = 40) => (t.length > n ? `${t.slice(0, n)}…` : t);

/** The chain in a hash's `seg` entries; bad entries -> a notice, and the chain stops before them.
 * `limits` are the page's for the loaded model (a guidance-distilled student's maxGuidance, its chain's
 * maxSteps), so a link made for another model is checked again when a model loads (ui/app.ts applyModel). */
export function parseChain(hash: string, limits: Limits = DEFAULT_LIMITS): { segments: Segment[]; notices: string[] } {
  const body = hash.startsWith('#') ? hash.slice(1) : hash;
  let raws: string[];
  try {
    raws = new URLSearchParams(body).getAll(CHAIN_KEY);
  } catch {
    return { segments: [], notices: [] };
  }
  const segments: Segment[] = [];
  const notices: string[] = [];
  if (raws.length > MAX_SEGMENTS)
    notices.push(`The link's chain has ${raws.length} segments (at most ${MAX_SEGMENTS}); using the first ${MAX_SEGMENTS}.`);
  for (const [i, raw] of raws.slice(0, MAX_SEGMENTS).entries()) {
    const seg = parseSegment(raw, limits);
    const why = typeof seg === 'string' ? seg : segmentProblem(seg, segments);
    if (why !== null) {
      const dropped = Math.min(raws.length, MAX_SEGMENTS) - i;
      notices.push(`Chain segment ${i + 1} "${shorten(raw)}" in the link is refused: ${why}; ${dropped === 1 ? 'it was' : `it and the ${dropped - 1} after it were`} dropped.`);
      break;
    }
    segments.push(seg as Segment);
  }
  if (segments.length === 1 && raws.length === 1) return { segments: [], notices }; // a lone gen is the plain settings
  return { segments, notices };
}
