/**
 * TriC-Motion Web's service worker: keeps the app shell in Cache Storage, so that after one visit
 * the page opens, loads the model and generates with the network off. Written by hand as plain
 * JavaScript (a classic worker script, no imports); the build (web/sw-build.ts) puts its file list
 * in place of the BUILD value below and writes the result as sw.js next to index.html.
 * web/src/ui/service-worker.ts registers it, in production and test builds only.
 *
 * - Navigations and the files that keep their name from one deploy to the next (models/meta.json,
 *   the tokenizer, intro.json): network first, so a new deploy or model is picked up when online;
 *   the cache answers when the network does not.
 * - The build's files (hashed names: JS, CSS, the onnxruntime .wasm and .mjs): cache first; a new
 *   build has new names.
 * - The .onnx models and the motion bank (bank.json, bank.bin): never answered here. The generator worker keeps them in a cache of its own,
 *   keyed by their sha256 in meta.json (web/src/worker/model-files.ts); offline, that cache answers.
 *
 * Cached responses keep the headers the server sent, COOP/COEP included, so the page is still
 * cross-origin isolated (WASM threads) when it comes from the cache.
 */
const BUILD = __BUILD__;

/** This build's cache; older builds' caches (same prefix) are deleted once it is active. */
const PREFIX = 'tricmotion-app-';
const CACHE = PREFIX + BUILD.id;
const SCOPE = self.registration.scope;
const at = (path) => new URL(path, SCOPE).href;
const SHELL = at('./');
const ASSETS = new Set(BUILD.assets.map(at));

self.addEventListener('install', (event) => {
  // skipWaiting: a new build's worker takes over at once; the page it serves next loads that build
  event.waitUntil(precache().then(() => self.skipWaiting()));
});

/** The shell and every built file must be stored, or this version does not install (the browser
 * tries again on the next visit); the model side and the example clip are stored when they exist
 * (a page without a model says so itself). */
async function precache() {
  const cache = await caches.open(CACHE);
  await Promise.all([SHELL, ...ASSETS].map(async (url) => {
    // a hashed file an older build already holds is the same file: no second download
    const kept = ASSETS.has(url) ? await caches.match(url) : undefined;
    const res = kept ?? (await fetch(url, { cache: ASSETS.has(url) ? 'default' : 'no-cache' }));
    if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
    await cache.put(url, res);
  }));
  await Promise.all(BUILD.optional.map(async (path) => {
    try {
      const res = await fetch(at(path), { cache: 'no-cache' });
      if (res.ok) await cache.put(at(path), res);
    } catch {
      // offline while installing: the next online visit stores it
    }
  }));
}

self.addEventListener('activate', (event) => {
  event.waitUntil((async () => {
    for (const name of await caches.keys()) if (name.startsWith(PREFIX) && name !== CACHE) await caches.delete(name);
  })());
  // no clients.claim(): a page that loaded without this worker keeps the network for its requests,
  // rather than changing hands half way through loading its model
});

self.addEventListener('fetch', (event) => {
  const req = event.request;
  if (req.method !== 'GET' || !req.url.startsWith(SCOPE) || req.headers.has('range')) return;
  const url = new URL(req.url);
  // the generator worker's cache owns the models and the motion bank (keyed by their sha256)
  if (url.pathname.endsWith('.onnx') || /\/bank\.(json|bin)$/.test(url.pathname)) return;
  // one copy per file: a query string (a link's ?x=1) does not make another
  url.search = '';
  url.hash = '';
  event.respondWith(ASSETS.has(url.href) ? cacheFirst(event, url.href) : networkFirst(event, url.href));
});

/** Store a copy of `res` under `key` (only a whole, same-origin answer), without holding up the page. */
function keep(event, cache, key, res) {
  if (res.status === 200 && res.type === 'basic') event.waitUntil(cache.put(key, res.clone()).catch(() => {}));
}

async function cacheFirst(event, key) {
  const cache = await caches.open(CACHE);
  const hit = await cache.match(key);
  if (hit) return hit;
  const res = await fetch(event.request);
  keep(event, cache, key, res);
  return res;
}

async function networkFirst(event, key) {
  const cache = await caches.open(CACHE);
  try {
    const res = await fetch(event.request);
    keep(event, cache, key, res);
    return res;
  } catch (e) {
    // no network: the stored copy; a navigation anywhere in scope gets the page itself
    const hit = (await cache.match(key)) ?? (event.request.mode === 'navigate' ? await cache.match(SHELL) : undefined);
    if (hit) return hit;
    throw e;
  }
}
