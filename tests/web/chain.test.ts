import { describe, expect, it } from 'vitest';
import { chainSeconds, editSpec, genFrames, parseChain, segmentProblem, serializeChain, type Segment } from '../../web/src/core/chain';
import { DEFAULT_LIMITS, parseSettings } from '../../web/src/core/settings';

const gen: Segment = { kind: 'gen', prompt: 'a person walks forward', seed: 5, seconds: 3, run: { sampler: 'dpm', steps: 4, guidance: 4 } };
const chain: Segment[] = [
  gen,
  { kind: 'extend', prompt: 'turns left~and waves', seed: 6, seconds: 4 },
  { kind: 'between', prompt: 'jumps', seed: 7, from: 1.5, to: 2.25 },
  { kind: 'part', prompt: 'waves the right hand', seed: 8, part: 'upper' },
];

describe('the chain in the link', () => {
  it('reads back what it writes, and the settings ignore its entries', () => {
    const hash = `#prompt=x&${serializeChain(chain)}`;
    expect(parseChain(hash)).toEqual({ segments: chain, notices: [] });
    expect(parseSettings(hash).notices).toEqual([]);
    expect(chainSeconds(chain)).toBe(7);
  });

  it('refuses bad entries with a notice and drops what follows', () => {
    const bad = (seg: string) => parseChain(`#${serializeChain([gen])}&seg=${encodeURIComponent(seg)}&${serializeChain(chain.slice(1))}`);
    expect(bad('between~1~2-9~x').notices).toEqual([expect.stringMatching(/segment 2 .* past the clip \(3.00 s\); it and the 3 after it were dropped/)]);
    expect(bad('between~1~2-2~x').notices).toEqual([expect.stringMatching(/is empty: nothing left to generate/)]);
    expect(bad('part~1~tail~x').notices).toEqual([expect.stringMatching(/unknown body part "tail"/)]);
    expect(bad('extend~1~0~x').notices).toEqual([expect.stringMatching(/is refused: adding 0 s is outside the 1-7.8 s an extension adds; it and the 3 after it were dropped/)]);
    expect(bad('spin~1~0~x').notices).toEqual([expect.stringMatching(/kind "spin"/)]);
    expect(bad('extend~1~0~x').segments).toEqual([gen]);
    const many = parseChain(`#${serializeChain([gen, ...Array.from({ length: 199 }, (): Segment => ({ kind: 'part', prompt: 'x', seed: 1, part: 'arms' }))])}`);
    expect(many.notices[0]).toMatch(/has 200 segments \(at most 24\); using the first 24/);
    expect(many.segments).toHaveLength(24);
    const long = parseChain(`#${serializeChain([{ ...gen, seconds: 9.8 }, ...Array.from({ length: 20 }, (): Segment => ({ kind: 'extend', prompt: 'x', seed: 1, seconds: 7.8 }))])}`);
    expect(long.notices).toEqual([expect.stringMatching(/segment 16 .* would be 126.8 s long \(at most 120 s\)/)]);
  });

  it('checks the gen segment against the loaded model\'s limits (a student\'s guidance_max, its chain length)', () => {
    const hash = `#${serializeChain(chain)}`;
    const student = { ...DEFAULT_LIMITS, maxGuidance: 3 };
    expect(parseChain(hash, student).notices).toEqual([expect.stringMatching(/segment 1 .* its guidance 4 is outside 0-3; it and the 3 after it were dropped/)]);
    expect(parseChain(hash, student).segments).toEqual([]);
    expect(parseChain(hash, { ...DEFAULT_LIMITS, maxSteps: 3 }).notices).toEqual([expect.stringMatching(/its steps 4 are outside 1-3/)]);
    expect(parseChain(hash, { ...DEFAULT_LIMITS, maxDuration: 2.5 }).notices).toEqual([expect.stringMatching(/its length 3 s is outside 2-2.5 s/)]);
    expect(parseChain(hash, { ...DEFAULT_LIMITS, maxGuidance: 4 })).toEqual({ segments: chain, notices: [] });
  });

  it('says why an edit cannot follow', () => {
    expect(segmentProblem(chain[1], [])).toMatch(/needs a generated motion/);
    expect(segmentProblem({ kind: 'between', prompt: 'x', seed: 1, from: 0, to: 3 }, [gen])).toMatch(/whole clip/);
    expect(segmentProblem({ kind: 'extend', prompt: ' ', seed: 1, seconds: 2 }, [gen])).toMatch(/prompt is empty/);
    expect(segmentProblem({ kind: 'extend', prompt: '\u200b\u200b\ufeff', seed: 1, seconds: 2 }, [gen])).toMatch(/prompt is empty/);
    expect(segmentProblem({ kind: 'extend', prompt: 'a\u200bjump', seed: 1, seconds: 2 }, [gen])).toBeNull();
  });
});

describe('segments in frames (what the worker runs)', () => {
  it('turns the link\'s seconds into frames at the model\'s fps, a generation at most max_frames', () => {
    expect(genFrames(gen as Extract<Segment, { kind: 'gen' }>, 20, 196)).toBe(60);
    expect(genFrames({ ...gen, seconds: 9.8 } as Extract<Segment, { kind: 'gen' }>, 20, 196)).toBe(196);
    expect(genFrames({ ...gen, seconds: 9.8 } as Extract<Segment, { kind: 'gen' }>, 20, 180)).toBe(180);
    expect(chain.slice(1).map((s) => editSpec(s as Exclude<Segment, { kind: 'gen' }>, 20))).toEqual([
      { kind: 'extend', frames: 80 }, { kind: 'between', start: 30, stop: 45 }, { kind: 'part', part: 'upper' }]);
  });
});
