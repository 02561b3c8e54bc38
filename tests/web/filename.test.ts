import { describe, expect, it } from 'vitest';
import { MAX_PROMPT_PART, fileStem, secondsTag } from '../../web/src/core/filename';

describe('export file names (core/filename.ts)', () => {
  it('is the prompt\'s first words, the edit kind and the length', () => {
    expect(fileStem('a person walks forward and waves', [secondsTag(196, 20)])).toBe('a-person-walks-forward-and-waves-9.8s');
    expect(fileStem('A person walks, then sits down!', ['extend', '14.8s'])).toBe('a-person-walks-then-sits-down-extend-14.8s');
    expect(fileStem('a person walks', ['part-left_arm', '6.0s'])).toBe('a-person-walks-part-left-arm-6.0s');
  });

  it('never cuts a word and never ends in a separator (the names the issue found)', () => {
    // was "a-person-walks-forward-and-waves-dpm-10-.json" and "chain-of-8-60-6-s-last-extend-7-8-s-a-pe.json"
    const long = 'a person walks forward and waves with the right hand while turning';
    const stem = fileStem(long, ['9.8s']);
    expect(stem).toBe('a-person-walks-forward-and-waves-with-9.8s');
    const promptPart = stem.slice(0, -'-9.8s'.length);
    expect(promptPart.length).toBeLessThanOrEqual(MAX_PROMPT_PART);
    expect(long.startsWith(promptPart.replaceAll('-', ' '))).toBe(true);   // whole words, in order
    expect(long.split(' ')).toContain(promptPart.split('-').at(-1));
    for (const p of ['walks -- ', '  ...waves...  ', 'a person ✨', 'kick!', 'x'.repeat(45) + ' y'])
      for (const tags of [[], ['extend', '4.0s'], ['...'], ['-']]) {
        const s = fileStem(p, tags);
        expect(s, `${p} ${tags}`).not.toMatch(/^[-.]|[-.]$|--/);
      }
  });

  it('keeps letters of any script, and says "motion" when the prompt has no word', () => {
    expect(fileStem('人が歩く', ['2.0s'])).toBe('人が歩く-2.0s');
    expect(fileStem('🕺💃', ['2.0s'])).toBe('motion-2.0s');
    expect(fileStem('')).toBe('motion');
  });

  it('cuts only a first word that is longer than the limit on its own', () => {
    expect(fileStem('x'.repeat(100) + ' walks', ['2.0s'])).toBe(`${'x'.repeat(MAX_PROMPT_PART)}-2.0s`);
    expect(fileStem('abcdefghij klmnop', [], 12)).toBe('abcdefghij');
    expect(fileStem('abcdefghij kl', [], 13)).toBe('abcdefghij-kl');
  });
});
