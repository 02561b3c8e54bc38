/**
 * Export file names: the prompt's first words, then what was done (an edit's kind) and the length,
 * "a-person-walks-forward-and-waves-9.8s", "a-person-walks-extend-14.8s". Words are never cut and
 * the name never ends in a separator. Pure text; ui/exports.ts adds the extension.
 */

/** Longest run of prompt words in a name (characters, separators included). */
export const MAX_PROMPT_PART = 40;

/** The words of `text`: runs of letters and digits of any script, lower case. */
function words(text: string): string[] {
  return text.toLowerCase().split(/[^\p{L}\p{N}]+/u).filter(Boolean);
}

/** A tag as a name keeps it: its words joined by '-', a decimal point kept ("9.8s"). */
function tag(text: string): string {
  return text.toLowerCase().split(/[^\p{L}\p{N}.]+/u).map((w) => w.replace(/^\.+|\.+$/g, '')).filter(Boolean).join('-');
}

/**
 * The stem of a file name: as many of the prompt's first words as fit in `maxPromptChars`, then the
 * tags, all joined by '-'. A first word longer than the limit on its own is the one thing cut (a
 * pasted 2,000-letter "word" must not make a 2,000-character name). No word: "motion".
 */
export function fileStem(prompt: string, tags: readonly string[] = [], maxPromptChars = MAX_PROMPT_PART): string {
  const kept: string[] = [];
  let length = 0;
  for (const w of words(prompt)) {
    const add = (kept.length ? 1 : 0) + w.length;
    if (length + add > maxPromptChars) {
      if (!kept.length) kept.push(w.slice(0, maxPromptChars));
      break;
    }
    kept.push(w);
    length += add;
  }
  const head = kept.length ? kept.join('-') : 'motion';
  return [head, ...tags.map(tag).filter(Boolean)].join('-');
}

/** A clip's length as a tag: "9.8s". */
export function secondsTag(frames: number, fps: number): string {
  return `${(frames / fps).toFixed(1)}s`;
}
