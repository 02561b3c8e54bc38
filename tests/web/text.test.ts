import { describe, expect, it } from 'vitest';
import { Tokenizer } from '@huggingface/tokenizers';
import { nullText, sentenceEmbedding, tokenize, visibleChars } from '../../web/src/core/text';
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
