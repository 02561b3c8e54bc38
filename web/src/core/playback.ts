/** The playback clock of the viewer: frame position from elapsed time, speed and looping. */

export interface Playback {
  /** fractional frame position in [0, frames): frame k is shown while position is in [k, k + 1) */
  position: number;
  playing: boolean;
  speed: number;
  loop: boolean;
}

export function newPlayback(): Playback {
  return { position: 0, playing: true, speed: 1, loop: true };
}

/** Advance by dt seconds at fps frames per second over a clip of `frames` frames. */
export function advance(p: Playback, dt: number, fps: number, frames: number): Playback {
  if (frames <= 1) return { ...p, position: 0 };
  if (!p.playing || !(dt > 0)) return p;
  const position = p.position + dt * fps * p.speed;
  if (position < frames) return { ...p, position };
  if (p.loop) return { ...p, position: position % frames };
  return { ...p, position: frames - 1, playing: false };
}

/** The frame to display: the nearest earlier whole frame. */
export function displayFrame(p: Playback, frames: number): number {
  return Math.max(0, Math.min(frames - 1, Math.floor(p.position + 1e-9)));
}
