/**
 * Generation settings and their URL-hash form.
 *
 * Every control of the page lives in the hash (`#prompt=...&duration=6&sampler=dpm&...`) so a link
 * reproduces a result. `parseSettings` never throws: a number outside its range is replaced by the
 * nearest end of the range, any other odd value by its default, and each leaves a notice that names
 * the key, the value it refused, why, and the value used instead.
 */

import LIMITS from '../../../python/tricmotion/limits.json';

/** The one table of limits, shared with the CLI (python/tricmotion/limits.json). */
export { LIMITS };

export const SAMPLERS = ['ddpm', 'ddim', 'dpm'] as const;
export type SamplerName = (typeof SAMPLERS)[number];

export const BACKENDS = ['auto', 'webgpu', 'wasm'] as const;
export type BackendChoice = (typeof BACKENDS)[number];

export interface Settings {
  prompt: string;
  /** clip length in seconds */
  duration: number;
  sampler: SamplerName;
  /** denoising steps (DDIM / DPM-Solver++); DDPM always walks the full chain */
  steps: number;
  /** classifier-free guidance scale g in u + g (c - u) */
  guidance: number;
  /** seed of the Gaussian generator, an integer in [0, 2^32) */
  seed: number;
  backend: BackendChoice;
  /** plant the feet of what is shown and exported (core/motion.ts plantFeet); `plant=1|0` in the link */
  plant: boolean;
}

/** Ranges the page accepts. `maxSteps` is the model's chain length once meta.json is loaded. */
export interface Limits {
  minDuration: number;
  maxDuration: number;
  maxSteps: number;
  maxGuidance: number;
}

export const DEFAULT_LIMITS: Limits = {
  minDuration: LIMITS.seconds.min, maxDuration: LIMITS.seconds.max, maxSteps: LIMITS.steps.max, maxGuidance: LIMITS.guidance.max,
};

export const DEFAULT_SETTINGS: Settings = {
  prompt: 'a person walks forward and waves with the right hand',
  duration: LIMITS.seconds.default,
  sampler: 'dpm',
  steps: LIMITS.steps.default,
  guidance: LIMITS.guidance.default,
  seed: LIMITS.seed.default,
  backend: 'auto',
  plant: true,
};

export const MAX_SEED = LIMITS.seed.max;
/** Longest prompt (characters) the page takes; the tokenizer limit is enforced later, in tokens. */
export const MAX_PROMPT_CHARS = LIMITS.prompt_chars.max;
/**
 * A prompt cut to MAX_PROMPT_CHARS (UTF-16 units, as a textarea counts): the text kept and how many
 * characters were left out (0: it fits). A character made of two units (an emoji) is not split.
 */
export function cutPrompt(text: string, max = MAX_PROMPT_CHARS): { text: string; cut: number } {
  if (text.length <= max) return { text, cut: 0 };
  let end = max;
  const last = text.charCodeAt(end - 1);
  if (last >= 0xd800 && last <= 0xdbff) end--;   // the first half of a pair: keep neither half
  return { text: text.slice(0, end), cut: [...text.slice(end)].length };
}

/** Longest link hash the page reads (a link the page writes always fits: the prompt's limit is in characters). */
export const MAX_LINK_CHARS = LIMITS.link_chars.max;
/** At most this many notices about one link; the rest are counted. */
export const MAX_LINK_NOTICES = LIMITS.link_notices.max;

/** `value` rounded half up to `step` (as the CLI's limits.on_grid). */
export function onGrid(value: number, step: number): number {
  const inverse = Math.round(1 / step);
  return Math.floor(value * inverse + 0.5) / inverse;
}

export interface ParsedSettings {
  settings: Settings;
  /** one human-readable line per refused or ignored entry */
  notices: string[];
}

type Field = keyof Settings;
const FIELDS: readonly Field[] = ['prompt', 'duration', 'sampler', 'steps', 'guidance', 'seed', 'backend', 'plant'];

/** A field's value as the link writes it (booleans as 1 / 0). */
function formatField(value: Settings[Field]): string {
  return typeof value === 'boolean' ? (value ? '1' : '0') : String(value);
}

/** A field's value as a notice says it: the duration with its unit. */
function sayField(field: Field, value: Settings[Field]): string {
  return field === 'duration' ? `${formatField(value)} s` : formatField(value);
}

/** A decimal number as people write it, an exponent allowed ("9.8", "-3", "1e9"); null for anything
 * else (empty, "NaN", "Infinity", "0x10"). */
export function parseNumber(text: string): number | null {
  if (!/^[+-]?(\d+(\.\d*)?|\.\d+)(e[+-]?\d+)?$/i.test(text.trim())) return null;
  const v = Number(text);
  return Number.isFinite(v) ? v : null;
}

/** A value for a range [min, max]: the value, or the nearest end of the range with why. */
function inRange(v: number, min: number, max: number, unit = ''): { value: number } | { why: string; value: number } {
  if (v >= min && v <= max) return { value: v };
  return { why: `outside ${min}-${max}${unit}`, value: v < min ? min : max };
}

/** Validate one raw value: the value; or why it is refused, with the value to use instead when there is
 * one better than the default (a number past its range: the nearest end). */
