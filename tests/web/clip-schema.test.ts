import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { ClipError, checkClip, parseClipText, shown } from '../../web/src/core/clip-schema';
import { clipFromJson, clipToJson } from '../../web/src/core/clip';
import { FIXTURE } from './fixtures';

const REPO = new URL('../../', import.meta.url).pathname;

interface Edit { path: (string | number)[]; value?: unknown; delete?: boolean; number?: 'NaN' | 'Infinity' | '-Infinity'; nested?: number; cycle?: number }
interface ClipCase { name: string; edits?: Edit[]; text?: string; refused: boolean; subject: string | null; message: string | null; exact: boolean }
const golden = JSON.parse(readFileSync(`${REPO}tests/golden/clip-cases.json`, 'utf8'));
const cases = golden.cases as ClipCase[];

/** The base with the case's edits made (a deep copy), as python -m tricmotion.goldens clip makes them. */
function edited(base: unknown, edits: Edit[]): unknown {
  const out = structuredClone(base) as Record<string, unknown>;
  for (const e of edits) {
    const where = e.path.slice(0, -1).reduce<any>((node, key) => node[key], out);   // eslint-disable-line @typescript-eslint/no-explicit-any
    const last = e.path[e.path.length - 1];
    if (e.delete) delete where[last];
    else if (e.number !== undefined) where[last] = Number(e.number);
    else if (e.nested !== undefined) {
      let value: unknown[] = [];
      for (let i = 1; i < e.nested; i++) value = [value];
      where[last] = value;
    } else if (e.cycle !== undefined) {
      const items = where[last] as unknown[];
      where[last] = Array.from({ length: e.cycle }, (_, i) => items[i % items.length]);
    } else where[last] = structuredClone(e.value);
  }
  return out;
}

/** The page's verdict on a case: its message, or null when it reads the clip. */
function verdict(c: ClipCase): string | null {
  try {
    if (c.text !== undefined) parseClipText(c.text);
    else checkClip(edited(golden.base, c.edits!));
  } catch (e) {
    expect(e).toBeInstanceOf(ClipError);
    return (e as Error).message;
  }
  return null;
}

describe('clip JSON cases against Python (tests/golden/clip-cases.json, tricmotion.clip_schema)', () => {
  it('has a case for every rule, read and refused', () => {
    expect(cases.length).toBeGreaterThanOrEqual(30);
    expect(cases.filter((c) => !c.refused).length).toBeGreaterThanOrEqual(5);
    const subjects = new Set(cases.filter((c) => c.refused).map((c) => c.message!.split(' ')[1].replace(/\[.*/, '')));
    for (const field of ['fps', 'units', 'skeleton', 'skeleton.joint_names', 'skeleton.parents', 'skeleton.offsets', 'joints', 'frames', 'title', 'segments', 'nests', 'not', 'must'])
      expect(subjects, field).toContain(field);
  });
  for (const c of cases) {
    it(`${c.refused ? 'refuses' : 'reads'} ${c.name}`, () => {
      const message = verdict(c);
      if (!c.refused) expect(message).toBeNull();
      else if (c.exact) expect(message).toBe(c.message);
      else expect(message).toContain(c.subject);
    });
  }
});

describe('the clips the tools write', () => {
  it('reads public/intro.json and the fixture clip, and what clipToJson writes', () => {
    const intro = parseClipText(readFileSync(`${REPO}public/intro.json`, 'utf8'));
    expect(intro.joints.length).toBe(intro.frames);
    checkClip(FIXTURE);
    const written = JSON.parse(clipToJson(clipFromJson(FIXTURE)));
    checkClip(written);
    expect(written.title).toBe(FIXTURE.caption);
  });

  it('checks before it builds: clipFromJson throws the schema\'s message', () => {
    expect(() => clipFromJson({ ...FIXTURE, fps: '20' })).toThrow('clip: fps must be a number in (0, 1000] (frames per second), got "20"');
    expect(() => clipFromJson({ ...FIXTURE, frames: 115 })).toThrow("clip: frames must equal the joints' length 116, got 115");
  });

  it('shows values as Python does: numbers as String(), long strings cut, containers by what they are', () => {
    expect([1e21, 1e-7, 0.000001, 20.0, -0, NaN, -Infinity].map(shown)).toEqual(['1e+21', '1e-7', '0.000001', '20', '0', 'NaN', '-Infinity']);
    expect(shown('x'.repeat(41))).toBe(`"${'x'.repeat(40)}"…`);
    expect([[], [1], {}, null, undefined, true].map(shown)).toEqual(['a list of 0 items', 'a list of 1 item', 'an object', 'null', 'nothing', 'true']);
  });
});
