/** A tiny static HTTP server for dist/ with the cross-origin isolation headers the app wants. */
import { createServer, type Server } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize } from 'node:path';
import type { AddressInfo } from 'node:net';

const TYPES: Record<string, string> = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.mjs': 'text/javascript', '.css': 'text/css',
  '.json': 'application/json', '.wasm': 'application/wasm', '.onnx': 'application/octet-stream', '.png': 'image/png',
  '.svg': 'image/svg+xml',
};

export interface StaticServer {
  url: string;
  /** the path of every request so far, in order (a test counts its model downloads) */
  requests: string[];
  close(): Promise<void>;
}

async function isFile(path: string): Promise<boolean> {
  try {
    return (await stat(path)).isFile();
  } catch {
    return false;
  }
}

/**
 * Serve `root`; `overlays` maps a URL prefix (e.g. "/models/") to folders searched in order before
 * root (the browser test puts a stand-in model there). Every response is `no-store` (a test's
 * page.route must see every request) unless `cacheAssets`: then /assets/ (Vite's content-hashed
 * files: the bundles and onnxruntime's .wasm) is `immutable`, as a static host serves them, so the
 * benchmark's second visit finds them in the browser's HTTP cache (scripts/bench_browser.ts).
 */
export async function serve(root: string, overlays: Record<string, string[]> = {}, { cacheAssets = false }: { cacheAssets?: boolean } = {}): Promise<StaticServer> {
  const requests: string[] = [];
  const server: Server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent((req.url ?? '/').split('?')[0])).replace(/^(\.\.[/\\])+/, '');
    requests.push(path);
    const cache = cacheAssets && path.startsWith('/assets/') ? 'public, max-age=31536000, immutable' : 'no-store';
    const headers = { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp', 'Cache-Control': cache };
    const candidates: string[] = [];
    for (const [prefix, dirs] of Object.entries(overlays))
      if (path.startsWith(prefix)) for (const d of dirs) candidates.push(join(d, path.slice(prefix.length)));
    if (!Object.keys(overlays).some((p) => path.startsWith(p))) candidates.push(join(root, path.endsWith('/') ? `${path}index.html` : path));
    let file = '';
    for (const c of candidates) if (!c.includes('..') && (await isFile(c))) { file = c; break; }
    try {
      if (!file) throw new Error('not a file');
      const body = await readFile(file);
      res.writeHead(200, { ...headers, 'Content-Type': TYPES[extname(file)] ?? 'application/octet-stream', 'Content-Length': body.length });
      res.end(body);
    } catch {
      res.writeHead(404, { ...headers, 'Content-Type': 'text/plain' });
      res.end('not found');
    }
  });
  await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
  const { port } = server.address() as AddressInfo;
  return {
    url: `http://127.0.0.1:${port}/`,
    requests,
    close: () => new Promise<void>((resolve) => { server.closeAllConnections(); server.close(() => resolve()); }),
  };
}
