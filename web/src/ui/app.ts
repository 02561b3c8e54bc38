/** The page: settings <-> URL hash, the viewer and player bar, the generator worker, the S-Fus view. */
import { clipFromJson, parseSkeleton, type Clip, type Skeleton } from '../core/clip';
import { MODEL_FILES, type ModelMeta } from '../core/meta';
import { DEFAULT_LIMITS, DEFAULT_SETTINGS, clampSettings, parseSettings, serializeSettings, type Limits, type Settings } from '../core/settings';
import { MotionViewer } from '../viewer/motion-viewer';
import type { BackendName, FromWorker } from '../worker/protocol';
import { Controls } from './controls';
import { Exports } from './exports';
import { GeneratorClient } from './generator-client';
import { Notices } from './notices';
import { PlayerBar } from './player-bar';
import { SfusView } from './sfus-view';

const MODEL_URL = new URL('models/', document.baseURI).href;
const FALLBACK_EXAMPLES = ['a person walks forward', 'a person runs in a circle', 'a person kicks with the left leg', 'a person dances happily'];

type ModelState =
  | { state: 'loading' }
  | { state: 'ready'; meta: ModelMeta; skeleton: Skeleton; backend: BackendName }
  | { state: 'missing' | 'failed'; message: string };

export class App {
  readonly notices = new Notices(document.getElementById('notices') as HTMLUListElement);
  readonly viewer = new MotionViewer(document.getElementById('viewer') as HTMLCanvasElement);
  readonly player = new PlayerBar(this.viewer);
  readonly exports = new Exports(this.viewer, this.notices);
  readonly controls: Controls;
  readonly sfus: SfusView;
  readonly client: GeneratorClient;
  model: ModelState = { state: 'loading' };
  /** the running generation, if any */
  job: { id: number; prompt: string; settings: Settings; started: number } | null = null;
  private nextId = 1;
  private loadMs = 0;
  private limits: Limits = DEFAULT_LIMITS;
  private defaults: Settings = DEFAULT_SETTINGS;
  private readonly status = document.getElementById('status') as HTMLDivElement;
  private readonly badge = document.getElementById('backend-badge') as HTMLDivElement;
  private readonly progress = document.getElementById('progress') as HTMLDivElement;
  private readonly title = document.getElementById('clip-title') as HTMLDivElement;
  private readonly jointLegend = document.getElementById('joint-legend') as HTMLDivElement;
  private readonly modelInfo = document.getElementById('model-info') as HTMLElement;

  constructor() {
    const { settings, notices } = parseSettings(location.hash, this.limits);
    this.showHashNotices(notices);
    this.controls = new Controls(settings, (s) => this.writeHash(s));
    this.controls.setLimits(this.limits);
    if (notices.length) this.writeHash(settings); // the link now says what the page uses
    this.controls.setExamples(FALLBACK_EXAMPLES);
    this.controls.form.addEventListener('submit', (e) => { e.preventDefault(); this.generate(); });
    this.controls.cancel.addEventListener('click', () => this.cancel());
    document.getElementById('backend')!.addEventListener('change', () => this.loadModel());
    window.addEventListener('hashchange', () => this.readHash());
    this.sfus = new SfusView(
      (rgb, label) => {
        this.viewer.setJointColours(rgb);
        this.jointLegend.hidden = !label;
        if (label) this.renderJointLegend(label);
      },
      (joint) => this.viewer.highlightJoint(joint),
    );
    this.client = new GeneratorClient({
      message: (m) => this.onWorker(m),
      crashed: (reason) => this.onCrash(reason),
    });
  }

  async start(): Promise<void> {
    this.loadModel();
    await this.showIntro();
  }

  tick(dt: number): void {
    this.viewer.tick(dt);
    this.player.update();
    this.sfus.setFrame(this.viewer.frame);
  }

  /** The clip shown before the user generates one: public/intro.json, made by the shipped model
   * (python -m tricmotion.goldens intro). Without it the stage stays empty until the first motion. */
  async showIntro(): Promise<void> {
    let raw: { title?: string; source?: string };
    try {
      const res = await fetch('./intro.json');
      if (!res.ok) return;
      raw = await res.json();
    } catch {
      return;
    }
    if (this.viewer.clip) return; // a generated motion came first
    let clip: Clip;
    try {
      clip = clipFromJson(raw, `Example: “${raw.title ?? ''}”`);
    } catch (e) {
      this.notices.show('warn', `The example clip (intro.json) could not be shown: ${(e as Error).message}`);
      return;
    }
    this.showClip(clip);
    this.sfus.setJointNames(clip.skeleton.jointNames);
    if (this.model.state !== 'ready' && raw.source) this.modelInfo.textContent = `Example clip, ${raw.source}.`;
  }

