/**
 * Screenshot of the page after a generation with the shipped model (public/models) at 1400x900, a
 * heatmap cell picked so the joints carry S-Fus colours (and OUT-help.png with "What am I looking at?" open): `npm run build:test`, then
 * node -e "import('vite').then((v) => v.runnerImport('./scripts/shot_sfus.ts', { configFile: false }))" -- OUT.png
 */
import { serve } from '../tests/browser/server';
import { launch } from '../tests/browser/browser';

const out = process.argv[process.argv.length - 1].endsWith('.png') ? process.argv[process.argv.length - 1] : '/tmp/sfus-view.png';
const root = new URL('..', import.meta.url).pathname;
const server = await serve(`${root}dist-test`, { '/models/': [`${root}public/models`] });
const browser = await launch();
try {
  const page = await browser.context.newPage();
  await page.goto(`${server.url}/#prompt=a%20person%20walks%20forward%20and%20waves&duration=4&sampler=dpm&steps=10&seed=3&backend=wasm`);
  await page.waitForFunction(() => (window as any).tricmotion?.model.state === 'ready', null, { timeout: 120_000 });
  await page.click('#generate');
  await page.waitForFunction(() => (window as any).tricmotion.job === null && /^Done/.test(document.getElementById('status')!.textContent!), null, { timeout: 240_000 });
  await page.evaluate(() => (window as any).tricmotion.sfus.select(6, 1));
  await page.waitForTimeout(500);
  await page.screenshot({ path: out });
  console.log(`saved ${out}`);
  await page.click('#sfus-help summary');
  await page.screenshot({ path: out.replace(/\.png$/, '-help.png') });
} finally {
  await browser.close();
  await server.close();
}
