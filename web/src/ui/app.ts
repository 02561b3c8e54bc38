/** The page: settings <-> URL hash, the viewer and player bar, the generator worker, the S-Fus view. */
import { MAX_CHAIN_SECONDS, MAX_SEGMENTS, PART_NAMES, chainSeconds, editSpec, genFrames, parseChain, segmentProblem, serializeChain, type Segment } from '../core/chain';
import { clipFromJson, parseSkeleton, type Clip, type Skeleton } from '../core/clip';
import { parseClipText, type ClipJson } from '../core/clip-schema';
import { fileStem, secondsTag } from '../core/filename';
import { MODEL_FILES, modelLine, type ModelMeta } from '../core/meta';
import { shownJoints } from '../core/motion';
import type { RetrievalInfo } from '../core/retrieval';
import { DEFAULT_LIMITS, DEFAULT_SETTINGS, MAX_LINK_CHARS, clampSettings, parseNumber, parseSettings, serializeSettings, type Limits, type Settings } from '../core/settings';
import { MotionViewer } from '../viewer/motion-viewer';
import type { BackendName, FromWorker } from '../worker/protocol';
import { LIMITS } from '../core/settings';
import { visibleChars } from '../core/text';
import { Controls } from './controls';
import { DownloadView } from './download-view';
import { Exports } from './exports';
import { GeneratorClient } from './generator-client';
import { Notices } from './notices';
import { PlayerBar } from './player-bar';
import { SfusView, type JointLegend } from './sfus-view';
import { timed } from './timing';

