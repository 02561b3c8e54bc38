import { describe, expect, it } from 'vitest';
import { Tokenizer } from '@huggingface/tokenizers';
import { englishWords, nullText, sentenceEmbedding, tokenize, visibleChars } from '../../web/src/core/text';
import { readJson } from './fixtures';

const golden = readJson('golden/text.json');
const tokenizer = new Tokenizer(readJson('fixtures/web/minilm-tokenizer/tokenizer.json'), readJson('fixtures/web/minilm-tokenizer/tokenizer_config.json'));

describe('prompt tokens against tests/golden/text.json (Python transformers)', () => {
  for (const c of golden.cases) {
    it(`"${c.prompt.slice(0, 40)}" (${c.num_tokens} tokens)`, () => {
      const t = tokenize(tokenizer, c.prompt, golden.max_tokens);
      expect(t.ids).toEqual(c.ids);
      expect(t.numTokens).toBe(c.num_tokens);
      expect(t.truncated).toBe(c.num_tokens > golden.max_tokens);
      expect(t.english).toBe(c.english);   // Python runtime.tokens.english_words: the CLI's and the page's notice
    });
  }
});

describe('visible characters against tests/golden/text.json (Python sample.visible_chars)', () => {
  for (const c of golden.cases) {
    it(`${JSON.stringify(c.prompt.slice(0, 40))} shows ${JSON.stringify(c.visible.slice(0, 40))}`, () => {
      expect(visibleChars(c.prompt)).toBe(c.visible);
    });
  }
  it('holds prompts of only invisible characters', () => {
    expect(golden.cases.filter((c: { visible: string }) => c.visible === '').length).toBe(5);
  });
});

describe('sentence embedding and null text', () => {
  it('mean-pools and L2-normalises', () => {
    const s = sentenceEmbedding([1, 2, 3, 6], 2, 2); // mean (2, 4) -> (0.447, 0.894)
    expect(s[0]).toBeCloseTo(2 / Math.sqrt(20), 6);
    expect(s[1]).toBeCloseTo(4 / Math.sqrt(20), 6);
    expect(() => sentenceEmbedding([1, 2, 3], 2, 2)).toThrow(/expected 2 x 2/);
  });

  it('is zeros with only the first slot valid', () => {
    const n = nullText(5, 3);
    expect(Array.from(n.mask)).toEqual([1, 0, 0, 0, 0]);
    expect(n.words.every((v) => v === 0) && n.sentence.every((v) => v === 0)).toBe(true);
    expect(n.words).toHaveLength(15);
  });
});

describe('whether a prompt has an English word the model can read', () => {
  const english = (p: string, max = 32) => tokenize(tokenizer, p, max).english;

  it('says no for emoji (all [UNK]), Japanese, Cyrillic and digits: none has a known piece with a Latin letter', () => {
    expect(tokenizer.encode('😀🕺💃').tokens).toEqual(['[CLS]', '[UNK]', '[SEP]']);
    for (const p of ['😀🕺💃', '人が歩く', 'Привет мир', '123 456', '!?']) expect(english(p), p).toBe(false);
  });

  it('says yes when one English word is there, among others or with accents', () => {
    for (const p of ['a person walks', 'person 走る', '🕺 dance', 'café']) expect(english(p), p).toBe(true);
  });

  it('counts only the pieces the model reads: an English word past the token limit does not count', () => {
    expect(english(`${'走'.repeat(40)} walks`, 32)).toBe(false);
    expect(english(`${'走'.repeat(40)} walks`, 64)).toBe(true);
  });

  it('leaves out the tokenizer marks and unknown characters', () => {
    expect(englishWords(['[CLS]', '[UNK]', '[SEP]', '[PAD]'])).toBe(0);
    expect(englishWords(['[CLS]', 'a', '##b', '7', '[SEP]'])).toBe(2);
  });
});
