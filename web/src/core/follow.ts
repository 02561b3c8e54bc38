/**
 * Camera follow: how far to move the view's centre towards the figure on one animation frame. The
 * centre eases towards the root (no jolt at each step), but never trails it by more than a leash:
 * easing alone trails a running figure by its speed over the rate (a 6 m/s run at 2x: 3 m, out of
 * the picture), and more when frames come slowly.
 */

/** easing rate, 1/s: the centre covers 1 - exp(-rate dt) of the gap each frame */
export const FOLLOW_RATE = 4;
/** the most the centre may trail the root, metres (the figure stays near the middle of the view) */
export const FOLLOW_LEASH = 0.35;

/** The horizontal move [dx, dz] of the view's centre at `centre` towards the root at `root` over dt seconds. */
export function followStep(centre: readonly [number, number], root: readonly [number, number], dt: number,
                           rate = FOLLOW_RATE, leash = FOLLOW_LEASH): [number, number] {
  const gx = root[0] - centre[0];
  const gz = root[1] - centre[1];
  const k = 1 - Math.exp(-rate * Math.max(0, dt));
  let dx = gx * k;
  let dz = gz * k;
  // what is left of the gap after the move, held to the leash
  const left = Math.hypot(gx - dx, gz - dz);
  if (left > leash) {
    const f = 1 - leash / Math.hypot(gx, gz);
    dx = gx * f;
    dz = gz * f;
  }
  return [dx, dz];
}
