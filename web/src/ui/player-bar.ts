/** Play/pause, scrub, speed, loop and follow: the bar under the viewer. */
import type { MotionViewer } from '../viewer/motion-viewer';

export class PlayerBar {
  private readonly play = document.getElementById('play') as HTMLButtonElement;
  private readonly scrub = document.getElementById('scrub') as HTMLInputElement;
  private readonly frameOut = document.getElementById('frame-out') as HTMLSpanElement;
  private readonly speed = document.getElementById('speed') as HTMLSelectElement;
  private readonly loop = document.getElementById('loop') as HTMLInputElement;
  private readonly follow = document.getElementById('follow') as HTMLInputElement;
  private readonly rangeFrom = document.getElementById('range-from') as HTMLInputElement;
  private readonly rangeTo = document.getElementById('range-to') as HTMLInputElement;
  private readonly rangeOut = document.getElementById('range-out') as HTMLSpanElement;
  /** the clip's frame count the range handles were last set for */
  private rangeFrames = -1;

  constructor(private readonly viewer: MotionViewer) {
    this.play.addEventListener('click', () => this.toggle());
    this.scrub.addEventListener('input', () => {
      viewer.playback = { ...viewer.playback, playing: false };
      viewer.seek(Number(this.scrub.value));
    });
    this.speed.addEventListener('change', () => { viewer.playback = { ...viewer.playback, speed: Number(this.speed.value) }; });
    this.loop.addEventListener('change', () => { viewer.playback = { ...viewer.playback, loop: this.loop.checked }; });
    this.follow.addEventListener('change', () => { viewer.follow = this.follow.checked; });
    window.addEventListener('keydown', (e) => {
      const t = e.target as HTMLElement;
      if (e.code === 'Space' && !['TEXTAREA', 'INPUT', 'SELECT', 'BUTTON'].includes(t.tagName)) { e.preventDefault(); this.toggle(); }
    });
    for (const h of [this.rangeFrom, this.rangeTo]) h.addEventListener('input', () => {
      viewer.playback = { ...viewer.playback, playing: false };
      viewer.seek(Math.min(Number(h.value), (viewer.clip?.frames ?? 1) - 1));
      this.showRange();
    });
    viewer.playback = { ...viewer.playback, speed: Number(this.speed.value), loop: this.loop.checked };
    viewer.follow = this.follow.checked;
  }

  private toggle(): void {
    const clip = this.viewer.clip;
    if (!clip) return;
    const p = this.viewer.playback;
    // pressing play at the end of a non-looping clip starts it again
    const restart = !p.playing && !p.loop && this.viewer.frame >= clip.frames - 1;
    this.viewer.playback = { ...p, playing: !p.playing, position: restart ? 0 : p.position };
  }

  /** The selected range [start, stop) in frames (the two handles, in the order the user left them). */
  range(): { start: number; stop: number } {
    return { start: Number(this.rangeFrom.value), stop: Number(this.rangeTo.value) };
  }

  /** Set the range handles (frames; clamped to the clip). */
  setRange(start: number, stop: number): void {
    this.rangeFrom.value = String(start);
    this.rangeTo.value = String(stop);
    this.showRange();
  }

  private showRange(): void {
    const fps = this.viewer.clip?.fps ?? 1;
    const { start, stop } = this.range();
    this.rangeOut.textContent = `range ${(start / fps).toFixed(2)}–${(stop / fps).toFixed(2)} s`;
  }

  /** Reflect the viewer's state; called once per animation frame. */
  update(): void {
    const clip = this.viewer.clip;
    const frames = clip?.frames ?? 0;
    if (frames !== this.rangeFrames) {   // a clip of another length: the handles span it, the range its middle fifth
      this.rangeFrames = frames;
      this.rangeFrom.max = this.rangeTo.max = String(frames);
      this.setRange(Math.round(frames * 0.4), Math.round(frames * 0.6));
    }
    this.scrub.max = String(Math.max(0, frames - 1));
    const f = this.viewer.frame;
    if (document.activeElement !== this.scrub) this.scrub.value = String(f);
    const fps = clip?.fps ?? 1;
    this.frameOut.textContent = `${f + 1} / ${frames} · ${(f / fps).toFixed(2)} s`;
    const label = this.viewer.playback.playing ? '❚❚' : '▶';
    if (this.play.textContent !== label) this.play.textContent = label;
  }
}
