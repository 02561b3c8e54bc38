/**
 * The build step of the service worker (web/sw.js): writes sw.js into the build with the list of
 * files it stores at install. The list is the build's own output (JS, CSS, the onnxruntime .wasm
 * and .mjs, all with hashed names) and the public files the page reads by a fixed name, except the
 * .onnx models (the generator worker caches those itself, keyed by sha256). Its id hashes every
 * built file, so a new build is a new sw.js and the browser installs it.
 */
import { createHash } from 'node:crypto';
import { readFileSync } from 'node:fs';
import type { Plugin } from 'vite';

/** Public files read by a fixed name; stored when the server has them (a deploy may have no model). */
const OPTIONAL = ['intro.json', 'models/meta.json', 'models/tokenizer.json', 'models/tokenizer_config.json'];
const TOKEN = '__BUILD__';

export function serviceWorker(source: string): Plugin {
  return {
    name: 'tricmotion-service-worker',
    apply: 'build',
    enforce: 'post', // after Vite's own plugins have put index.html and the worker's files into the bundle
    generateBundle(_options, bundle) {
      const template = readFileSync(source, 'utf8');
      if (template.split(TOKEN).length !== 2) this.error(`${source} must hold ${TOKEN} exactly once (where the build puts its file list)`);
      const names = Object.keys(bundle).filter((f) => !f.endsWith('.map')).sort();
      const hash = createHash('sha256');
      for (const f of names) {
        const out = bundle[f];
        hash.update(f).update(out.type === 'chunk' ? out.code : out.source);
      }
      const build = { id: hash.digest('hex').slice(0, 16), assets: names.filter((f) => !f.endsWith('.html')), optional: OPTIONAL };
      this.emitFile({ type: 'asset', fileName: 'sw.js', source: template.replace(TOKEN, JSON.stringify(build)) });
    },
  };
}
