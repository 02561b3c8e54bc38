import { describe, expect, it } from 'vitest';
import { betweenMask, editWindows, extended, keptOffset, partMask, planEdit, reanchor } from '../../web/src/core/edit';
import { parseMeta } from '../../web/src/core/meta';
import { LIMITS } from '../../web/src/core/settings';
import { readJson } from './fixtures';

const golden = readJson('golden/edit.json');
const NAMES = readJson('fixtures/web/meta.json').skeleton.joint_names as string[];

describe('edits against tests/golden/edit.json (python/tricmotion/edit.py)', () => {
  it('has the same windows', () => {
    expect(golden.format).toBe('tricmotion-golden-edit/1');
    for (const w of golden.windows) expect(editWindows(w.unknown, w.max_frames, w.overlap)).toEqual(w.windows);
  });

  it('has the same masks and refuses bad ranges and parts with a clear message', () => {
    const b = golden.masks.between;
    expect(Array.from(betweenMask(b.frames, b.start, b.stop, 22))).toEqual(b.mask);
    const p = golden.masks.part;
    expect(Array.from(partMask(p.frames, p.part, NAMES))).toEqual(p.mask);
    expect(() => betweenMask(10, 4, 4, 22)).toThrow(/empty: nothing left to generate/);
    expect(() => betweenMask(10, 2, 11, 22)).toThrow(/past the clip/);
    expect(() => betweenMask(10, 0, 10, 22)).toThrow(/nothing is kept/);
    expect(() => partMask(3, 'tail', NAMES)).toThrow(/unknown body part "tail"/);
    const e = extended(new Float64Array(2 * 264).fill(1), 2, 3, 22);
    expect(e.x2d.length).toBe(5 * 264);
    expect(e.mask.slice(0, 528).every((m) => m === 1) && e.mask.slice(528).every((m) => m === 0)).toBe(true);
  });

  it('re-anchors the root as Python does and puts the kept range back', () => {
    const r = golden.reanchor;
    const out = reanchor(r.features, r.source, r.root_known, r.D);
    let err = 0;
    out.forEach((v, i) => { err = Math.max(err, Math.abs(v - r.out[i])); });
    expect(err).toBeLessThan(1e-12);
    const before = keptOffset(r.features, r.source, r.root_known, r.D);
    expect(before.metres).toBeCloseTo(r.before.metres, 10);
    expect(before.degrees).toBeCloseTo(r.before.degrees, 8);
    expect(before.metres).toBeGreaterThan(0.1);
    expect(keptOffset(out, r.source, r.root_known, r.D).metres).toBeLessThan(1e-9);
  });
});

describe('planEdit (the one planner: the worker runs its plan)', () => {
  const meta = parseMeta(readJson('fixtures/web/meta.json'));
  const J = meta.joints;
  const base = (frames: number) => ({ x2d: new Float64Array(frames * J * 12), frames });

  it('plans the windows, and a short window starts earlier on kept frames (at least LIMITS.seconds.min)', () => {
    const p = planEdit(meta, { kind: 'between', start: 100, stop: 110 }, base(120));
    expect(p.frames).toBe(120);
    const overlap = Math.round(LIMITS.edit_overlap_seconds.default * meta.meta.fps);
    const minFrames = Math.ceil(LIMITS.seconds.min * meta.meta.fps);
    expect(p.windows).toEqual(editWindows(Array.from({ length: 120 }, (_, f) => f >= 100 && f < 110), meta.meta.model.max_frames, overlap));
    expect(p.windows).toEqual([[100 - overlap, 120]]);
    expect(p.runs).toEqual([[Math.min(100 - overlap, 120 - minFrames), 120]]);
    const long = planEdit(meta, { kind: 'extend', frames: 300 }, base(120));
    expect(long.frames).toBe(420);
    expect(long.runs).toEqual(long.windows);
    expect(long.runs.length).toBeGreaterThan(1);
    expect(planEdit(meta, { kind: 'part', part: 'upper' }, base(120)).runs.length).toBe(1);
    expect(() => planEdit(meta, { kind: 'between', start: 0, stop: 120 }, base(120))).toThrow(/covers the whole clip/);
    expect(() => planEdit(meta, { kind: 'part', part: 'upper' }, { x2d: new Float64Array(5), frames: 120 })).toThrow(/has 5 values/);
  });
});
