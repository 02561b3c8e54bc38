/**
 * The S-Fus view: a heatmap of blocks x denoising steps coloured by the three domain weights (RGB
 * mix), filled live; a click picks a step and block, which colours the skeleton's joints; a
 * per-frame chart of the weights of one picked joint; a legend of the terms.
 */
import {
  DOMAIN_COLOURS, DOMAIN_LABELS, SCALE_LOW, SfusHistory, cellMean, contrastFor, domainColour, frameWeights, jointScale, jointWeights, type StepAlpha,
} from '../core/sfus';

const css = (rgb: readonly number[], a = 1) => `rgba(${rgb.map((v) => Math.round(v * 255)).join(',')},${a})`;
const MARGIN = { left: 58, right: 10, top: 8, bottom: 22 };

/** What the joint colours mean: a line and the scale's two ends (weights and their colours). */
export interface JointLegend {
  text: string;
  lo: number;
  hi: number;
  low: string;
  high: string;
}

export interface Selection {
  step: number;
  block: number;
}

export class SfusView {
  private readonly heat = document.getElementById('sfus-heatmap') as HTMLCanvasElement;
  private readonly chart = document.getElementById('sfus-frames') as HTMLCanvasElement;
  private readonly caption = document.getElementById('sfus-caption') as HTMLDivElement;
  private readonly legend = document.getElementById('sfus-legend') as HTMLDivElement;
  private readonly jointSelect = document.getElementById('sfus-joint') as HTMLSelectElement;
  history: SfusHistory | null = null;
  private timesteps: number[] = [];
  private patch = 1;
  private frames = 0;
  private frame = 0;
  private latest = -1;
  /** addStep changed what the view shows since its last draw */
  private dirty = false;
  /** null: follow the newest step */
  private pinned: Selection | null = null;
  private block = 0;
  private colourJoints = false;

  constructor(private readonly onJointColours: (rgb: Float32Array | null, legend: JointLegend | null) => void,
              private readonly onJointPicked: (joint: number) => void) {
    this.heat.addEventListener('click', (e) => this.click(e));
    this.jointSelect.addEventListener('change', () => { this.onJointPicked(this.joint); this.draw(); });
    new ResizeObserver(() => this.draw()).observe(this.heat);
    document.querySelectorAll<HTMLElement>('#sfus-terms .sw').forEach((sw) => {
      const d = DOMAIN_LABELS.indexOf(sw.className.replace('sw', '').trim() as (typeof DOMAIN_LABELS)[number]);
      if (d >= 0) sw.style.background = css(DOMAIN_COLOURS[d]);
    });
    this.renderLegend(1);
    this.draw();
  }

  get joint(): number {
    return Number(this.jointSelect.value || 0);
  }

  setJointNames(names: string[]): void {
    const keep = this.jointSelect.value;
    this.jointSelect.replaceChildren(...names.map((n, j) => new Option(n, String(j))));
    this.jointSelect.value = keep && Number(keep) < names.length ? keep : String(names.indexOf('l_wrist') >= 0 ? names.indexOf('l_wrist') : 0);
  }

  /** A new generation: `timesteps` it will visit, patch s, clip frames. */
  reset(timesteps: number[], patch: number, frames: number): void {
    this.history = new SfusHistory(timesteps.length);
    this.timesteps = timesteps;
    this.patch = patch;
    this.frames = frames;
    this.latest = -1;
    this.pinned = null;
    this.draw();
  }

  /** A step's weights; drawn at the next flush() (the page calls it once per displayed frame), so a
   * burst of steps costs one draw. */
  addStep(i: number, a: StepAlpha): void {
    if (!this.history) return;
    this.history.set(i, a);
    this.latest = i;
    if (this.block >= a.blocks) this.block = a.blocks - 1;
    this.dirty = true;
  }

  /** Draw what addStep changed since the last flush, if anything. */
  flush(): void {
    if (this.dirty) this.draw();
  }

