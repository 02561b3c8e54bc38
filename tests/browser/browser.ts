/** Headless Debian Chromium through playwright-core, flags as in docs/design.md ("Runtime facts the code depends on"). */
import { chromium, type BrowserContext } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const CHROMIUM = process.env.CHROMIUM_PATH ?? '/usr/bin/chromium';

const FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  // WebGL for three.js on the software rasteriser
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
];
export const WEBGPU_FLAGS = ['--enable-unsafe-webgpu', '--use-webgpu-adapter=swiftshader'];

export interface Browser {
  context: BrowserContext;
  close(): Promise<void>;
}

/**
 * A fresh profile in a temp dir each time (launchPersistentContext refuses --user-data-dir in args).
 * The page's service worker (web/sw.js) is blocked unless `serviceWorkers: 'allow'`: a test that
 * intercepts files (page.route does not see what a service worker fetches) or a timing must not
 * have it; the offline test asks for it.
 */
export async function launch(extraFlags: string[] = [], { serviceWorkers = 'block' }: { serviceWorkers?: 'allow' | 'block' } = {}): Promise<Browser> {
  const dir = mkdtempSync(join(tmpdir(), 'tricmotion-chromium-'));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: CHROMIUM,
    headless: true,
    args: [...FLAGS, ...extraFlags],
    viewport: { width: 1400, height: 900 },
    serviceWorkers,
  });
  return {
    context,
    close: async () => { await context.close(); rmSync(dir, { recursive: true, force: true }); },
  };
}
