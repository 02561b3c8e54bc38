/**
 * The model download and the copies this browser keeps, on the built page (dist-test/) with the
 * stand-in model, each case in a fresh Chromium profile with the service worker allowed:
 *
 * 1. the first visit shows the download in bytes per file and in all; a reload reads the models
 *    from Cache Storage (the server sees no second request for them) and says so;
 * 2. after one visit, with the network off and the server gone, a reload opens the page (still
 *    cross-origin isolated), loads the model and generates;
 * 3. a damaged cached model file is replaced without a word, and an older model's copy is dropped.
 */
import { afterEach, beforeAll, describe, expect, it } from 'vitest';
import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import type { Page } from 'playwright-core';
import { MODEL_CACHE, modelCacheKey } from '../../web/src/core/model-cache';
import { launch, type Browser } from './browser';
import { serve, type StaticServer } from './server';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const DIST = `${REPO}dist-test`;
const STANDIN = [`${REPO}tests/fixtures/web/standin-model`, `${REPO}tests/fixtures/web/minilm-tokenizer`];
const FILES: Record<string, { sha256: string; bytes: number }> = JSON.parse(readFileSync(`${STANDIN[0]}/meta.json`, 'utf8')).files;
const FROM_CACHE = "Loading the models from this browser's cache…";

/** What the sidebar showed while the page loaded: each distinct (status, download box) state. */
interface Seen { status: string; hidden: boolean; lines: string[]; value: string | null }

let open: { browser: Browser; server: StaticServer }[] = [];

beforeAll(() => {
  if (!existsSync(`${DIST}/index.html`)) throw new Error('dist-test/index.html is missing: run `npm run build:test` first (npm run test:browser does)');
});

afterEach(async () => {
  for (const { browser, server } of open) { await browser.close(); await server.close(); }
  open = [];
});

/** A fresh profile and a stand-in server; the page records what its status and download box show. */
async function fresh(): Promise<{ browser: Browser; server: StaticServer; page: Page; errors: string[] }> {
  const browser = await launch([], { serviceWorkers: 'allow' });
  const server = await serve(DIST, { '/models/': STANDIN });
  open.push({ browser, server });
  const page = await browser.context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.addInitScript(() => {
    const seen: Seen[] = ((window as any).seen = []);
    let last = '';
    new MutationObserver(() => {
      // the observer fires while the HTML is still being parsed: #download may be there before its
      // children (reading those then was this test's intermittent "reading 'children'" page error)
      const box = document.getElementById('download'), status = document.getElementById('status');
      const text = document.getElementById('download-text'), bar = document.getElementById('download-bar');
      if (!box || !status || !text || !bar) return;
      const s: Seen = { status: status.textContent ?? '', hidden: box.hidden, lines: Array.from(text.children, (c) => c.textContent ?? ''),
        value: bar.getAttribute('value') };
      const key = JSON.stringify(s);
      if (key !== last) { seen.push(s); last = key; }
    }).observe(document, { subtree: true, childList: true, attributes: true, characterData: true });
  });
  return { browser, server, page, errors };
}

const seen = (page: Page): Promise<Seen[]> => page.evaluate(() => (window as any).seen);
const downloads = (server: StaticServer, file: string) => server.requests.filter((p) => p === `/models/${file}`).length;
const notices = (page: Page) => page.locator('#notices li.error, #notices li.warn').allTextContents();

async function ready(page: Page): Promise<void> {
  await page.waitForFunction(() => (window as any).tricmotion?.model?.state === 'ready', null, { timeout: 60_000 });
}

/** The first visit: the model ready and the service worker active (its install stores the shell). */
async function firstVisit(page: Page, server: StaticServer, hash = '#backend=wasm'): Promise<void> {
  await page.goto(`${server.url}${hash}`);
  await ready(page);
  await expect.poll(() => page.evaluate(async () => (await navigator.serviceWorker.getRegistration())?.active?.state), { timeout: 90_000 }).toBe('activated');
}

async function generate(page: Page) {
  await page.click('#generate');
  await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 120_000 });
  return page.evaluate(() => {
    const clip = (window as any).tricmotion.viewer.clip;
    const joints = Array.from(clip.joints as Float32Array);
    return { frames: clip.frames as number, finite: joints.every(Number.isFinite), joints };
  });
}