  /** The current playback frame (cursor of the per-frame chart). */
  setFrame(frame: number): void {
    if (frame === this.frame) return;
    this.frame = frame;
    this.drawChart();
  }

  get selection(): Selection | null {
    if (this.pinned) return this.pinned;
    return this.latest >= 0 ? { step: this.latest, block: this.block } : null;
  }

  /** Pick a cell (also what a click does). */
  select(step: number, block: number): void {
    if (!this.history?.steps[step]) return;
    this.pinned = { step, block };
    this.block = block;
    this.colourJoints = true;
    this.draw();
  }

  clearJointColours(): void {
    this.colourJoints = false;
    this.onJointColours(null, null);
  }

  private click(e: MouseEvent): void {
    const cell = this.cellAt(e.offsetX, e.offsetY);
    if (cell) this.select(cell.step, cell.block);
  }

  private cellAt(x: number, y: number): Selection | null {
    const h = this.history;
    if (!h || h.blocks === 0) return null;
    const w = this.heat.clientWidth - MARGIN.left - MARGIN.right;
    const ht = this.heat.clientHeight - MARGIN.top - MARGIN.bottom;
    const step = Math.floor(((x - MARGIN.left) / w) * h.totalSteps);
    const block = Math.floor(((y - MARGIN.top) / ht) * h.blocks);
    if (step < 0 || step >= h.totalSteps || block < 0 || block >= h.blocks) return null;
    return { step, block };
  }

