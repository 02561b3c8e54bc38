/** The settings form: fills it from Settings, reads it back, and reports every change. */
import { LIMITS, cutPrompt, randomSeed, typedNumber, type BackendChoice, type Limits, type SamplerName, type Settings } from '../core/settings';

function $(id: string): HTMLElement {
  const el = document.getElementById(id);
  if (!el) throw new Error(`page is missing #${id}`);
  return el;
}

export class Controls {
  readonly form = $('controls') as HTMLFormElement;
  readonly prompt = $('prompt') as HTMLTextAreaElement;
  private readonly duration = $('duration') as HTMLInputElement;
  private readonly durationOut = $('duration-out') as HTMLOutputElement;
  private readonly sampler = $('sampler') as HTMLSelectElement;
  private readonly steps = $('steps') as HTMLInputElement;
  private readonly guidance = $('guidance') as HTMLInputElement;
  private readonly guidanceOut = $('guidance-out') as HTMLOutputElement;
  private readonly seed = $('seed') as HTMLInputElement;
  private readonly backend = $('backend') as HTMLSelectElement;
  /** on the player bar, outside the form: it changes what is shown, not how a motion is made */
  readonly plant = $('plant-feet') as HTMLInputElement;
  readonly generate = $('generate') as HTMLButtonElement;
  readonly cancel = $('cancel') as HTMLButtonElement;
  private readonly examples = $('examples') as HTMLDivElement;
  private last: Settings;
  /** frames per second of the loaded model (null before meta.json is read) */
  private fps: number | null = null;
  private busy = false;
  /** the loaded model's own sampler and steps (a few-step student's ddim 4; meta.json diffusion.sampler), null: none */
  private own: { sampler: SamplerName; steps: number } | null = null;
  /** the sampler the form showed before the last change of the select */
  private shownSampler: SamplerName;

  /** `onChange`: every change of the settings; `onTyped`: what a typed field held that the page does not
   * use as it is, one line each ([] when every field holds the value in use); `onPromptCut`: what was
   * left out when a paste (or typing) took the prompt past MAX_PROMPT_CHARS, null when an edit fits */
  constructor(initial: Settings, private readonly onChange: (s: Settings) => void, private readonly onTyped: (notices: string[]) => void,
              private readonly onPromptCut: (notice: string | null) => void = () => {}) {
    this.last = initial;
    this.shownSampler = initial.sampler;
    this.set(initial);
    // before the form's own listener (the target's listeners run first): a step count that was the
    // last sampler's default becomes the new one's (ddim 4 on a few-step student -> dpm 10, and back)
    this.sampler.addEventListener('input', () => this.samplerChanged());
    // the page cuts a long prompt itself (no maxlength, which cuts a paste without a word) and says so
    this.prompt.addEventListener('input', () => this.cutPrompt());
    this.form.addEventListener('input', () => this.changed());
    this.form.addEventListener('change', () => this.commit());   // a field left (or Enter, or a spin button)
    this.plant.addEventListener('change', () => this.changed());
    ($('seed-random') as HTMLButtonElement).addEventListener('click', () => {
      this.seed.value = String(randomSeed());
      this.changed();
    });
  }

  /** Ranges of the controls, from the shared table (core/settings.ts LIMITS) and the model. */
  setLimits(limits: Limits): void {
    this.duration.min = String(limits.minDuration);
    this.duration.max = String(limits.maxDuration);
    this.duration.step = String(LIMITS.seconds.step);
    this.steps.min = String(LIMITS.steps.min);
    this.steps.max = String(limits.maxSteps);
    this.guidance.min = String(LIMITS.guidance.min);
    this.guidance.max = String(limits.maxGuidance);
    this.guidance.step = String(LIMITS.guidance.step);
    this.seed.min = String(LIMITS.seed.min);
    this.seed.max = String(LIMITS.seed.max);
    this.set(this.last);   // values set before the ranges were (a 4.3 on a 0.5-step slider) are set again
  }

  /** The loaded model's own sampler and steps, or null (every sampler starts at limits.json's steps). */
  setOwnSampling(own: { sampler: SamplerName; steps: number } | null): void {
    this.own = own;
  }

  /** The steps a sampler starts at: the model's own for its sampler, else limits.json's default. */
  stepsFor(sampler: SamplerName): number {
    return this.own && this.own.sampler === sampler ? this.own.steps : LIMITS.steps.default;
  }