describe('the model download and this browser’s copies (stand-in model)', () => {
  it('shows the download in bytes, then loads the models from the cache on a reload', async () => {
    const { page, server, errors } = await fresh();
    await firstVisit(page, server);
    const first = await seen(page);
    const shown = first.filter((s) => !s.hidden);
    expect(first.map((s) => s.status)).toContain('Downloading the models…');
    const kB = (n: number) => (n / 1e3).toFixed(1);
    const d = FILES['denoiser.onnx'].bytes, t = FILES['text_encoder.onnx'].bytes;
    expect(shown.flatMap((s) => s.lines)).toEqual(expect.arrayContaining([
      `denoiser.onnx ${kB(d)} of ${kB(d)} kB`, `text_encoder.onnx ${kB(t)} of ${kB(t)} kB`, `Total ${kB(d + t)} of ${kB(d + t)} kB`]));
    expect(shown.at(-1)!.value).toBe('1');
    expect(first.at(-1)!.hidden).toBe(true);   // gone once the model is ready
    expect(await page.locator('#download-bar').evaluate((e) => e.tagName)).toBe('PROGRESS');
    expect([downloads(server, 'denoiser.onnx'), downloads(server, 'text_encoder.onnx')]).toEqual([1, 1]);
    expect(await page.locator('#backend-badge').textContent()).not.toMatch(/cache/);
    // the badge's tooltip says where the load went; the stages add up to the total it shows
    const title = await page.locator('#backend-badge').getAttribute('title');
    const stages = [...(title ?? '').matchAll(/(\w+) ([\d.]+) s/g)].map((m) => [m[1], Number(m[2])] as const);
    expect(stages.map(([k]) => k)).toEqual(['meta', 'files', 'sessions', 'warmup']);
    const total = Number((await page.locator('#backend-badge').textContent())!.match(/loaded in ([\d.]+) s/)![1]);
    expect(Math.abs(stages.reduce((a, [, v]) => a + v, 0) - total)).toBeLessThanOrEqual(0.07);

    await page.reload();
    await ready(page);
    const again = await seen(page);
    expect(again.map((s) => s.status)).toContain(FROM_CACHE);
    expect(again.map((s) => s.status)).not.toContain('Downloading the models…');
    expect(again.flatMap((s) => s.lines)).toContain(`denoiser.onnx ${kB(d)} of ${kB(d)} kB (cached)`);
    expect(await page.locator('#backend-badge').textContent()).toMatch(/loaded in [\d.]+ s from this browser's cache/);
    expect([downloads(server, 'denoiser.onnx'), downloads(server, 'text_encoder.onnx')]).toEqual([1, 1]);
    expect(await page.evaluate(() => navigator.serviceWorker.controller !== null)).toBe(true);
    expect(await notices(page)).toEqual([]);
    expect(errors).toEqual([]);
  });

  it('opens, loads the model and generates offline after one visit', async () => {
    const { browser, page, server, errors } = await fresh();
    const hash = '#prompt=a%20person%20walks&duration=3&sampler=dpm&steps=4&seed=5&backend=wasm';
    await firstVisit(page, server, hash);
    const online = await generate(page);
    await browser.context.setOffline(true);
    await server.close();   // and nothing answers at all: only this browser's caches can
    await page.reload();
    await ready(page);
    expect(await page.evaluate(() => ({ isolated: crossOriginIsolated, controlled: navigator.serviceWorker.controller !== null })))
      .toEqual({ isolated: true, controlled: true });
    expect((await seen(page)).map((s) => s.status)).toContain(FROM_CACHE);
    const offline = await generate(page);
    expect([offline.frames, offline.finite]).toEqual([60, true]);
    expect(offline.joints).toEqual(online.joints);   // the same link, the same motion
    expect(await notices(page)).toEqual([]);
    expect(errors).toEqual([]);
  });

  it('replaces a damaged cached model file silently and keeps one copy per file', async () => {
    const { page, server, errors } = await fresh();
    await firstVisit(page, server);
    const url = new URL('models/denoiser.onnx', server.url).href;
    const key = modelCacheKey(url, FILES['denoiser.onnx'].sha256);
    const older = modelCacheKey(url, '0'.repeat(64));   // a copy of an earlier model under the same URL
    await page.evaluate(async ({ name, key, older }) => {
      const cache = await caches.open(name);
      await cache.put(key, new Response('these are not the model bytes'));
      await cache.put(older, new Response('an older model'));
    }, { name: MODEL_CACHE, key, older });
    await page.reload();
    await ready(page);
    const statuses = (await seen(page)).map((s) => s.status);
    expect(statuses.indexOf('Downloading the models…')).toBeGreaterThan(statuses.indexOf(FROM_CACHE));
    expect(await notices(page)).toEqual([]);
    expect([downloads(server, 'denoiser.onnx'), downloads(server, 'text_encoder.onnx')]).toEqual([2, 1]);
    const copies = await page.evaluate(async ({ name, path }) => {
      const cache = await caches.open(name);
      const keys = (await cache.keys()).filter((r) => new URL(r.url).pathname === path);
      return Promise.all(keys.map(async (r) => ({ url: r.url, bytes: (await (await cache.match(r))!.arrayBuffer()).byteLength })));
    }, { name: MODEL_CACHE, path: '/models/denoiser.onnx' });
    expect(copies).toEqual([{ url: key, bytes: FILES['denoiser.onnx'].bytes }]);
    expect(errors).toEqual([]);
  });
});