/** ms: on software WebGL, the least time between two preview draws while the model samples (App.tick) */
const SOFTWARE_PREVIEW_MS = 500;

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
  readonly download = new DownloadView(document.getElementById('download')!, document.getElementById('download-bar') as HTMLProgressElement,
    document.getElementById('download-text')!);
  readonly controls: Controls;
  readonly sfus: SfusView;
  readonly client: GeneratorClient;
  model: ModelState = { state: 'loading' };
  /** resolves when the first model load has ended, ready or not (main.ts waits for it to register the service worker) */
  readonly modelSettled: Promise<void>;
  private settle!: () => void;
  /** the running generation or edit, if any: the settings at the click, the segment it adds to the chain,
   * and `before`, the clip shown at its click (shown again if it is cancelled or fails) */
  job: { id: number; prompt: string; settings: Settings; started: number; segment: Segment; before: Clip | null; window?: { k: number; of: number } } | null = null;
  /** the generated motion shown and how it was made: its normalised 2D layout (what an edit starts from),
   * its joints with planted and locked feet (shown unless the Plant feet box is off; an edit keeps the
   * legs it keeps of them) and its segments */
  chain: { x2d: Float64Array; frames: number; planted: Float32Array; segments: Segment[] } | null = null;
  /** a chain read from the link, not made yet (the "Remake" button runs it) */
  linkChain: Segment[] = [];
  /** segments still to run while a chain is remade */
  private pending: Segment[] = [];
  /** a Generate click was made while the model loaded: it runs, with the form as it is then (the model's
   * own sampler and steps applied), once the model is ready */
  queued = false;
  /** the newest denoising step's x0 preview, put on the stage at the next displayed frame (tick): the
   * worker may post steps faster than the page draws, and only the newest is worth drawing */
  private preview: Clip | null = null;
  /** when the last preview was drawn, or the job started (performance.now() ms) */
  private lastPreviewAt = 0;
  /** the last finished run: what the user waited (click to clip), the model's time, an edit's windows */
  lastRun: { kind: Segment['kind']; waitedMs: number; modelMs: number; frames: number; windows: number } | null = null;
  private nextId = 1;
  /** the link the page was opened with names a sampler or steps (the model's own defaults then do not apply) */
  private readonly linkNamesSampling = /(^#|&)(sampler|steps)=/.test(location.hash);
  private loadMs = 0;
  /** the model files came from this browser's cache (worker/model-files.ts) */
  private loadCached = false;
  private limits: Limits = DEFAULT_LIMITS;
  private defaults: Settings = DEFAULT_SETTINGS;
  private readonly status = document.getElementById('status') as HTMLDivElement;
  private readonly badge = document.getElementById('backend-badge') as HTMLDivElement;
  private readonly progress = document.getElementById('progress') as HTMLDivElement;
  private readonly title = document.getElementById('clip-title') as HTMLDivElement;
  private readonly jointLegend = document.getElementById('joint-legend') as HTMLDivElement;
  private readonly modelInfo = document.getElementById('model-info') as HTMLElement;
  private readonly chainInfo = document.getElementById('chain-info') as HTMLDivElement;
  private readonly chainReplay = document.getElementById('chain-replay') as HTMLButtonElement;
  private readonly partSelect = document.getElementById('edit-part') as HTMLSelectElement;
  private readonly extendSeconds = document.getElementById('extend-seconds') as HTMLInputElement;

  constructor() {
    this.modelSettled = new Promise((resolve) => { this.settle = resolve; });
    const { settings, notices: settingNotices } = parseSettings(location.hash, this.limits);
    const parsedChain = parseChain(location.hash);
    const notices = [...settingNotices, ...parsedChain.notices];
    this.linkChain = parsedChain.segments;
    this.showHashNotices(notices);
    this.controls = new Controls(settings, (s) => this.writeHash(s),
      (typed) => typed.length ? this.notices.show('warn', typed.join(' '), 'fields') : this.notices.clear('fields'),
      (cut) => cut ? this.notices.show('warn', cut, 'prompt-cut') : this.notices.clear('prompt-cut'));
    this.controls.setLimits(this.limits);
    if (notices.length) this.writeHash(settings); // the link now says what the page uses
    this.controls.setExamples(FALLBACK_EXAMPLES);
    this.controls.form.addEventListener('submit', (e) => { e.preventDefault(); this.generate(); });
    // the Plant feet box is a view option: the shown chain is redrawn from its x2d
    this.controls.plant.addEventListener('change', () => this.replant());
    this.controls.cancel.addEventListener('click', () => this.cancel());
    document.getElementById('backend')!.addEventListener('change', () => this.loadModel());
    this.partSelect.replaceChildren(...PART_NAMES.map((p) => { const o = document.createElement('option'); o.value = p; o.textContent = p.replace('_', ' '); return o; }));
    this.partSelect.value = 'upper';
    this.extendSeconds.min = String(LIMITS.extend_seconds.min);
    this.extendSeconds.max = String(LIMITS.extend_seconds.max);
    this.extendSeconds.value = String(LIMITS.extend_seconds.default);
    document.getElementById('edit-between')!.addEventListener('click', () => this.editBetween());
    document.getElementById('edit-part-run')!.addEventListener('click', () => this.editPart());
    document.getElementById('edit-extend')!.addEventListener('click', () => this.editExtend());
    this.chainReplay.addEventListener('click', () => this.remakeChain());
    this.renderChain();
    window.addEventListener('hashchange', () => this.readHash());
    this.sfus = new SfusView(
      (rgb, legend) => {
        this.viewer.setJointColours(rgb);
        this.jointLegend.hidden = !legend;
        if (legend) this.renderJointLegend(legend);
      },
      (joint) => this.viewer.highlightJoint(joint),
    );
    this.client = new GeneratorClient({
      message: (m) => timed('message', () => this.onWorker(m)),
      crashed: (reason) => this.onCrash(reason),
    });
  }

  async start(): Promise<void> {
    this.loadModel();
    await this.showIntro();
  }

  /** One displayed frame: the newest preview (if a step came since the last frame), the S-Fus view
   * (if it changed), then the stage. On software WebGL the stage holds still while the model
   * samples and draws a new preview at most every SOFTWARE_PREVIEW_MS from the click: each of its
   * draws (130 ms at 1400x900 without shadows) takes the cores the worker samples on
   * (docs/performance.md, "Software WebGL"). */
  tick(dt: number): void {
    const holdStill = this.job !== null && this.viewer.stage.software;
    const now = performance.now();
    const preview = this.preview && (!holdStill || now - this.lastPreviewAt >= SOFTWARE_PREVIEW_MS) ? this.preview : null;
    if (preview) {
      this.preview = null;
      this.lastPreviewAt = now;
      timed('preview', () => this.showClip(preview, true));
    }
    timed('sfus', () => { this.sfus.setFrame(this.viewer.frame); this.sfus.flush(); });
    if (preview || !holdStill) timed('render', () => this.viewer.tick(dt));
    this.player.update();
  }

  /** The clip shown before the user generates one: public/intro.json, made by the shipped model
   * (python -m tricmotion.goldens intro), checked as every clip JSON is (core/clip-schema.ts) before
   * anything is shown. Without it the stage stays empty until the first motion. */
  async showIntro(): Promise<void> {
    let text: string;
    try {
      const res = await fetch('./intro.json');
      if (!res.ok) return;
      text = await res.text();
    } catch {
      return;
    }
    if (this.viewer.clip) return; // a generated motion came first
    let raw: ClipJson, clip: Clip;
    try {
      raw = parseClipText(text);
      clip = clipFromJson(raw, `Example: “${raw.title ?? ''}”`);
    } catch (e) {
      this.notices.show('warn', `The example clip (intro.json) could not be shown: ${(e as Error).message}`);
      return;
    }
    this.showClip({ ...clip, fileName: fileStem(raw.title ?? '', ['example', secondsTag(clip.frames, clip.fps)]) });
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
    this.pending = [];
    if (this.job) this.finishJob();
    this.model = { state: 'loading' };
    this.setStatus('Loading the model…');
    this.badge.textContent = '';
    this.download.hide();
    this.notices.clear('model');
    this.client.load(MODEL_URL, this.controls.get().backend);
  }

  generate(): void {
    const s = this.controls.commit();
    if (!this.canRun(s.prompt, true)) return;
    this.pending = [];
    this.linkChain = [];   // a new motion: the link's chain (if any) is not what is shown
    const seg: Extract<Segment, { kind: 'gen' }> = { kind: 'gen', prompt: s.prompt.trim(), seed: s.seed, seconds: s.duration, run: { sampler: s.sampler, steps: s.steps, guidance: s.guidance } };
    if (this.model.state === 'loading') {   // made as soon as the sessions are up (onWorker 'loaded')
      this.queued = true;
      this.notices.show('info', `Queued: “${seg.prompt}” is made as soon as the model has loaded.`, 'model');
      return;
    }
    this.run(seg, s);
  }

  /** In-between: keep the rest, regenerate the range selected on the player bar with the prompt. */
  editBetween(): void {
    const { start, stop } = this.player.range();
    const fps = this.viewer.clip?.fps ?? 20;
    this.edit((prompt, seed) => ({ kind: 'between', prompt, seed, from: start / fps, to: stop / fps }));
  }

  /** Keep the other joints, regenerate the selected body part with the prompt. */
  editPart(): void {
    this.edit((prompt, seed) => ({ kind: 'part', prompt, seed, part: this.partSelect.value }));
  }

  /** Continue the shown motion with the prompt for the seconds in the field. */
  editExtend(): void {
    const text = this.extendSeconds.value.trim();
    const seconds = parseNumber(text);
    const { min, max } = LIMITS.extend_seconds;
    this.edit((prompt, seed) => seconds !== null ? { kind: 'extend', prompt, seed, seconds }
      : text === '' ? `the seconds to add are empty: type how many seconds to add (${min}-${max})` : `"${text}" is not a number of seconds (${min}-${max})`);
  }

  /** Run the chain the link holds: its generation, then its edits one after another. */
  remakeChain(): void {
    if (!this.linkChain.length) return;
    const [gen, ...rest] = this.linkChain;
    if (gen.kind !== 'gen' || !this.canRun(gen.prompt)) return;
    const s: Settings = { ...this.controls.get(), prompt: gen.prompt, duration: gen.seconds, ...gen.run, seed: gen.seed };
    this.controls.set(s);
    this.notices.clear('fields');   // the fields now hold the chain's settings
    this.notices.clear('link-chain');
    this.pending = rest;
    this.run(gen, s);
  }

  /** `make`: the edit's segment, or why the edit's own field cannot make one. */
  private edit(make: (prompt: string, seed: number) => Segment | string): void {
    const s = this.controls.commit();
    if (!this.canRun(s.prompt)) return;
    if (!this.chain) {
      this.notices.show('error', 'Cannot edit: there is no generated motion yet (the example clip cannot be edited); generate one first.', 'edit');
      return;
    }
    const seg = make(s.prompt.trim(), s.seed);
    const why = typeof seg === 'string' ? seg : segmentProblem(seg, this.chain.segments);
    if (typeof seg === 'string' || why) {
      this.notices.show('error', `Cannot edit: ${why}.`, 'edit');
      return;
    }
    this.pending = [];
    this.linkChain = [];
    this.run(seg, s);
  }

  /** No run is going, the prompt and the model are there; else a message, and false. Every way to
   * start a run passes here (the button, Enter, form.requestSubmit(), an edit, the link's Remake):
   * one run at a time, whether or not the button was disabled in time. */
  private canRun(prompt: string, queueable = false): boolean {
    if (this.job) {
      this.notices.show('info', 'A motion is being made: wait for it to finish, or press Cancel, before starting another.', 'busy');
      return false;
    }
    if (visibleChars(prompt) === '') {
      this.notices.show('error', 'The prompt is empty: describe a motion, e.g. “a person walks forward”.', 'prompt');
      this.controls.prompt.focus();
      return false;
    }
    this.notices.clear('prompt');
    if (this.model.state !== 'ready' && !(this.model.state === 'loading' && queueable)) {
      const why = this.model.state === 'loading' ? 'The model is still loading; try again in a moment.' : this.model.message;
      this.notices.show('error', `Cannot generate: ${why}`, 'model');
      return false;
    }
    return true;
  }

  /** Start one segment: a generation, or an edit of the chain shown (with the chain's sampler, steps, guidance). */
  private run(seg: Segment, s: Settings): void {
    // what was said about the last run, its exports, the link as it was opened or a crash no longer applies
    for (const key of ['run', 'english', 'edit', 'export', 'hash', 'limits', 'crash']) this.notices.clear(key);
    const id = this.nextId++;
    this.sfus.clearJointColours();
    this.job = { id, prompt: seg.prompt, settings: s, started: performance.now(), segment: seg, before: this.viewer.clip };
    this.lastPreviewAt = this.job.started;
    this.controls.setBusy(true);
    this.setProgress(0);
    const meta = (this.model as Extract<ModelState, { state: 'ready' }>).meta;
    if (seg.kind === 'gen') {
      this.setStatus('Encoding the prompt…');
      const frames = genFrames(seg, meta.fps, meta.model.max_frames);
      this.client.generate({ type: 'generate', id, prompt: seg.prompt, request: { frames, ...seg.run, seed: seg.seed, plantFeet: s.plant } });
      return;
    }
    const chain = this.chain!;
    const gen = chain.segments[0] as Extract<Segment, { kind: 'gen' }>;
    const edit = editSpec(seg, meta.fps);
    this.setStatus(`Editing (${seg.kind === 'between' ? 'in-between' : seg.kind === 'part' ? `regenerate ${seg.part.replace('_', ' ')}` : `extend by ${seg.seconds} s`})…`);
    this.client.edit({ type: 'edit', id, prompt: seg.prompt, request: { ...gen.run, seed: seg.seed, plantFeet: s.plant }, edit, base: { x2d: chain.x2d, frames: chain.frames, planted: chain.planted } });
  }

  /** The chain line under the edit buttons and the remake button. */
  private renderChain(): void {
    const c = this.chain;
    const fps = this.model.state === 'ready' ? this.model.meta.fps : 20;
    let text = c === null ? 'Generate a motion to edit it.'
      : c.segments.length === 1 ? `Shown: one generated motion, ${(c.frames / fps).toFixed(1)} s.`
        : `Chain: ${c.segments.length} segments, ${(c.frames / fps).toFixed(1)} s (at most ${MAX_SEGMENTS} segments, ${MAX_CHAIN_SECONDS} s).`;
    if (this.linkChain.length) text += ` The link holds a chain of ${this.linkChain.length} segments (${chainSeconds(this.linkChain).toFixed(1)} s).`;
    this.chainInfo.textContent = text;
    this.chainReplay.hidden = this.linkChain.length === 0;
    // the button sits with the edits, often below the fold: the message area (always in sight) offers it too
    if (this.linkChain.length && !this.job)
      this.notices.show('info', `This link holds a chain of ${this.linkChain.length} segments (${chainSeconds(this.linkChain).toFixed(1)} s).`, 'link-chain',
        { label: 'Remake the chain', run: () => this.remakeChain() });
    else this.notices.clear('link-chain');
  }

  private segmentLabel(seg: Segment): string {
    switch (seg.kind) {
      case 'gen': return `“${seg.prompt}”`;
      case 'extend': return `extend ${seg.seconds} s “${seg.prompt}”`;
      case 'between': return `in-between ${seg.from.toFixed(2)}–${seg.to.toFixed(2)} s “${seg.prompt}”`;
      case 'part': return `${seg.part.replace('_', ' ')} “${seg.prompt}”`;
    }
  }

  /** Cancel at once: the page shows what it showed before the click and is free for the next run;
   * the worker stops at its next step (its late messages for this job are ignored). A queued click
   * (the model still loading) is dropped. */
  cancel(): void {
    if (this.queued) {
      this.queued = false;
      this.notices.clear('model');
    }
    if (!this.job) return;
    this.client.cancel(this.job.id);
    this.pending = [];
    this.setStatus('Cancelled.');
    this.showBefore();
  }

  private finishJob(): void {
    this.job = null;
    this.preview = null;   // a step's preview not drawn yet must not replace what the run ends with
    this.notices.clear('busy');
    this.controls.setBusy(false);
  }

  private setProgress(fraction: number): void {
    (this.progress.firstElementChild as HTMLDivElement).style.width = `${(100 * fraction).toFixed(1)}%`;
    this.progress.setAttribute('aria-valuenow', (100 * fraction).toFixed(0));
  }

  /** The shown chain with the feet planted or not as the box now says: its planted joints (those its
   * edits kept), or the joints of its x2d unplanted. */
  private replant(): void {
    const clip = this.viewer.clip;
    if (!this.chain || this.model.state !== 'ready' || !clip || this.job) return;
    const { meta, skeleton } = this.model;
    const joints = this.controls.plant.checked ? this.chain.planted : shownJoints(this.chain.x2d, this.chain.frames, skeleton.parents.length,
      meta.normalisation.mean, meta.normalisation.std, { parents: skeleton.parents, offsets: meta.skeleton.offsets }, false);
    this.showClip({ ...clip, joints }, true);
  }

  private clipOf(joints: Float32Array, frames: number, title: string): Clip {
    const m = this.model as Extract<ModelState, { state: 'ready' }>;
    return { joints, frames, fps: m.meta.fps, skeleton: m.skeleton, title };
  }

  private onWorker(m: FromWorker): void {
    switch (m.type) {
      case 'loading':
        if (this.model.state === 'loading') this.setStatus(m.text);   // not after a failed load's last downloads
        break;
      case 'progress':
        if (this.model.state === 'loading') this.download.update(m);
        break;
      case 'loaded': {
        const skeleton = parseSkeleton(m.meta.skeleton);
        this.model = { state: 'ready', meta: m.meta, skeleton, backend: m.backend };
        this.notices.clear('model');   // "Cannot generate: the model is still loading"
        if (m.fallback) this.notices.show('warn', `Backend: ${m.fallback}.`, 'backend');
        else this.notices.clear('backend');
        if (m.unchecked) this.notices.show('warn', `Note: ${m.unchecked}.`, 'integrity');
        else this.notices.clear('integrity');
        this.applyModel(m.meta);
        this.showActions(m.actions);
        this.loadMs = m.loadMs;
        this.badge.title = `Load, stage by stage: ${Object.entries(m.stages).map(([k, v]) => `${k} ${(v / 1000).toFixed(2)} s`).join(', ')}`;
        this.loadCached = m.cached;
        this.download.hide();
        this.renderBadge();
        this.setStatus('Ready.');
        this.settle();
        if (this.queued) {   // a click made while the model loaded
          this.queued = false;
          this.generate();
        }
        break;
      }
      case 'load-error': {
        const message = m.kind === 'missing'
          ? `No model: ${m.message}. The demo needs ${MODEL_FILES.map((f) => `models/${f}`).join(', ')} (make one with \`tricmotion export --checkpoint CKPT --out public/models\`). Meanwhile the viewer shows the example clip.`
          : m.kind === 'corrupt' ? `The model files are broken: ${m.message}.` : `The model could not be started: ${m.message}.`;
        this.model = { state: m.kind === 'missing' ? 'missing' : 'failed', message };
        this.queued = false;   // the error below says why the click cannot run
        this.notices.show('error', message, 'model');
        this.download.hide();
        this.setStatus(m.kind === 'missing' ? 'No model loaded.' : 'Model failed to load.');
        this.badge.textContent = '';
        this.badge.title = '';
        this.settle();
        break;
      }
      case 'started':
        if (!this.job || m.id !== this.job.id || this.model.state !== 'ready') break;
        this.sfus.reset(m.timesteps, this.model.meta.model.s, m.frames);
        this.job.window = m.window;
        if (m.window && m.window.k > 0) break;   // an edit's next window: said once
        if (!m.english) this.notices.show('warn', 'The prompt has no English word the model knows: it reads English only, so emoji or ' +
          'Japanese tell it nothing. Generated anyway: the motion will not follow the prompt.', 'english');
        if (m.truncated) this.notices.show('warn', `The prompt has ${m.numTokens} tokens; the model reads only the first ${m.kept} (the rest was cut off).`, 'run');
        break;
      case 'step': {
        if (!this.job || m.id !== this.job.id) break;
        this.setProgress((m.i + 1) / m.total);
        const frames = m.joints.length / (3 * (this.model as Extract<ModelState, { state: 'ready' }>).skeleton.parents.length);
        const w = this.job.window ? ` · window ${this.job.window.k + 1}/${this.job.window.of}` : '';
        this.setStatus(`Step ${m.i + 1}/${m.total}${w} · t = ${m.t} · ${m.ms.toFixed(0)} ms`);
        const what = this.job.segment.kind === 'gen' ? 'Denoising' : `Editing (${this.job.segment.kind})`;
        this.preview = this.clipOf(m.joints, frames, `${what} “${this.job.prompt}” — step ${m.i + 1}/${m.total}${w} (x0 estimate)`);
        this.sfus.addStep(m.i, m.alpha);   // drawn at the next displayed frame (tick)
        break;
      }
      case 'done': {
        if (!this.job || m.id !== this.job.id) break;
        const seg = this.job.segment;
        const s = this.job.settings; // the settings at the click (the form is locked while it runs)
        const fps = (this.model as Extract<ModelState, { state: 'ready' }>).meta.fps;
        if (seg.kind === 'gen') {
          this.chain = { x2d: m.x2d, frames: m.frames, planted: m.planted, segments: [seg] };
          this.showClip({ ...this.clipOf(m.joints, m.frames, `“${this.job.prompt}” · ${s.sampler.toUpperCase()} ${m.stepMs.length} steps · g ${s.guidance} · seed ${s.seed}`),
            fileName: fileStem(seg.prompt, [secondsTag(m.frames, fps)]) }, true);
        } else if (this.chain) {
          this.chain = { x2d: m.x2d, frames: m.frames, planted: m.planted, segments: [...this.chain.segments, seg] };
          // the files: the generation's prompt, the last edit and the chain's length
          this.showClip({ ...this.clipOf(m.joints, m.frames, `Chain of ${this.chain.segments.length} · ${(m.frames / fps).toFixed(1)} s · last: ${this.segmentLabel(seg)} · seed ${seg.seed}`),
            fileName: fileStem(this.chain.segments[0].prompt, [seg.kind === 'between' ? 'in-between' : seg.kind === 'part' ? `part-${seg.part}` : 'extend', secondsTag(m.frames, fps)]) }, true);
        }
        const mean = m.stepMs.reduce((a, b) => a + b, 0) / Math.max(1, m.stepMs.length);
        this.setProgress(1);
        // what the user waited (click to the clip on screen) first; the model's own time apart
        const waitedMs = performance.now() - this.job.started;
        const windows = m.windows?.length ?? 1;
        const how = seg.kind === 'gen' ? '' : `, edit in ${windows} window${windows === 1 ? '' : 's'}`;
        const guided = m.retrieval?.known && m.retrieval.guidedBy ? ` · guided by a training clip of “${m.retrieval.guidedBy}”` : '';
        this.setStatus(`Done: ${(waitedMs / 1000).toFixed(2)} s from click to clip · model ${(m.totalMs / 1000).toFixed(2)} s on ${m.backend === 'webgpu' ? 'WebGPU' : 'WASM'} (text ${m.textMs.toFixed(0)} ms, ${mean.toFixed(0)} ms/step${how})${guided}`);
        this.sayIfUnknown(m.retrieval);
        this.lastRun = { kind: seg.kind, waitedMs, modelMs: m.totalMs, frames: m.frames, windows };
        this.finishJob();
        const next = this.pending.shift();
        if (next) this.run(next, s);
        else this.linkChain = [];
        this.renderChain();
        this.writeHash(s);   // the settings at the click, as the clip's title (a form changed mid-run does not count)
        break;
      }
      case 'cancelled':
        if (this.job && m.id === this.job.id) {
          this.pending = [];
          this.setStatus('Cancelled.');
          this.showBefore();
        }
        break;
      case 'backend-fallback':
        this.notices.show('warn', `WebGPU failed during the run (${m.reason}); switched to WASM and started again.`, 'backend');
        if (this.model.state === 'ready') this.model = { ...this.model, backend: m.to };
        this.renderBadge();
        break;
      case 'error':
        if (this.job && m.id === this.job.id) {
          this.pending = [];
          this.notices.show('error', `${this.job.segment.kind === 'gen' ? 'Generation' : 'Edit'} failed: ${m.message}`, 'run');
          this.setStatus('Generation failed.');
          this.showBefore();
        }
        break;
    }
  }

  /** End the job and show again what was shown at its click (not its last x0 preview): the chain,
   * which a cancelled or failed job leaves as it was. */
  private showBefore(): void {
    const before = this.job?.before;
    this.finishJob();
    if (before) this.showClip(before, true);
  }

  private onCrash(reason: string): void {
    const wasRunning = this.job !== null;
    this.finishJob();
    this.model = { state: 'loading' };
    this.download.hide();
    this.notices.show('error', `The generator crashed (${reason}) and was restarted${wasRunning ? '; the running generation was lost' : ''}. The page stays usable.`, 'crash');
    this.setStatus('Restarting the generator…');
  }

  /** The list of actions the model was trained on (the motion bank's names), when the bundle has one. */
  private showActions(actions: string[] | undefined): void {
    const box = document.getElementById('actions') as HTMLDetailsElement;
    const list = document.getElementById('actions-list') as HTMLUListElement;
    box.hidden = !actions?.length;
    list.replaceChildren(...(actions ?? []).map((a) => Object.assign(document.createElement('li'), { textContent: a })));
    (box.querySelector('summary') as HTMLElement).textContent = `What the model was trained on (${actions?.length ?? 0} actions)`;
  }

  /** A prompt far from every training caption (core/retrieval.ts): say so, name the nearest actions. */
  private sayIfUnknown(found: RetrievalInfo | undefined): void {
    if (!found || found.known) {
      this.notices.clear('novelty');
      return;
    }
    this.notices.show('warn', `This prompt is far from every action the model was trained on, so expect one of the nearest it knows: ${found.nearest.map((n) => `“${n}”`).join(', ')}. It generated anyway. (The list of actions is under the prompt.)`, 'novelty');
  }

  private applyModel(meta: ModelMeta): void {
    // a guidance-distilled student says up to which scale it learned (diffusion.guidance_max)
    this.limits = { ...DEFAULT_LIMITS, maxSteps: meta.diffusion.steps, maxDuration: Math.min(DEFAULT_LIMITS.maxDuration, meta.model.max_frames / meta.fps),
      maxGuidance: Math.min(DEFAULT_LIMITS.maxGuidance, meta.diffusion.guidance_max ?? DEFAULT_LIMITS.maxGuidance) };
    // a few-step student samples with its own sampler and steps (diffusion.sampler, docs/fewstep.md)
    const sampling = meta.diffusion.sampler ? { sampler: meta.diffusion.sampler, steps: meta.diffusion.sampler_steps! } : {};
    this.defaults = { ...DEFAULT_SETTINGS, guidance: meta.diffusion.guidance, ...sampling };
    this.controls.setOwnSampling(meta.diffusion.sampler ? { sampler: meta.diffusion.sampler, steps: meta.diffusion.sampler_steps! } : null);
    let asked = this.controls.get();   // before the new limits: a range input clamps its value to its max silently
    // ... unless the link or the user chose them: the form still holds the page's defaults
    if (!this.linkNamesSampling && asked.sampler === DEFAULT_SETTINGS.sampler && asked.steps === DEFAULT_SETTINGS.steps) asked = { ...asked, ...sampling };
    this.controls.setLimits(this.limits);
    this.controls.setFps(meta.fps);
    if (meta.examples?.length) this.controls.setExamples(meta.examples);
    const { settings, notices } = clampSettings(asked, this.limits, this.defaults);
    this.controls.set(settings);
    // the link's chain was read before the model's limits were known: its segments are checked again
    const chainNotices = !this.job && this.linkChain.length ? this.recheckLinkChain() : [];
    if (notices.length || chainNotices.length) {   // the link says what the page now uses, as after any refused value
      this.notices.show('warn', `For this model: ${[...notices, ...chainNotices].join(' ')}`, 'limits');
      this.writeHash(settings);
    }
    this.sfus.setJointNames(meta.skeleton.joint_names);
    this.modelInfo.textContent = modelLine(meta);
  }

  /** The link's chain against the loaded model's limits (a student's guidance_max): what it refuses. */
  private recheckLinkChain(): string[] {
    const { segments, notices } = parseChain(location.hash, this.limits);
    this.linkChain = segments;
    this.renderChain();
    return notices;
  }

  private renderBadge(): void {
    if (this.model.state !== 'ready') return;
    const b = (text: string) => { const e = document.createElement('b'); e.textContent = text; return e; };
    this.badge.replaceChildren('Backend: ', b(this.model.backend === 'webgpu' ? 'WebGPU' : 'WASM'), ' · model ', b(this.model.meta.model.name),
      ` loaded in ${(this.loadMs / 1000).toFixed(1)} s${this.loadCached ? ' from this browser\'s cache' : ''}`,
      this.viewer.stage.software ? ' · 3D drawn in software (no GPU driver): shadows and smoothing off' : '');
  }

  private renderJointLegend(legend: JointLegend): void {
    this.jointLegend.replaceChildren();
    const text = document.createElement('div');
    text.textContent = legend.text;
    const scale = document.createElement('div');
    scale.className = 'scale-bar';
    const bar = document.createElement('span');
    bar.className = 'bar';
    bar.style.background = `linear-gradient(to right, ${legend.low}, ${legend.high})`;
    scale.append(legend.lo.toFixed(3), bar, legend.hi.toFixed(3));
    const clear = document.createElement('button');
    clear.type = 'button';
    clear.className = 'small';
    clear.textContent = 'Side colours';
    clear.addEventListener('click', () => this.sfus.clearJointColours());
    this.jointLegend.append(text, scale, clear);
  }

  /** The segments the link lists: the chain being made, the one shown, or the link's own not made yet. */
  private linkSegments(): Segment[] {
    if (this.chain && this.job && this.pending.length) return [...this.chain.segments, this.job.segment, ...this.pending];
    if (this.linkChain.length) return this.linkChain;
    return this.chain && this.chain.segments.length > 1 ? this.chain.segments : [];
  }

  private writeHash(s: Settings): void {
    const segments = this.linkSegments();
    const hash = '#' + serializeSettings(s) + (segments.length ? '&' + serializeChain(segments) : '');
    if (hash.length - 1 > MAX_LINK_CHARS)
      this.notices.show('warn', `The link of this chain is ${hash.length - 1} characters long (at most ${MAX_LINK_CHARS} are read back): shorten the prompts to share it.`, 'link');
    else this.notices.clear('link');
    if (location.hash !== hash) history.replaceState(null, '', hash);
  }

  private readHash(): void {
    if (this.job) {   // the settings are locked while a run uses them (Controls.setBusy): the link too
      this.notices.show('warn', 'The link was changed while a motion was being made; it was put back (change it again once the run has ended).', 'hash');
      this.writeHash(this.job.settings);
      return;
    }
    const { settings, notices: settingNotices } = parseSettings(location.hash, this.limits, this.defaults);
    const parsedChain = parseChain(location.hash, this.limits);
    const notices = [...settingNotices, ...parsedChain.notices];
    this.linkChain = parsedChain.segments;
    this.renderChain();
    this.showHashNotices(notices);
    const replant = settings.plant !== this.controls.plant.checked;
    this.controls.set(settings);
    if (replant) this.replant();
    if (notices.length) this.writeHash(settings);
  }

  private showHashNotices(notices: string[]): void {
    if (notices.length) this.notices.show('warn', notices.join(' '), 'hash');
    else this.notices.clear('hash');
  }
}