  showClip(clip: Clip, keepTime = false): void {
    this.viewer.setClip(clip, keepTime);
    this.title.innerHTML = '';
    const b = document.createElement('b');
    b.textContent = clip.title;
    this.title.append(b);
  }

  setStatus(text: string): void {
    this.status.textContent = text;
  }

  loadModel(): void {
    if (this.job) this.finishJob();
    this.model = { state: 'loading' };
    this.setStatus('Loading the model…');
    this.badge.textContent = '';
    this.notices.clear('model');
    this.client.load(MODEL_URL, this.controls.get().backend);
  }

  generate(): void {
    const s = this.controls.get();
    if (s.prompt.trim() === '') {
      this.notices.show('error', 'The prompt is empty: describe a motion, e.g. “a person walks forward”.', 'prompt');
      this.controls.prompt.focus();
      return;
    }
    this.notices.clear('prompt');
    if (this.model.state !== 'ready') {
      const why = this.model.state === 'loading' ? 'The model is still loading; try again in a moment.' : this.model.message;
      this.notices.show('error', `Cannot generate: ${why}`, 'model');
      return;
    }
    this.notices.clear('run');
    const id = this.nextId++;
    this.sfus.clearJointColours();
    this.job = { id, prompt: s.prompt.trim(), settings: s, started: performance.now() };
    this.controls.setBusy(true);
    this.setProgress(0);
    this.setStatus(`Encoding the prompt…`);
    this.client.generate({ type: 'generate', id, prompt: s.prompt.trim(), request: { duration: s.duration, sampler: s.sampler, steps: s.steps, guidance: s.guidance, seed: s.seed } });
  }

  cancel(): void {
    if (this.job) this.client.cancel(this.job.id);
  }

  private finishJob(): void {
    this.job = null;
    this.controls.setBusy(false);
  }

  private setProgress(fraction: number): void {
    (this.progress.firstElementChild as HTMLDivElement).style.width = `${(100 * fraction).toFixed(1)}%`;
    this.progress.setAttribute('aria-valuenow', (100 * fraction).toFixed(0));
  }

  private clipOf(joints: Float32Array, frames: number, title: string): Clip {
    const m = this.model as Extract<ModelState, { state: 'ready' }>;
    return { joints, frames, fps: m.meta.fps, skeleton: m.skeleton, title };
  }

  private onWorker(m: FromWorker): void {
    switch (m.type) {
      case 'loading':
        this.setStatus(m.text);
        break;
      case 'loaded': {
        const skeleton = parseSkeleton(m.meta.skeleton);
        this.model = { state: 'ready', meta: m.meta, skeleton, backend: m.backend };
        if (m.fallback) this.notices.show('warn', `Backend: ${m.fallback}.`, 'backend');
        else this.notices.clear('backend');
        if (m.unchecked) this.notices.show('warn', `Note: ${m.unchecked}.`, 'integrity');
        else this.notices.clear('integrity');
        this.applyModel(m.meta);
        this.loadMs = m.loadMs;
        this.renderBadge();
        this.setStatus('Ready.');
        break;
      }
      case 'load-error': {
        const message = m.kind === 'missing'
          ? `No model: ${m.message}. The demo needs ${MODEL_FILES.map((f) => `models/${f}`).join(', ')} (make one with \`tricmotion export --checkpoint CKPT --out public/models\`). Meanwhile the viewer shows the example clip.`
          : m.kind === 'corrupt' ? `The model files are broken: ${m.message}.` : `The model could not be started: ${m.message}.`;
        this.model = { state: m.kind === 'missing' ? 'missing' : 'failed', message };
        this.notices.show('error', message, 'model');
        this.setStatus(m.kind === 'missing' ? 'No model loaded.' : 'Model failed to load.');
        this.badge.textContent = '';
        break;
      }
      case 'started':
        if (!this.job || m.id !== this.job.id || this.model.state !== 'ready') break;
        this.sfus.reset(m.timesteps, this.model.meta.model.s, m.frames);
        if (m.truncated) this.notices.show('warn', `The prompt has ${m.numTokens} tokens; the model reads only the first ${m.kept} (the rest was cut off).`, 'run');
        break;
      case 'step': {
        if (!this.job || m.id !== this.job.id) break;
        this.setProgress((m.i + 1) / m.total);
        this.setStatus(`Step ${m.i + 1}/${m.total} · t = ${m.t} · ${m.ms.toFixed(0)} ms`);
        const frames = m.joints.length / (3 * (this.model as Extract<ModelState, { state: 'ready' }>).skeleton.parents.length);
        this.showClip(this.clipOf(m.joints, frames, `Denoising “${this.job.prompt}” — step ${m.i + 1}/${m.total} (x0 estimate)`), true);
        this.sfus.addStep(m.i, m.alpha);
        break;
      }
      case 'done': {
        if (!this.job || m.id !== this.job.id) break;
        const s = this.job.settings; // the settings at the click (the form is locked while it runs)
        this.showClip(this.clipOf(m.joints, m.frames, `“${this.job.prompt}” · ${s.sampler.toUpperCase()} ${m.stepMs.length} steps · g ${s.guidance} · seed ${s.seed}`), true);
        const mean = m.stepMs.reduce((a, b) => a + b, 0) / Math.max(1, m.stepMs.length);
        this.setProgress(1);
        // what the user waited (click to the clip on screen) first; the model's own time apart
        const waited = (performance.now() - this.job.started) / 1000;
        this.setStatus(`Done: ${waited.toFixed(2)} s from click to clip · model ${(m.totalMs / 1000).toFixed(2)} s on ${m.backend === 'webgpu' ? 'WebGPU' : 'WASM'} (text ${m.textMs.toFixed(0)} ms, ${mean.toFixed(0)} ms/step)`);
        this.finishJob();
        break;
      }
      case 'cancelled':
        if (this.job && m.id === this.job.id) {
          this.setStatus('Cancelled.');
          this.finishJob();
        }
        break;
      case 'backend-fallback':
        this.notices.show('warn', `WebGPU failed during the run (${m.reason}); switched to WASM and started again.`, 'backend');
        if (this.model.state === 'ready') this.model = { ...this.model, backend: m.to };
        this.renderBadge();
        break;
      case 'error':
        if (this.job && m.id === this.job.id) {
          this.notices.show('error', `Generation failed: ${m.message}`, 'run');
          this.setStatus('Generation failed.');
          this.finishJob();
        }
        break;
    }
  }

