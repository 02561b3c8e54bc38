import { describe, expect, it } from 'vitest';
import { FOLLOW_LEASH, FOLLOW_RATE, followStep } from '../../web/src/core/follow';

/** The view's centre following a root that runs round a circle; the largest gap between them over the run. */
function chase(speed: number, radius: number, seconds: number, fps: number, step: (c: [number, number], r: [number, number], dt: number) => [number, number]): number {
  const dt = 1 / fps;
  let centre: [number, number] = [radius, 0];
  let most = 0;
  for (let t = dt; t <= seconds; t += dt) {
    const a = (speed * t) / radius;
    const root: [number, number] = [radius * Math.cos(a), radius * Math.sin(a)];
    const [dx, dz] = step(centre, root, dt);
    centre = [centre[0] + dx, centre[1] + dz];
    most = Math.max(most, Math.hypot(root[0] - centre[0], root[1] - centre[1]));
  }
  return most;
}

/** The follow before the leash: easing only, with the old 0.1 s cap on a frame's time. */
const easingOnly = (c: [number, number], r: [number, number], dt: number): [number, number] => {
  const k = 1 - Math.exp(-FOLLOW_RATE * Math.min(dt, 0.1));
  return [(r[0] - c[0]) * k, (r[1] - c[1]) * k];
};

describe('camera follow', () => {
  it('keeps a fast run in a circle within the leash, at 60 fps and at 4 fps (a slow software renderer)', () => {
    for (const fps of [60, 4]) {
      // 12 m/s: a 6 m/s run played at 2x, round a 5 m circle for 60 s
      expect(chase(12, 5, 60, fps, followStep), `${fps} fps`).toBeLessThanOrEqual(FOLLOW_LEASH + 1e-9);
      // easing alone trails it by metres: the figure left the picture
      expect(chase(12, 5, 60, fps, easingOnly), `${fps} fps, easing only`).toBeGreaterThan(2.5);
    }
  });

  it('eases (no snap) while the gap is within the leash, and lands on a root that stands still', () => {
    const [dx, dz] = followStep([0, 0], [0.2, 0], 1 / 60);
    expect(dx).toBeCloseTo(0.2 * (1 - Math.exp(-FOLLOW_RATE / 60)), 9);
    expect(dz).toBe(0);
    let c: [number, number] = [0, 0];
    for (let i = 0; i < 300; i++) { const d = followStep(c, [0.3, -0.1], 1 / 60); c = [c[0] + d[0], c[1] + d[1]]; }
    expect(Math.hypot(c[0] - 0.3, c[1] + 0.1)).toBeLessThan(1e-3);
  });

  it('after a jump (the loop back to the start) brings the figure to the leash at once, from the right side', () => {
    const [dx, dz] = followStep([10, 0], [0, 0], 1 / 60);
    expect(Math.hypot(10 + dx, dz)).toBeCloseTo(FOLLOW_LEASH, 9);
    expect(dz).toBe(0);
    expect(followStep([1, 1], [1, 1], 1 / 60)).toEqual([0, 0]);
  });
});
