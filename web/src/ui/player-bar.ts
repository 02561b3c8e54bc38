/** Play/pause, scrub, speed, loop and follow: the bar under the viewer. */
import type { MotionViewer } from '../viewer/motion-viewer';

export class PlayerBar {
  private readonly play = document.getElementById('play') as HTMLButtonElement;
  private readonly scrub = document.getElementById('scrub') as HTMLInputElement;
  private readonly frameOut = document.getElementById('frame-out') as HTMLSpanElement;
  private readonly speed = document.getElementById('speed') as HTMLSelectElement;
  private readonly loop = document.getElementById('loop') as HTMLInputElement;
  private readonly follow = document.getElementById('follow') as HTMLInputElement;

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

  /** Reflect the viewer's state; called once per animation frame. */
  update(): void {
    const clip = this.viewer.clip;
    const frames = clip?.frames ?? 0;
    this.scrub.max = String(Math.max(0, frames - 1));
    const f = this.viewer.frame;
    if (document.activeElement !== this.scrub) this.scrub.value = String(f);
    const fps = clip?.fps ?? 1;
    this.frameOut.textContent = `${f + 1} / ${frames} · ${(f / fps).toFixed(2)} s`;
    const label = this.viewer.playback.playing ? '❚❚' : '▶';
    if (this.play.textContent !== label) this.play.textContent = label;
  }
}
