/**
 * What the page says while the model files load: "denoiser.onnx 3.1 of 6.8 MB" per file and the
 * total over all of them. Pure text and arithmetic; the worker counts the bytes (worker/model-files.ts),
 * ui/download-view.ts draws them.
 */

/** One model file's progress: bytes read so far, its size when known, and whether the bytes come
 * from this browser's cache (core/model-cache.ts) rather than the network. */
export interface FileProgress {
  file: string;
  loaded: number;
  /** from Content-Length, else meta.json's files[file].bytes; undefined when neither says */
  total?: number;
  cached: boolean;
}

/** Decimal units, as download sizes are usually given (6,822,149 bytes is "6.8 MB"). */
const UNITS: [number, string][] = [[1e9, 'GB'], [1e6, 'MB'], [1e3, 'kB']];

/** `loaded` and `total` in one unit, picked by the larger of the two: (3.1e6, 6.8e6) is "3.1 of 6.8 MB",
 * (24, 1597) "0.0 of 1.6 kB", (24, 24) "24 of 24 bytes"; without a total, "3.1 MB". */
export function sizeText(loaded: number, total?: number): string {
  const scale = Math.max(loaded, total ?? 0);
  const [div, unit] = UNITS.find(([d]) => scale >= d) ?? [1, 'bytes'];
  const fmt = (n: number) => (div === 1 ? String(Math.round(n)) : (n / div).toFixed(1));
  return total === undefined ? `${fmt(loaded)} ${unit}` : `${fmt(loaded)} of ${fmt(total)} ${unit}`;
}

/** "denoiser.onnx 3.1 of 6.8 MB", with " (cached)" when it is read from this browser's cache. */
export function fileProgressText(p: FileProgress): string {
  return `${p.file} ${sizeText(p.loaded, p.total)}${p.cached ? ' (cached)' : ''}`;
}

/** The files' lines, the total over all of them (two files or more) and the fraction done for the bar
 * (undefined while a file's size is unknown: the bar then shows activity, not a share). A file that
 * read more than its stated size (a compressed Content-Length) counts as its bytes read. */
export function downloadSummary(files: readonly FileProgress[]): { lines: string[]; total: string | undefined; fraction: number | undefined } {
  const lines = files.map(fileProgressText);
  const known = files.every((p) => p.total !== undefined);
  const loaded = files.reduce((s, p) => s + p.loaded, 0);
  const total = known ? files.reduce((s, p) => s + Math.max(p.total!, p.loaded), 0) : undefined;
  return {
    lines,
    total: files.length > 1 ? `Total ${sizeText(loaded, total)}` : undefined,
    fraction: total === undefined ? undefined : total === 0 ? 1 : loaded / total,
  };
}
