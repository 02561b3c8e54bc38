/** The page: settings <-> URL hash, the viewer, the player bar, and (later) the generator worker. */
import { clipFromJson, type Clip } from '../core/clip';
import { DEFAULT_LIMITS, parseSettings, serializeSettings, type Settings } from '../core/settings';
import { MotionViewer } from '../viewer/motion-viewer';
import { Controls } from './controls';
import { Exports } from './exports';
import { Notices } from './notices';
import { PlayerBar } from './player-bar';

const FALLBACK_EXAMPLES = [
  'a person walks forward',
  'a person runs in a circle',
  'a person kicks with the left leg',
  'a person dances happily',
];

export class App {
  readonly notices = new Notices(document.getElementById('notices') as HTMLUListElement);
  readonly viewer = new MotionViewer(document.getElementById('viewer') as HTMLCanvasElement);
  readonly player = new PlayerBar(this.viewer);
  readonly controls: Controls;
  readonly exports = new Exports(this.viewer, this.notices);
  private readonly status = document.getElementById('status') as HTMLDivElement;
  private readonly title = document.getElementById('clip-title') as HTMLDivElement;

  constructor() {
    const { settings, notices } = parseSettings(location.hash, DEFAULT_LIMITS);
    for (const n of notices) this.notices.show('warn', n);
    this.controls = new Controls(settings, (s) => this.writeHash(s));
    this.controls.setLimits(DEFAULT_LIMITS);
    this.controls.setExamples(FALLBACK_EXAMPLES);
    this.controls.form.addEventListener('submit', (e) => { e.preventDefault(); this.generate(); });
    window.addEventListener('hashchange', () => this.readHash());
  }

  async start(): Promise<void> {
    await this.showFixture();
  }

  tick(dt: number): void {
    this.viewer.tick(dt);
    this.player.update();
  }

  /** The clip shown before any model runs: a real HumanML3D clip from the test fixtures. */
  async showFixture(): Promise<void> {
    const raw = (await import('../../../tests/fixtures/web/motion-000000.json')).default;
    this.showClip(clipFromJson(raw, `Fixture clip: “${raw.caption}”`));
  }

  showClip(clip: Clip, keepTime = false): void {
    this.viewer.setClip(clip, keepTime);
    this.title.textContent = clip.title;
  }

  setStatus(text: string): void {
    this.status.textContent = text;
  }

  generate(): void {
    const s = this.controls.get();
    if (s.prompt.trim() === '') {
      this.notices.show('error', 'The prompt is empty: describe a motion, e.g. “a person walks forward”.', 'prompt');
      this.controls.prompt.focus();
      return;
    }
    this.notices.clear('prompt');
    this.notices.show('error', 'No model is loaded yet.', 'model');
  }

  private writeHash(s: Settings): void {
    const hash = '#' + serializeSettings(s);
    if (location.hash !== hash) history.replaceState(null, '', hash);
  }

  private readHash(): void {
    const { settings, notices } = parseSettings(location.hash, DEFAULT_LIMITS);
    for (const n of notices) this.notices.show('warn', n);
    this.controls.set(settings);
  }
}
