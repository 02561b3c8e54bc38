/** User Timing of the page's own work, by who does it (scripts/bench_browser.ts splits the main
 * thread's long tasks by these: docs/performance.md). One measure per call; its cost is a
 * performance.now() pair. */
export const PAGE_MEASURES = {
  render: 'tricmotion:page:render',     // three.js: pose, trail, follow and the WebGL draw (once per displayed frame)
  preview: 'tricmotion:page:preview',   // a denoising step's x0 preview put on the stage (at most once per displayed frame)
  sfus: 'tricmotion:page:sfus',         // the S-Fus view's canvases (at most once per displayed frame)
  message: 'tricmotion:page:message',   // the worker's messages handled (status, progress, the finished clip)
} as const;

export type PageSource = keyof typeof PAGE_MEASURES;

/** Run `fn` and record it as one measure of `source`. */
export function timed<T>(source: PageSource, fn: () => T): T {
  const start = performance.now();
  try {
    return fn();
  } finally {
    performance.measure(PAGE_MEASURES[source], { start, end: performance.now() });
  }
}