function validateField(key: Field, raw: string, limits: Limits): { value: Settings[Field] } | { why: string; value?: Settings[Field] } {
  switch (key) {
    case 'prompt':
      if (raw.length > MAX_PROMPT_CHARS) return { why: `longer than ${MAX_PROMPT_CHARS} characters` };
      return { value: raw };
    case 'duration': {
      const d = parseNumber(raw);
      if (d === null) return { why: 'not a number' };
      const r = inRange(d, limits.minDuration, limits.maxDuration, ' s');
      return { ...r, value: onGrid(r.value, LIMITS.seconds.step) };
    }
    case 'sampler':
      if (!(SAMPLERS as readonly string[]).includes(raw)) return { why: `not one of ${SAMPLERS.join(', ')}` };
      return { value: raw as SamplerName };
    case 'steps': {
      const s = parseNumber(raw);
      if (s === null || !Number.isInteger(s)) return { why: 'not a whole number' };
      return inRange(s, LIMITS.steps.min, limits.maxSteps);
    }
    case 'guidance': {
      const g = parseNumber(raw);
      if (g === null) return { why: 'not a number' };
      const r = inRange(g, LIMITS.guidance.min, limits.maxGuidance);
      return { ...r, value: onGrid(r.value, LIMITS.guidance.step) };
    }
    case 'seed': {
      const s = parseNumber(raw);
      if (s === null || !Number.isInteger(s)) return { why: 'not a whole number' };
      return inRange(s, LIMITS.seed.min, MAX_SEED);
    }
    case 'backend':
      if (!(BACKENDS as readonly string[]).includes(raw)) return { why: `not one of ${BACKENDS.join(', ')}` };
      return { value: raw as BackendChoice };
    case 'plant':
      if (raw !== '1' && raw !== '0') return { why: 'not 1 (on) or 0 (off)' };
      return { value: raw === '1' };
  }
}

function shorten(text: string, n = 40): string {
  return text.length > n ? `${text.slice(0, n)}…` : text;
}

/** Parse a location hash (with or without the leading '#'); odd entries -> defaults + notices. */
export function parseSettings(hash: string, limits: Limits = DEFAULT_LIMITS, defaults: Settings = DEFAULT_SETTINGS): ParsedSettings {
  const settings: Settings = { ...defaults };
  const notices: string[] = [];
  const body = hash.startsWith('#') ? hash.slice(1) : hash;
  if (body.trim() === '') return { settings, notices };
  if (body.length > MAX_LINK_CHARS)
    return { settings, notices: [`The link's settings are ${body.length} characters long (at most ${MAX_LINK_CHARS}); using defaults.`] };
  let params: URLSearchParams;
  try {
    params = new URLSearchParams(body);
  } catch {
    return { settings, notices: ['The link settings could not be read; using defaults.'] };
  }
  const seen = new Set<string>();
  for (const [key, raw] of params) {
    if (key === 'seg') continue; // the chain's segments: core/chain.ts parseChain
    if (!(FIELDS as readonly string[]).includes(key)) {
      notices.push(`Ignored unknown setting "${shorten(key)}" in the link.`);
      continue;
    }
    if (seen.has(key)) {
      notices.push(`Setting "${key}" appears twice in the link; using the first.`);
      continue;
    }
    seen.add(key);
    const field = key as Field;
    const result = validateField(field, raw, limits);
    if ('why' in result) {
      const used = result.value ?? defaults[field];
      notices.push(`Setting ${field}="${shorten(raw)}" is ${result.why}; using ${result.value === undefined ? 'the default ' : ''}${sayField(field, used)}.`);
      (settings as unknown as Record<Field, Settings[Field]>)[field] = used;
    } else {
      (settings as unknown as Record<Field, Settings[Field]>)[field] = result.value;
    }
  }
  if (notices.length > MAX_LINK_NOTICES) notices.splice(MAX_LINK_NOTICES, notices.length, `(${notices.length - MAX_LINK_NOTICES} more entries of the link were ignored.)`);
  return { settings, notices };
}

/** Re-check settings against new limits (e.g. a model with a shorter chain). */
export function clampSettings(settings: Settings, limits: Limits, defaults: Settings = DEFAULT_SETTINGS): ParsedSettings {
  return parseSettings(serializeSettings(settings), limits, defaults);
}

/** The hash (without '#') that `parseSettings` reads back to the same settings. */
export function serializeSettings(s: Settings): string {
  const params = new URLSearchParams();
  for (const key of FIELDS) params.set(key, formatField(s[key]));
  return params.toString();
}

/**
 * What a typed number field holds, as the page uses it: a number in range; one past the range at the
 * nearest end; an empty field, one the browser could not read as a number (`text` null: its
 * validity.badInput) or a fraction where a whole number is wanted at `fallback`, the value in use
 * before. `notice` (absent when the text is used as it is) says what was wrong and what is used, in
 * words: "Steps 51 is outside 1-50; using 50.", "The seed field is empty; using 42."
 */
export function typedNumber(label: string, text: string | null, range: { min: number; max: number }, integer: boolean, fallback: number): { value: number; notice?: string } {
  const Label = label.charAt(0).toUpperCase() + label.slice(1);
  if (text === null) return { value: fallback, notice: `${Label}: what is typed is not a number; using ${fallback}.` };
  const t = text.trim();
  if (t === '') return { value: fallback, notice: `The ${label} field is empty; using ${fallback}.` };
  const v = parseNumber(t);
  if (v === null) return { value: fallback, notice: `${Label} "${shorten(t)}" is not a number; using ${fallback}.` };
  if (integer && !Number.isInteger(v)) return { value: fallback, notice: `${Label} ${t} is not a whole number; using ${fallback}.` };
  if (v < range.min || v > range.max) {
    const value = v < range.min ? range.min : range.max;
    return { value, notice: `${Label} ${shorten(t)} is outside ${range.min}-${range.max}; using ${value}.` };
  }
  return { value: v };
}

/** A fresh random seed in [0, 2^32) from a uniform source in [0, 1). */
export function randomSeed(uniform: () => number = Math.random): number {
  return Math.floor(uniform() * (MAX_SEED + 1)) % (MAX_SEED + 1);
}
