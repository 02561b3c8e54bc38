/**
 * The generator worker's file reads: each bundle file checked against meta.json's sha256 before it
 * is used (core/integrity.ts), and the two ONNX models streamed with byte progress and kept in Cache
 * Storage (core/model-cache.ts), so a second visit, or one offline, reads them from this browser.
 *
 * A cached copy is checked like a download: a damaged one is deleted and the file fetched again,
 * silently (the cache is ours to repair; the user only waits longer). Without Cache Storage (a page
 * that is not a secure context) or without digests in meta.json, the models are plain downloads:
 * an unchecked copy could outlive a changed file under the same URL.
 */
import { checkDigest, type FileDigest } from '../core/integrity';
import type { FileProgress } from '../core/download';
import { MODEL_CACHE, isOtherCopy, modelCacheKey } from '../core/model-cache';
import type { LoadFailure } from './protocol';

export class LoadError extends Error {
  constructor(readonly kind: LoadFailure, message: string) {
    super(message);
  }
}

/** The least time between two progress reports of one file (the last one always goes). */
const PROGRESS_MS = 100;

const message = (e: unknown) => (e instanceof Error ? e.message : String(e));

/** The bundle file `name` at `url`, or a LoadError that says which one is missing or unreadable. */
async function fetchFile(url: string, name: string): Promise<Response> {
  let res: Response;
  try {
    res = await fetch(url);
  } catch (e) {
    throw new LoadError('missing', `${name} could not be fetched (${message(e)})`);
  }
  // a dev server may answer a missing file with its index page
  const html = (res.headers.get('content-type') ?? '').includes('text/html');
  if (res.status === 404 || (res.ok && html)) throw new LoadError('missing', `${name} is missing`);
  if (!res.ok) throw new LoadError('missing', `${name}: HTTP ${res.status}`);
  return res;
}

async function checked(files: Record<string, FileDigest> | undefined, name: string, bytes: ArrayBuffer): Promise<ArrayBuffer> {
  try {
    await checkDigest(files, name, bytes);
  } catch (e) {
    throw new LoadError('corrupt', message(e));
  }
  return bytes;
}

/** A bundle file's bytes, checked against meta.json's `files` digests when they are given. */
export async function fetchChecked(baseUrl: string, name: string, files?: Record<string, FileDigest>): Promise<ArrayBuffer> {
  return checked(files, name, await (await fetchFile(new URL(name, baseUrl).href, name)).arrayBuffer());
}

/** The worker's model cache, or undefined where Cache Storage is missing (not a secure context) or
 * refused (storage blocked for this site): the models are then plain downloads. */
export async function openModelCache(): Promise<Cache | undefined> {
  if (typeof caches === 'undefined') return undefined;
  try {
    return await caches.open(MODEL_CACHE);
  } catch {
    return undefined;
  }
}

/** Where `name` may come from: its URL, its digest and, with both a cache and a digest, its cache key
 * and the copy found under it. */
export interface ModelSource {
  name: string;
  url: string;
  want?: FileDigest;
  key?: string;
  copy?: Response;
}

/** Look `name` up in `store` under its URL and sha256 (a failed look-up counts as no copy). */
export async function modelSource(store: Cache | undefined, baseUrl: string, name: string, files?: Record<string, FileDigest>): Promise<ModelSource> {
  const url = new URL(name, baseUrl).href;
  const want = files?.[name];
  if (!store || !want) return { name, url, want };
  const key = modelCacheKey(url, want.sha256);
  const copy = await store.match(key).catch(() => undefined);
  return { name, url, want, key, copy };
}

/** `res`'s body, reporting the bytes read so far after each chunk. */
async function readBody(res: Response, onBytes: (loaded: number) => void): Promise<ArrayBuffer> {
  if (!res.body) return res.arrayBuffer();
  const reader = res.body.getReader();
  const chunks: Uint8Array[] = [];
  let loaded = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    chunks.push(value);
    loaded += value.byteLength;
    onBytes(loaded);
  }
  const out = new Uint8Array(loaded);
  let at = 0;
  for (const c of chunks) { out.set(c, at); at += c.byteLength; }
  return out.buffer;
}

/** A progress reporter for one file: the first and last report always go, the ones between at most every PROGRESS_MS. */
function reporter(file: string, total: number | undefined, cached: boolean, progress: (p: FileProgress) => void) {
  let last = -Infinity;
  return (loaded: number, final = false) => {
    const now = performance.now();
    if (!final && now - last < PROGRESS_MS) return;
    last = now;
    progress({ file, loaded, total, cached });
  };
}

/** The size a response announces: Content-Length, unless the body is content-encoded (then the
 * length is the compressed one and meta.json's size is the better guess), else meta.json's. */
function announcedSize(res: Response, want?: FileDigest): number | undefined {
  const length = Number(res.headers.get('content-length') ?? NaN);
  const encoded = (res.headers.get('content-encoding') ?? 'identity') !== 'identity';
  return Number.isFinite(length) && length >= 0 && !encoded ? length : want?.bytes;
}

/**
 * `src`'s bytes, checked: the cached copy when it is intact (a damaged one is deleted), else a
 * download, stored in `store` once it passes the check (older copies of the file deleted). `cached`
 * says which it was. A cache that fails to write only costs the next visit a download.
 */
export async function modelFile(store: Cache | undefined, src: ModelSource, files: Record<string, FileDigest> | undefined,
  progress: (p: FileProgress) => void): Promise<{ bytes: ArrayBuffer; cached: boolean }> {
  if (store && src.key && src.copy) {
    const report = reporter(src.name, src.want?.bytes, true, progress);
    report(0);
    try {
      const bytes = await readBody(src.copy, report);
      await checkDigest(files, src.name, bytes);
      report(bytes.byteLength, true);
      return { bytes, cached: true };
    } catch (e) {
      console.warn(`tricmotion: the cached copy of ${src.name} is damaged (${message(e)}); downloading it again`);
      await store.delete(src.key).catch(() => false);
    }
  }
  const res = await fetchFile(src.url, src.name);
  const report = reporter(src.name, announcedSize(res, src.want), false, progress);
  report(0);
  let bytes: ArrayBuffer;
  try {
    bytes = await readBody(res, report);
  } catch (e) {
    throw new LoadError('missing', `${src.name} could not be fetched: the download broke off (${message(e)})`);
  }
  report(bytes.byteLength, true);
  await checked(files, src.name, bytes);
  if (store && src.key) await storeCopy(store, src, bytes);
  return { bytes, cached: false };
}

async function storeCopy(store: Cache, src: ModelSource, bytes: ArrayBuffer): Promise<void> {
  try {
    await store.put(src.key!, new Response(bytes, { headers: { 'Content-Type': 'application/octet-stream', 'Content-Length': String(bytes.byteLength) } }));
    for (const req of await store.keys()) if (isOtherCopy(req.url, src.url, src.key!)) await store.delete(req);
  } catch (e) {
    // a full disk or a quota: the page works, the next visit downloads again
    console.warn(`tricmotion: ${src.name} could not be kept in this browser's cache (${message(e)})`);
  }
}
