import { describe, expect, it } from 'vitest';
import {
  DEFAULT_LIMITS, DEFAULT_SETTINGS, LIMITS, MAX_LINK_CHARS, MAX_LINK_NOTICES, MAX_PROMPT_CHARS, clampSettings, cutPrompt, parseSettings, randomSeed, serializeSettings, typedNumber, type Settings,
} from '../../web/src/core/settings';

describe('URL-hash settings', () => {
  it('round-trips every field through the hash', () => {
    const s: Settings = { prompt: 'a man jumps & spins 180° — twice?', duration: 9.8, sampler: 'ddim', steps: 20, guidance: 2.5, seed: 4294967295, backend: 'wasm', plant: false };
    const hash = '#' + serializeSettings(s);
    const back = parseSettings(hash);
    expect(back.notices).toEqual([]);
    expect(back.settings).toEqual(s);
  });

  it('gives defaults and no notice for an empty hash', () => {
    expect(parseSettings('')).toEqual({ settings: DEFAULT_SETTINGS, notices: [] });
    expect(parseSettings('#')).toEqual({ settings: DEFAULT_SETTINGS, notices: [] });
  });

  it('keeps valid entries, puts a number past its range at the nearest end and other odd values at their defaults, each with a notice saying what it did', () => {
    const { settings, notices } = parseSettings('#duration=12&sampler=euler&steps=7&guidance=abc&seed=-3&backend=webgpu&prompt=kick');
    expect(settings).toEqual({ ...DEFAULT_SETTINGS, duration: 9.8, steps: 7, seed: 0, backend: 'webgpu', prompt: 'kick' });
    expect(notices).toEqual([
      'Setting duration="12" is outside 2-9.8 s; using 9.8 s.',
      'Setting sampler="euler" is not one of ddpm, ddim, dpm; using the default dpm.',
      'Setting guidance="abc" is not a number; using the default 2.',
      'Setting seed="-3" is outside 0-4294967295; using 0.',
    ]);
  });

  it('reads numbers as people write them: 1e9 is a number (past the range), 1e3 a whole one', () => {
    expect(parseSettings('duration=1e9')).toEqual({ settings: { ...DEFAULT_SETTINGS, duration: 9.8 }, notices: ['Setting duration="1e9" is outside 2-9.8 s; using 9.8 s.'] });
    expect(parseSettings('seed=1e3')).toEqual({ settings: { ...DEFAULT_SETTINGS, seed: 1000 }, notices: [] });
    expect(parseSettings('guidance=2.5E-1').settings.guidance).toBe(0.3);
  });

  it('puts steps, seeds, durations and guidance past their range at the nearest end', () => {
    const cases: [string, Partial<Settings>][] = [['steps=0', { steps: 1 }], ['steps=51', { steps: 50 }], ['seed=4294967296', { seed: 4294967295 }],
      ['duration=1.9', { duration: 2 }], ['guidance=-1', { guidance: 0 }], ['guidance=10.5', { guidance: 10 }]];
    for (const [link, used] of cases) {
      const { settings, notices } = parseSettings(link);
      expect(settings, link).toEqual({ ...DEFAULT_SETTINGS, ...used });
      expect(notices, link).toEqual([expect.stringMatching(new RegExp(`is outside .*; using ${Object.values(used)[0]}( s)?\\.$`))]);
    }
  });

  it('refuses fractional steps and seeds, NaN, Infinity and an empty value: the default', () => {
    for (const bad of ['steps=2.5', 'seed=0.5', 'duration=NaN', 'guidance=Infinity', 'steps=', 'duration=0x10']) {
      const { settings, notices } = parseSettings(bad);
      expect(settings, bad).toEqual(DEFAULT_SETTINGS);
      expect(notices, bad).toEqual([expect.stringMatching(/is not a (whole )?number; using the default/)]);
    }
  });

  it('reads plant=1 / plant=0 and refuses anything else with a notice', () => {
    expect(parseSettings('plant=0')).toEqual({ settings: { ...DEFAULT_SETTINGS, plant: false }, notices: [] });
    expect(parseSettings('plant=1').settings.plant).toBe(true);
    expect(serializeSettings({ ...DEFAULT_SETTINGS, plant: false })).toMatch(/(^|&)plant=0($|&)/);
    for (const bad of ['plant=true', 'plant=', 'plant=2']) {
      const { settings, notices } = parseSettings(bad);
      expect(settings, bad).toEqual(DEFAULT_SETTINGS);
      expect(notices, bad).toEqual([expect.stringMatching(/plant=".*" is not 1 \(on\) or 0 \(off\); using the default 1/)]);
    }
  });

  it('rounds the duration to 0.1 s and accepts the limits themselves', () => {
    expect(parseSettings('duration=2').settings.duration).toBe(2);
    expect(parseSettings('duration=9.8').settings.duration).toBe(9.8);
    expect(parseSettings('duration=4.26').settings.duration).toBe(4.3);
  });

  it('reports unknown and repeated keys', () => {
    const { settings, notices } = parseSettings('foo=1&seed=5&seed=6');
    expect(settings.seed).toBe(5);
    expect(notices).toHaveLength(2);
    expect(notices[0]).toMatch(/unknown setting "foo"/);
    expect(notices[1]).toMatch(/"seed" appears twice/);
  });

  it('keeps an empty prompt (the generate button refuses it, not the parser)', () => {
    expect(parseSettings('prompt=').settings.prompt).toBe('');
  });

  it('re-checks settings against a model with a shorter chain', () => {
    const s = { ...DEFAULT_SETTINGS, steps: 40 };
    const { settings, notices } = clampSettings(s, { ...DEFAULT_LIMITS, maxSteps: 20 });
    expect(settings.steps).toBe(20);
    expect(notices).toEqual(['Setting steps="40" is outside 1-20; using 20.']);
  });

  it('draws random seeds in range', () => {
    expect(randomSeed(() => 0)).toBe(0);
    expect(randomSeed(() => 0.999999999999)).toBeLessThanOrEqual(4294967295);
    const s = randomSeed();
    expect(Number.isInteger(s) && s >= 0 && s <= 4294967295).toBe(true);
  });
});

