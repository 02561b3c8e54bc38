import { describe, expect, it } from 'vitest';
import { FIXTURE } from './fixtures';
import { childrenOf, clipFromJson, clipToJson, parseSkeleton } from '../../web/src/core/clip';
import { advance, displayFrame, newPlayback } from '../../web/src/core/playback';


describe('clip and skeleton', () => {
  it('reads the fixture clip and its 22-joint skeleton', () => {
    const clip = clipFromJson(FIXTURE);
    expect(clip.frames).toBe(116);
    expect(clip.skeleton.parents).toHaveLength(22);
    expect(clip.joints).toHaveLength(116 * 22 * 3);
    expect(childrenOf(clip.skeleton)[0].sort()).toEqual([1, 2, 3]);
    expect(childrenOf(clip.skeleton)[9].sort((a, b) => a - b)).toEqual([12, 13, 14]);
    // first frame at the origin (HumanML3D puts the root over (0, y, 0))
    expect(clip.joints[0]).toBeCloseTo(0, 6);
    expect(clip.joints[2]).toBeCloseTo(0, 6);
  });

  it('round-trips through the JSON export to 1e-5 m', () => {
    const clip = clipFromJson(FIXTURE);
    const back = clipFromJson(JSON.parse(clipToJson(clip)));
    let err = 0;
    for (let i = 0; i < clip.joints.length; i++) err = Math.max(err, Math.abs(clip.joints[i] - back.joints[i]));
    expect(err).toBeLessThan(1e-5);
  });

  it('refuses broken skeletons and clips with a message', () => {
    expect(() => parseSkeleton({ joint_names: ['a', 'b'], parents: [-1] })).toThrow(/2 joint names but 1 parents/);
    expect(() => parseSkeleton({ joint_names: ['a', 'b'], parents: [-1, 1] })).toThrow(/skeleton\.parents\[1\] = 1 \(joint b\): the root must be joint 0/);
    expect(() => clipFromJson({ ...FIXTURE, fps: 0 })).toThrow(/fps/);
    const bad = structuredClone(FIXTURE);
    bad.joints[3][5] = [0, null, 0];
    expect(() => clipFromJson(bad)).toThrow(/joints\[3\]\[5\]\[1\] must be a number/);
  });
});

describe('playback clock', () => {
  it('advances at fps x speed and wraps when looping', () => {
    let p = newPlayback();
    p = advance(p, 0.5, 20, 30);
    expect(p.position).toBeCloseTo(10);
    p = advance({ ...p, speed: 2 }, 0.5, 20, 30);
    expect(p.position).toBeCloseTo(30 % 30);
    expect(displayFrame(advance(p, 0.02, 20, 30), 30)).toBe(0);
  });

  it('stops on the last frame without loop, and holds when paused', () => {
    const p = advance({ ...newPlayback(), loop: false, position: 25 }, 1, 20, 30);
    expect(p).toMatchObject({ position: 29, playing: false });
    expect(displayFrame(p, 30)).toBe(29);
    const paused = { ...newPlayback(), playing: false, position: 3 };
    expect(advance(paused, 1, 20, 30)).toBe(paused);
  });
});
