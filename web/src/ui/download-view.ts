/**
 * The model download under the status line: a <progress> bar over all files and a line per file
 * ("denoiser.onnx 3.1 of 6.8 MB", "(cached)" when read from this browser's cache) with the total.
 * Shown from the worker's first progress message until the model is ready or has failed.
 */
import { downloadSummary, type FileProgress } from '../core/download';

export class DownloadView {
  private readonly files = new Map<string, FileProgress>();

  constructor(private readonly box: HTMLElement, private readonly bar: HTMLProgressElement, private readonly text: HTMLElement) {}

  update(p: FileProgress): void {
    this.files.set(p.file, p);
    const s = downloadSummary([...this.files.values()]);
    // no value: an indeterminate bar, while a file's size is unknown
    if (s.fraction === undefined) this.bar.removeAttribute('value');
    else this.bar.value = s.fraction;
    this.bar.setAttribute('aria-valuetext', s.total ?? s.lines.join(', '));
    this.text.replaceChildren(...[...s.lines, ...(s.total ? [s.total] : [])].map((line) => {
      const div = document.createElement('div');
      div.textContent = line;
      return div;
    }));
    this.box.hidden = false;
  }

  /** Hide it and forget the files (a reload of the model starts a new download). */
  hide(): void {
    this.files.clear();
    this.box.hidden = true;
    this.text.replaceChildren();
  }
}
