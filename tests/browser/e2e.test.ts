/**
 * End-to-end test of the built page (dist/) in headless Chromium.
 *
 * Always: the fixture motion plays, the canvas is not blank, settings from the link are applied and
 * odd ones reported. Screenshots go to test-artifacts/.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { existsSync, mkdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import type { Page } from 'playwright-core';
import { launch, type Browser } from './browser';
import { serve, type StaticServer } from './server';

const REPO = fileURLToPath(new URL('../..', import.meta.url));
const DIST = `${REPO}dist`;
const ARTIFACTS = `${REPO}test-artifacts`;

let server: StaticServer;
let browser: Browser;

beforeAll(async () => {
  if (!existsSync(`${DIST}/index.html`)) throw new Error('dist/index.html is missing: run `npm run build` first (npm run test:browser does)');
  mkdirSync(ARTIFACTS, { recursive: true });
  server = await serve(DIST);
  browser = await launch();
});

afterAll(async () => {
  await browser?.close();
  await server?.close();
});

/** Mean and variance of the canvas luminance (0-255), read through a 2D canvas. */
async function canvasStats(page: Page): Promise<{ mean: number; variance: number; width: number }> {
  return page.evaluate(() => {
    const src = document.getElementById('viewer') as HTMLCanvasElement;
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const ctx = c.getContext('2d')!;
    ctx.drawImage(src, 0, 0);
    const px = ctx.getImageData(0, 0, c.width, c.height).data;
    let sum = 0; let sum2 = 0; const n = px.length / 4;
    for (let i = 0; i < px.length; i += 4) {
      const y = 0.299 * px[i] + 0.587 * px[i + 1] + 0.114 * px[i + 2];
      sum += y; sum2 += y * y;
    }
    const mean = sum / n;
    return { mean, variance: sum2 / n - mean * mean, width: c.width };
  });
}

async function openPage(hash = ''): Promise<{ page: Page; errors: string[] }> {
  const page = await browser.context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${server.url}${hash}`);
  await page.waitForFunction(() => (window as any).tricmotion?.viewer?.clip != null, null, { timeout: 30_000 });
  return { page, errors };
}

async function downloadOf(page: Page, button: string, timeout = 30_000): Promise<{ name: string; body: Buffer }> {
  const [download] = await Promise.all([page.waitForEvent('download', { timeout }), page.click(button)]);
  const stream = await download.createReadStream();
  const parts: Buffer[] = [];
  for await (const chunk of stream) parts.push(chunk as Buffer);
  return { name: download.suggestedFilename(), body: Buffer.concat(parts) };
}

describe('page with the fixture motion', () => {
  it('plays the fixture clip on a non-blank canvas', async () => {
    const { page, errors } = await openPage();
    const frames = await page.evaluate(() => (window as any).tricmotion.viewer.clip.frames);
    expect(frames).toBe(116);
    const f0 = await page.evaluate(() => (window as any).tricmotion.viewer.playback.position);
    await page.waitForTimeout(1500);
    const f1 = await page.evaluate(() => (window as any).tricmotion.viewer.playback.position);
    expect(f1).not.toBe(f0);
    const stats = await canvasStats(page);
    expect(stats.width).toBeGreaterThan(100);
    expect(stats.variance).toBeGreaterThan(20);
    await page.screenshot({ path: `${ARTIFACTS}/fixture.png` });
    expect(errors).toEqual([]);
    await page.close();
  });

  it('applies settings from the link and reports odd ones', async () => {
    const { page } = await openPage('#prompt=a%20person%20jumps&sampler=ddim&steps=500&seed=7');
    expect(await page.inputValue('#prompt')).toBe('a person jumps');
    expect(await page.inputValue('#sampler')).toBe('ddim');
    expect(await page.inputValue('#seed')).toBe('7');
    expect(await page.inputValue('#steps')).toBe('10');
    await expect.poll(() => page.locator('#notices li.warn').allTextContents()).toEqual([expect.stringMatching(/steps="500"/)]);
    await page.close();
  });

  it('refuses an empty prompt with a message', async () => {
    const { page } = await openPage('#prompt=');
    await page.click('#generate');
    await expect.poll(() => page.locator('#notices li.error').allTextContents()).toEqual([expect.stringMatching(/prompt is empty/)]);
    await page.close();
  });

  it('exports BVH, JSON, PNG and WebM of the shown clip', async () => {
    const { page } = await openPage();
    const bvh = await downloadOf(page, '#export-bvh');
    expect(bvh.name).toMatch(/\.bvh$/);
    expect(bvh.body.toString('utf8')).toMatch(/^HIERARCHY\nROOT pelvis\n[\s\S]*MOTION\nFrames: 116\n/);
    const json = await downloadOf(page, '#export-json');
    const parsed = JSON.parse(json.body.toString('utf8'));
    expect(parsed.joints).toHaveLength(116);
    expect(parsed.joints[0]).toHaveLength(22);
    const png = await downloadOf(page, '#export-png');
    expect(png.body.subarray(1, 4).toString('ascii')).toBe('PNG');
    expect(png.body.length).toBeGreaterThan(10_000);
    const webm = await downloadOf(page, '#export-webm', 60_000);
    expect(webm.body.subarray(0, 4).toString('hex')).toBe('1a45dfa3'); // EBML header
    expect(webm.body.length).toBeGreaterThan(10_000);
    await page.close();
  });
});