  private onCrash(reason: string): void {
    const wasRunning = this.job !== null;
    this.finishJob();
    this.model = { state: 'loading' };
    this.notices.show('error', `The generator crashed (${reason}) and was restarted${wasRunning ? '; the running generation was lost' : ''}. The page stays usable.`, 'crash');
    this.setStatus('Restarting the generator…');
  }

  private applyModel(meta: ModelMeta): void {
    this.limits = { ...DEFAULT_LIMITS, maxSteps: meta.diffusion.steps, maxDuration: Math.min(DEFAULT_LIMITS.maxDuration, meta.model.max_frames / meta.fps) };
    this.defaults = { ...DEFAULT_SETTINGS, guidance: meta.diffusion.guidance };
    this.controls.setLimits(this.limits);
    this.controls.setFps(meta.fps);
    if (meta.examples?.length) this.controls.setExamples(meta.examples);
    const { settings, notices } = clampSettings(this.controls.get(), this.limits, this.defaults);
    if (notices.length) this.notices.show('warn', `For this model: ${notices.join(' ')}`, 'limits');
    this.controls.set(settings);
    this.sfus.setJointNames(meta.skeleton.joint_names);
    const p = meta.provenance;
    this.modelInfo.textContent = `Model “${meta.model.name}” · ${meta.model.blocks} blocks · s = ${meta.model.s} · ${p.train_steps} training steps · data ${p.data_version} · ${p.licences.join('; ')}`;
  }

  private renderBadge(): void {
    if (this.model.state !== 'ready') return;
    const b = (text: string) => { const e = document.createElement('b'); e.textContent = text; return e; };
    this.badge.replaceChildren('Backend: ', b(this.model.backend === 'webgpu' ? 'WebGPU' : 'WASM'), ' · model ', b(this.model.meta.model.name),
      ` loaded in ${(this.loadMs / 1000).toFixed(1)} s`);
  }

  private renderJointLegend(label: string): void {
    this.jointLegend.replaceChildren();
    const text = document.createElement('div');
    text.textContent = label;
    const clear = document.createElement('button');
    clear.type = 'button';
    clear.className = 'small';
    clear.textContent = 'Side colours';
    clear.addEventListener('click', () => this.sfus.clearJointColours());
    this.jointLegend.append(text, clear);
  }

  private writeHash(s: Settings): void {
    const hash = '#' + serializeSettings(s);
    if (location.hash !== hash) history.replaceState(null, '', hash);
  }

  private readHash(): void {
    const { settings, notices } = parseSettings(location.hash, this.limits, this.defaults);
    this.showHashNotices(notices);
    this.controls.set(settings);
    if (notices.length) this.writeHash(settings);
  }

  private showHashNotices(notices: string[]): void {
    if (notices.length) this.notices.show('warn', notices.join(' '), 'hash');
    else this.notices.clear('hash');
  }
}
