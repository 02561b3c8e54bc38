/**
 * What the page says is in sight: at 1366x768, 1400x900 and on a phone (390x844), the status line,
 * the progress bar and every message lie inside the window, not covered by anything, after the
 * page has loaded, during a generation and after it, however the controls or the page are scrolled.
 * The example prompts keep to a small box of their own however many there are. No console warning
 * on the way (three.js's PCFSoftShadowMap one was the last).
 * Same setup as e2e.test.ts: the built test page (dist-test/) with the stand-in model, headless Chromium.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { existsSync, mkdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import type { Page } from 'playwright-core';
import { launch, type Browser } from './browser';
import { serve, type StaticServer } from './server';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const DIST = `${REPO}dist-test`;
const ARTIFACTS = `${REPO}test-artifacts`;
const STANDIN = [`${REPO}tests/fixtures/web/standin-model`, `${REPO}tests/fixtures/web/minilm-tokenizer`];
const SIZES: [string, number, number][] = [['laptop', 1366, 768], ['desktop', 1400, 900], ['phone', 390, 844]];
/** seed=-1 is refused (a message at load); the prompt is over the encoder's 77 tokens (a message during the run) */
const HASH = `#prompt=${encodeURIComponent('a person walks forward and then '.repeat(20))}&duration=2&sampler=dpm&steps=4&seed=-1&backend=wasm`;

let standin: StaticServer;
let browser: Browser;

beforeAll(async () => {
  if (!existsSync(`${DIST}/index.html`)) throw new Error('dist-test/index.html is missing: run `npm run build:test` first (npm run test:browser does)');
  mkdirSync(ARTIFACTS, { recursive: true });
  standin = await serve(DIST, { '/models/': STANDIN });
  browser = await launch();
});

afterAll(async () => {
  await browser?.close();
  await standin?.close();
});

/** Installs window.outOfSight() in the page: for the status line, the progress bar and each message,
 * a line saying how it is out of sight (outside the window, empty, or under another element); [] when all are in sight. */
async function installCheck(page: Page): Promise<void> {
  await page.evaluate(() => {
    (window as any).outOfSight = (): string[] => {
      const els: [string, Element][] = [['status', document.getElementById('status')!], ['progress', document.getElementById('progress')!],
        ...Array.from(document.querySelectorAll('#notices li')).map((li, i): [string, Element] => [`message ${i + 1} "${li.textContent!.slice(0, 40)}"`, li])];
      const out: string[] = [];
      for (const [name, el] of els) {
        const r = el.getBoundingClientRect();
        if (r.width < 1 || r.height < 1) out.push(`${name}: empty box`);
        else if (r.left < 0 || r.top < 0 || r.right > innerWidth || r.bottom > innerHeight)
          out.push(`${name}: at x ${r.left.toFixed(0)}-${r.right.toFixed(0)}, y ${r.top.toFixed(0)}-${r.bottom.toFixed(0)} in a ${innerWidth}x${innerHeight} window`);
        else {
          const hit = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
          if (!hit || !el.contains(hit)) out.push(`${name}: covered by ${hit?.tagName.toLowerCase()}#${hit?.id}.${hit?.className}`);
        }
      }
      return out;
    };
  });
}

/** outOfSight() with the controls and the page scrolled to the top, the middle and the bottom, and back. */
async function outOfSightScrolled(page: Page): Promise<string[]> {
  return page.evaluate(() => {
    const scrollers = [document.scrollingElement!, document.querySelector('.sidebar-scroll')!];
    const out: string[] = [];
    for (const where of [0, 0.5, 1]) {
      for (const s of scrollers) s.scrollTop = where * (s.scrollHeight - s.clientHeight);
      out.push(...(window as any).outOfSight().map((line: string) => `scrolled to ${where * 100}%: ${line}`));
    }
    return out;
  });
}

describe('status, progress and messages in sight', () => {
  for (const [name, width, height] of SIZES) {
    it(`${name} ${width}x${height}: after load, during a generation and after it`, async () => {
      const page = await browser.context.newPage();
      const errors: string[] = [];
      page.on('pageerror', (e) => errors.push(String(e)));
      // no console warning on a load and a generation, but two the test browser makes itself: the
      // service worker it blocks, and SwiftShader's "GL Driver Message ... GPU stall due to ReadPixels"
      // (software compositing reads the WebGL canvas back; nothing in web/src reads pixels on a load)
      const browserOwn = /Service Worker registration blocked by Playwright|^\[\.WebGL-\w+\]GL Driver Message .*GPU stall due to ReadPixels/;
      page.on('console', (m) => { if ((m.type() === 'warning' || m.type() === 'error') && !browserOwn.test(m.text())) errors.push(`console ${m.type()}: ${m.text()}`); });
      await page.setViewportSize({ width, height });
      await page.goto(`${standin.url}${HASH}`);
      await page.waitForFunction(() => (window as any).tricmotion?.model?.state === 'ready', null, { timeout: 60_000 });
      // many example prompts stay in a small box that scrolls (the shipped model has 12)
      await page.evaluate(() => (window as any).tricmotion.controls.setExamples(Array.from({ length: 30 }, (_, i) => `a person does motion number ${i + 1} of the examples`)));
      const examples = await page.locator('#examples').evaluate((e) => ({ height: e.getBoundingClientRect().height, scrolls: e.scrollHeight > e.clientHeight }));
      expect(examples.height).toBeLessThan(80);
      expect(examples.scrolls).toBe(true);
      await installCheck(page);
      expect(await page.locator('#notices li').allTextContents()).toEqual([expect.stringMatching(/seed="-1"/)]);
      expect(await outOfSightScrolled(page), 'after load').toEqual([]);
      // during the run: checked as the third step is drawn (by then the long prompt's message is up)
      await page.evaluate(() => {
        const app = (window as any).tricmotion;
        const onWorker = app.onWorker.bind(app);
        app.onWorker = (m: any) => {
          onWorker(m);
          if (m.type === 'step' && m.i === 2) (window as any).during = { status: document.getElementById('status')!.textContent, out: (window as any).outOfSight() };
        };
      });
      await page.click('#generate');
      await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 120_000 });
      const during = await page.evaluate(() => (window as any).during);
      expect(during.status).toMatch(/^Step 3\/4/);
      expect(during.out, 'during the run').toEqual([]);
      expect(await page.locator('#notices li').allTextContents()).toContainEqual(expect.stringMatching(/the model reads only the first 77/));
      expect(errors, 'page errors and console warnings of the load and the run').toEqual([]);
      await page.screenshot({ path: `${ARTIFACTS}/layout-${width}x${height}.png` });
      expect(await outOfSightScrolled(page), 'after the run').toEqual([]);
      await page.close();
    });
  }
});