  private fit(canvas: HTMLCanvasElement): CanvasRenderingContext2D {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    const ctx = canvas.getContext('2d')!;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, canvas.clientWidth, canvas.clientHeight);
    return ctx;
  }

  private renderLegend(contrast: number): void {
    const note = contrast > 1.01
      ? `cell colour = mix of the three weights (grey = even), drawn ×${contrast.toFixed(1)} stronger to show small differences`
      : 'cell colour = mix of the three weights (grey = even)';
    this.legend.textContent = note;
  }

  draw(): void {
    this.dirty = false;
    this.drawHeatmap();
    this.drawChart();
    this.updateJoints();
  }

  private drawHeatmap(): void {
    const ctx = this.fit(this.heat);
    const W = this.heat.clientWidth;
    const H = this.heat.clientHeight;
    const h = this.history;
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillStyle = '#8a94a6';
    if (!h || h.blocks === 0) {
      ctx.textAlign = 'center';
      ctx.fillText('The S-Fus weights of each block appear here, step by step, while a motion is generated.', W / 2, H / 2);
      return;
    }
    const { values, blocks, steps } = h.cells();
    const filled = Array.from(values).filter((v) => !Number.isNaN(v));
    const contrast = contrastFor(filled);
    this.renderLegend(contrast);
    const w = (W - MARGIN.left - MARGIN.right) / steps;
    const ch = (H - MARGIN.top - MARGIN.bottom) / blocks;
    for (let k = 0; k < blocks; k++) {
      for (let i = 0; i < steps; i++) {
        const o = (k * steps + i) * 3;
        const x = MARGIN.left + i * w;
        const y = MARGIN.top + k * ch;
        if (Number.isNaN(values[o])) {
          ctx.fillStyle = '#1a202b';
        } else {
          ctx.fillStyle = css(domainColour(values.subarray(o, o + 3), contrast));
        }
        ctx.fillRect(x + 0.5, y + 0.5, Math.max(1, w - 1), Math.max(1, ch - 1));
      }
    }
    ctx.fillStyle = '#8a94a6';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (let k = 0; k < blocks; k++) ctx.fillText(`block ${k + 1}`, MARGIN.left - 8, MARGIN.top + (k + 0.5) * ch);
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    const every = Math.max(1, Math.ceil(steps / 10));
    for (let i = 0; i < steps; i += every) ctx.fillText(String(i + 1), MARGIN.left + (i + 0.5) * w, H - MARGIN.bottom + 6);
    ctx.textAlign = 'left';
    ctx.fillText('step →', 4, H - MARGIN.bottom + 6);
    const sel = this.selection;
    if (sel) {
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 2;
      ctx.strokeRect(MARGIN.left + sel.step * w + 1, MARGIN.top + sel.block * ch + 1, Math.max(2, w - 2), Math.max(2, ch - 2));
      const a = h.steps[sel.step];
      if (a) {
        const m = cellMean(a, sel.block);
        this.caption.textContent = `Step ${sel.step + 1}/${steps} (t = ${this.timesteps[sel.step]}), block ${sel.block + 1}: ` +
          DOMAIN_LABELS.map((l, d) => `${l} ${m[d].toFixed(3)}`).join(' · ') + (this.pinned ? '' : ' — click a cell to pick one');
      }
    }
  }

  private drawChart(): void {
    const ctx = this.fit(this.chart);
    const W = this.chart.clientWidth;
    const H = this.chart.clientHeight;
    const sel = this.selection;
    const a = sel ? this.history?.steps[sel.step] : undefined;
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillStyle = '#8a94a6';
    if (!sel || !a) {
      ctx.textAlign = 'center';
      ctx.fillText('Weights of the picked joint per frame', W / 2, H / 2);
      return;
    }
    const frames = Math.min(this.frames, a.tokens * this.patch);
    const fw = frameWeights(a, sel.block, this.joint, this.patch, frames);
    const m = { left: 30, right: 8, top: 8, bottom: 20 };
    const x = (f: number) => m.left + (f / Math.max(1, frames - 1)) * (W - m.left - m.right);
    const y = (v: number) => H - m.bottom - v * (H - m.top - m.bottom);
    // stacked areas: temporal at the bottom, then spatial, then frequency
    const base = new Float32Array(frames);
    for (let d = 0; d < 3; d++) {
      ctx.beginPath();
      for (let f = 0; f < frames; f++) ctx.lineTo(x(f), y(base[f] + fw[3 * f + d]));
      for (let f = frames - 1; f >= 0; f--) ctx.lineTo(x(f), y(base[f]));
      ctx.closePath();
      ctx.fillStyle = css(DOMAIN_COLOURS[d], 0.85);
      ctx.fill();
      for (let f = 0; f < frames; f++) base[f] += fw[3 * f + d];
    }
    ctx.strokeStyle = '#3a4558';
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(m.left, y(1 / 3)); ctx.lineTo(W - m.right, y(1 / 3));
    ctx.moveTo(m.left, y(2 / 3)); ctx.lineTo(W - m.right, y(2 / 3));
    ctx.stroke();
    ctx.fillStyle = '#8a94a6';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const v of [0, 0.5, 1]) ctx.fillText(v.toFixed(1), m.left - 4, y(v));
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    ctx.fillText(`frame (of ${frames}; weights change every ${this.patch} frames)`, (m.left + W - m.right) / 2, H - m.bottom + 5);
    const cf = Math.min(this.frame, frames - 1);
    ctx.strokeStyle = '#ffffff';
    ctx.beginPath();
    ctx.moveTo(x(cf), m.top); ctx.lineTo(x(cf), H - m.bottom);
    ctx.stroke();
  }

  private updateJoints(): void {
    const sel = this.selection;
    const a = sel ? this.history?.steps[sel.step] : undefined;
    if (!this.colourJoints || !sel || !a) return;
    const scale = jointScale(jointWeights(a, sel.block));
    this.onJointColours(scale.rgb, {
      text: `Joints coloured by their ${DOMAIN_LABELS[scale.domain]} weight at step ${sel.step + 1}, block ${sel.block + 1} ` +
        `(the branch that differs most between joints here), from the lowest joint to the highest:`,
      lo: scale.lo,
      hi: scale.hi,
      low: css(SCALE_LOW),
      high: css(DOMAIN_COLOURS[scale.domain]),
    });
  }
}
