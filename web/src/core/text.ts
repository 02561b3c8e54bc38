/**
 * Text conditioning on the web side (python/tricmotion/text.py is the reference):
 * token ids with truncation, the sentence embedding (mean of the token states, L2-normalised), and
 * the unconditional "null" text for classifier-free guidance (all-zero words and sentence, mask true
 * at slot 0 only).
 */

/**
 * Default_Ignorable_Code_Point characters that are not Cf (those are caught by their category), as in
 * python/tricmotion/commands/sample.py IGNORABLE_RANGES: combining grapheme joiner, Hangul fillers, Khmer
 * inherent vowels, Mongolian variation selectors, variation selectors, unassigned ignorables.
 */
const INVISIBLE = /[\s\p{Cc}\p{Cf}\p{Z}\u034F\u115F\u1160\u17B4\u17B5\u180B-\u180F\u3164\uFE00-\uFE0F\uFFA0\uFFF0-\uFFF8\u{E0000}-\u{E0FFF}]/gu;

/**
 * The characters of a prompt that show: NFKC-normalised, without whitespace, control and format
 * characters (zero-width spaces and joiners, BOM, bidi marks, soft hyphens) or other default-ignorable
 * ones. A prompt is empty when none is left (Python's visible_chars; tests/golden/text.json ties them).
 */
export function visibleChars(prompt: string): string {
  return prompt.normalize('NFKC').replace(INVISIBLE, '');
}

/** The part of @huggingface/tokenizers' Tokenizer this module uses. */
export interface TokenizerLike {
  encode(text: string): { ids: number[]; tokens: string[] };
}

export interface Tokens {
  /** at most maxTokens ids, [CLS] first and [SEP] last */
  ids: number[];
  /** length before truncation ([CLS] and [SEP] included) */
  numTokens: number;
  truncated: boolean;
  /** whether any word piece is an English one (englishWords) */
  english: boolean;
}

/** The tokenizer's own marks: [CLS], [SEP], [UNK] (a character it does not know) and the like. */
const SPECIAL = /^\[[A-Z]+\]$/;

/**
 * How many of the word pieces are English ones: a piece the tokenizer knows (not [UNK]) with a
 * Latin letter in it. An emoji is [UNK]; Japanese, Cyrillic or digits are known pieces without one:
 * the text encoder was trained on English and the motion model on English captions.
 */
export function englishWords(tokens: readonly string[]): number {
  return tokens.filter((t) => !SPECIAL.test(t) && /[a-z]/i.test(t)).length;
}

/** Token ids as the Python side's tokenizer(truncation=True, max_length=maxTokens) gives them. */
export function tokenize(tokenizer: TokenizerLike, prompt: string, maxTokens: number): Tokens {
  if (!Number.isInteger(maxTokens) || maxTokens < 2) throw new Error(`tokenize: maxTokens must be an integer >= 2, got ${maxTokens}`);
  const encoded = tokenizer.encode(prompt);
  const ids = Array.from(encoded.ids);
  if (ids.length < 2) throw new Error(`tokenize: expected [CLS] ... [SEP], got ${ids.length} ids`);
  const english = englishWords(encoded.tokens.slice(0, maxTokens - 1)) > 0;   // the pieces the model reads
  if (ids.length <= maxTokens) return { ids, numTokens: ids.length, truncated: false, english };
  // keep [CLS] and the first maxTokens - 2 word pieces, then [SEP]
  return { ids: [...ids.slice(0, maxTokens - 1), ids[ids.length - 1]], numTokens: ids.length, truncated: true, english };
}

/** Mean of the L token states (L, dim), L2-normalised: the sentence embedding. */
export function sentenceEmbedding(words: ArrayLike<number>, L: number, dim: number): Float32Array {
  if (words.length !== L * dim) throw new Error(`sentenceEmbedding: expected ${L} x ${dim} values, got ${words.length}`);
  const mean = new Float64Array(dim);
  for (let l = 0; l < L; l++) for (let c = 0; c < dim; c++) mean[c] += words[l * dim + c];
  let n = 0;
  for (let c = 0; c < dim; c++) { mean[c] /= L; n += mean[c] * mean[c]; }
  n = Math.max(Math.sqrt(n), 1e-12); // torch.nn.functional.normalize's eps
  return Float32Array.from(mean, (v) => v / n);
}

/** The unconditional input of length L: zero words (L, dim), mask [1, 0, 0, ...], zero sentence (dim). */
export function nullText(L: number, dim: number): { words: Float32Array; mask: Uint8Array; sentence: Float32Array } {
  const mask = new Uint8Array(L);
  mask[0] = 1;
  return { words: new Float32Array(L * dim), mask, sentence: new Float32Array(dim) };
}