describe('the shared limits table (python/tricmotion/limits.json)', () => {
  it('refuses a link value past a limit, rounds to the grid, and names what it did', () => {
    const { settings, notices } = parseSettings(`#guidance=${LIMITS.guidance.max + 5}&duration=9.84`);
    expect(settings.guidance).toBe(LIMITS.guidance.max);
    expect(settings.duration).toBe(LIMITS.seconds.max);          // 9.84 is past 9.8, as in the CLI
    expect(notices).toHaveLength(2);
    expect(notices[0]).toMatch(new RegExp(`guidance="${LIMITS.guidance.max + 5}" is outside 0-${LIMITS.guidance.max}`));
    expect(parseSettings('#guidance=4.33&duration=6.04').settings).toMatchObject({ guidance: 4.3, duration: 6 });
  });

  it('caps the notices of a junk link, and refuses a link longer than the limit in one line', () => {
    const junk = Array.from({ length: 500 }, (_, i) => `k${i}=v`).join('&');
    const { notices } = parseSettings(`#${junk}`);
    expect(notices).toHaveLength(MAX_LINK_NOTICES + 1);
    expect(notices.at(-1)).toMatch(/495 more entries of the link were ignored/);
    const long = parseSettings(`#prompt=${'x'.repeat(MAX_LINK_CHARS)}`);
    expect(long.notices).toEqual([expect.stringMatching(/characters long \(at most 24000\); using defaults/)]);
    expect(long.settings).toEqual(DEFAULT_SETTINGS);
  });

  it('writes links it reads back: the longest prompt in the widest characters fits', () => {
    const s = { ...DEFAULT_SETTINGS, prompt: '走'.repeat(MAX_PROMPT_CHARS) };
    const hash = serializeSettings(s);
    expect(hash.length).toBeLessThanOrEqual(MAX_LINK_CHARS);
    expect(parseSettings(hash)).toEqual({ settings: s, notices: [] });
  });
});

describe('a typed number field as the page uses it (typedNumber)', () => {
  const steps = (text: string | null) => typedNumber('steps', text, { min: 1, max: 50 }, true, 10);
  it('takes a number in range as it is, without a word', () => {
    expect(steps('12')).toEqual({ value: 12 });
    expect(steps(' 50 ')).toEqual({ value: 50 });
    expect(steps('1e1')).toEqual({ value: 10 });
  });
  it('puts a number past the range at the nearest end, and says so', () => {
    expect(steps('51')).toEqual({ value: 50, notice: 'Steps 51 is outside 1-50; using 50.' });
    expect(steps('-3')).toEqual({ value: 1, notice: 'Steps -3 is outside 1-50; using 1.' });
    expect(typedNumber('seed', '1e12', { min: 0, max: 4294967295 }, true, 42)).toEqual({ value: 4294967295, notice: 'Seed 1e12 is outside 0-4294967295; using 4294967295.' });
  });
  it('keeps the value in use for an empty field, junk or a fraction, and says which (no "NaN")', () => {
    expect(steps('')).toEqual({ value: 10, notice: 'The steps field is empty; using 10.' });
    expect(steps(null)).toEqual({ value: 10, notice: 'Steps: what is typed is not a number; using 10.' });
    expect(steps('abc')).toEqual({ value: 10, notice: 'Steps "abc" is not a number; using 10.' });
    expect(steps('2.5')).toEqual({ value: 10, notice: 'Steps 2.5 is not a whole number; using 10.' });
    for (const t of ['', 'abc', '2.5', '1e999']) expect(steps(t).notice, t).not.toMatch(/NaN|Infinity|undefined/);
  });
});

describe('cutPrompt: a prompt past the character limit', () => {
  it('keeps a prompt that fits as it is', () => {
    expect(cutPrompt('a person walks')).toEqual({ text: 'a person walks', cut: 0 });
    expect(cutPrompt('x'.repeat(MAX_PROMPT_CHARS))).toEqual({ text: 'x'.repeat(MAX_PROMPT_CHARS), cut: 0 });
  });

  it('cuts a long paste to the limit and counts what was left out (the issue\'s 5,439 characters)', () => {
    const r = cutPrompt('a'.repeat(5439));
    expect(r.text).toHaveLength(MAX_PROMPT_CHARS);
    expect(r.cut).toBe(5439 - MAX_PROMPT_CHARS);
  });

  it('does not split an emoji across the limit', () => {
    const r = cutPrompt('ab😀c', 3);   // the emoji is two UTF-16 units: 3 would end inside it
    expect(r).toEqual({ text: 'ab', cut: 2 });
    expect(cutPrompt('a😀b', 3)).toEqual({ text: 'a😀', cut: 1 });
  });
});
