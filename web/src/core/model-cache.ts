/**
 * Names of this browser's copy of the ONNX model files (Cache Storage, written by the generator
 * worker: worker/model-files.ts). A copy is keyed by the file's URL and its sha256 from meta.json,
 * so a new model exported under the same URL never meets an old copy: its key is another. The
 * service worker (web/sw.js) caches the app shell under other names and leaves this cache alone.
 */

/** The Cache Storage cache holding the model files. */
export const MODEL_CACHE = 'tricmotion-models';

/** The key of the copy of the file at `url` whose sha256 is `sha256`: the URL with `?sha256=` added. */
export function modelCacheKey(url: string, sha256: string): string {
  const u = new URL(url);
  u.hash = '';
  u.searchParams.set('sha256', sha256);
  return u.href;
}

/** Whether the cached request `key` is a copy of the file at `url` other than `keep` (an older model's:
 * deleted once the new one is stored, so the cache holds one copy per file). */
export function isOtherCopy(key: string, url: string, keep: string): boolean {
  const k = new URL(key), u = new URL(url);
  return k.origin === u.origin && k.pathname === u.pathname && key !== keep;
}
