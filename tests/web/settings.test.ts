import { describe, expect, it } from 'vitest';
import {
  DEFAULT_LIMITS, DEFAULT_SETTINGS, LIMITS, MAX_LINK_CHARS, MAX_LINK_NOTICES, MAX_PROMPT_CHARS, clampSettings, parseSettings, randomSeed, serializeSettings, type Settings,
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

  it('keeps valid entries and replaces odd ones by defaults with a notice naming them', () => {
    const { settings, notices } = parseSettings('#duration=12&sampler=euler&steps=7&guidance=abc&seed=-3&backend=webgpu&prompt=kick');
    expect(settings).toEqual({ ...DEFAULT_SETTINGS, steps: 7, backend: 'webgpu', prompt: 'kick' });
    expect(notices).toHaveLength(4);
    expect(notices.join('\n')).toMatch(/duration="12".*outside 2-9.8/);
    expect(notices.join('\n')).toMatch(/sampler="euler".*not one of ddpm, ddim, dpm/);
    expect(notices.join('\n')).toMatch(/guidance="abc".*not a number/);
    expect(notices.join('\n')).toMatch(/seed="-3".*not a whole number/);
  });

  it('refuses fractional or out-of-range steps and seeds, NaN and Infinity', () => {
    for (const bad of ['steps=2.5', 'steps=0', 'steps=51', 'seed=4294967296', 'seed=1e3', 'duration=NaN', 'guidance=Infinity', 'duration=1.9']) {
      const { settings, notices } = parseSettings(bad);
      expect(settings, bad).toEqual(DEFAULT_SETTINGS);
      expect(notices, bad).toHaveLength(1);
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
    expect(settings.steps).toBe(DEFAULT_SETTINGS.steps);
    expect(notices[0]).toMatch(/steps="40".*outside 1-20/);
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
    expect(settings.guidance).toBe(DEFAULT_SETTINGS.guidance);
    expect(settings.duration).toBe(DEFAULT_SETTINGS.duration);          // 9.84 is past 9.8, as in the CLI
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