  private samplerChanged(): void {
    const next = this.sampler.value as SamplerName;
    if (next !== 'ddpm' && Number(this.steps.value) === this.stepsFor(this.shownSampler)) this.steps.value = String(this.stepsFor(next));
    this.shownSampler = next;
  }

  setFps(fps: number): void {
    this.fps = fps;
    this.refresh();
  }

  setExamples(prompts: string[]): void {
    this.examples.replaceChildren(...prompts.map((p) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = p;
      b.addEventListener('click', () => { this.prompt.value = p; this.onPromptCut(null); this.changed(); });
      return b;
    }));
  }

  set(s: Settings): void {
    this.prompt.value = s.prompt;
    this.duration.value = String(s.duration);
    this.sampler.value = s.sampler;
    this.shownSampler = s.sampler;
    this.steps.value = String(s.steps);
    this.guidance.value = String(s.guidance);
    this.seed.value = String(s.seed);
    this.backend.value = s.backend;
    this.plant.checked = s.plant;
    this.last = s;
    this.refresh();
  }

  /** The form's settings as the page uses them (core/settings.ts typedNumber): a typed number past its
   * range counts as the nearest end, an empty or unreadable field as its last valid value. */
  get(): Settings {
    const num = (el: HTMLInputElement, fallback: number, integer: boolean) => {
      const v = Number(el.value);
      const ok = el.value.trim() !== '' && Number.isFinite(v) && (!integer || Number.isInteger(v)) && v >= Number(el.min) && v <= Number(el.max);
      return ok ? v : fallback;
    };
    return {
      prompt: this.prompt.value,
      duration: num(this.duration, this.last.duration, false),   // sliders: the browser keeps them in range
      sampler: this.sampler.value as SamplerName,
      steps: this.typed('steps', this.steps, this.last.steps).value,
      guidance: num(this.guidance, this.last.guidance, false),
      seed: this.typed('seed', this.seed, this.last.seed).value,
      backend: this.backend.value as BackendChoice,
      plant: this.plant.checked,
    };
  }

  /** Put each typed field at the value in use, say (onTyped) which were changed and why, and return
   * the settings. Called when a field is left and before every run; not while a run goes. */
  commit(): Settings {
    if (this.busy) return this.last;
    const notices: string[] = [];
    for (const [label, el, fallback] of [['steps', this.steps, this.last.steps], ['seed', this.seed, this.last.seed]] as const) {
      if (el.disabled) continue;   // DDPM's steps: fixed by the model
      const { value, notice } = this.typed(label, el, fallback);
      if (notice) { notices.push(notice); el.value = String(value); }
    }
    this.changed();
    this.onTyped(notices);
    return this.last;
  }

  private typed(label: 'steps' | 'seed', el: HTMLInputElement, fallback: number): { value: number; notice?: string } {
    return typedNumber(label, el.validity.badInput ? null : el.value, { min: Number(el.min), max: Number(el.max) }, true, fallback);
  }

  /** While a motion is made, every setting it depends on is locked (the clip, its title, exports
   * and link then describe exactly how it was made); only Cancel stays live. */
  setBusy(busy: boolean): void {
    this.busy = busy;
    for (const el of this.form.querySelectorAll<HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement | HTMLButtonElement>('input, select, textarea, button'))
      if (el !== this.cancel) el.disabled = busy;
    this.plant.disabled = busy;   // the run's clip is made with the box as it is now
    this.cancel.disabled = !busy;
    if (!busy) this.refresh();   // DDPM keeps its steps field disabled
  }

  private cutPrompt(): void {
    const { text, cut } = cutPrompt(this.prompt.value);
    if (!cut) { this.onPromptCut(null); return; }
    this.prompt.value = text;
    this.onPromptCut(`The prompt was cut to ${text.length} characters, the most the page takes: ` +
      `the last ${cut} character${cut === 1 ? ' was' : 's were'} left out.`);
  }

  private changed(): void {
    if (this.busy) return;   // locked while a run uses these settings (setBusy)
    this.last = this.get();
    this.refresh();
    this.onChange(this.last);
  }

  private refresh(): void {
    const s = this.last;
    this.durationOut.value = this.fps ? `${s.duration.toFixed(1)} s · ${Math.round(s.duration * this.fps)} frames` : `${s.duration.toFixed(1)} s`;
    this.guidanceOut.value = s.guidance.toFixed(1);
    // DDPM walks the whole chain: its step count is fixed by the model
    this.steps.disabled = s.sampler === 'ddpm';
  }
}
