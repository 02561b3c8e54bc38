import { defineConfig } from 'vite';
import { fileURLToPath } from 'node:url';
import { serviceWorker } from './sw-build.ts';

const repo = fileURLToPath(new URL('..', import.meta.url));

// Cross-origin isolation lets onnxruntime-web use WASM threads (SharedArrayBuffer).
const isolation = {
  'Cross-Origin-Opener-Policy': 'same-origin',
  'Cross-Origin-Embedder-Policy': 'require-corp',
};

// mode "test" (npm run build:test) keeps the test hooks (worker/protocol.ts TestHook) and builds into dist-test/
export default defineConfig(({ mode }) => ({
  root: fileURLToPath(new URL('.', import.meta.url)),
  base: './',
  publicDir: `${repo}public`,
  plugins: [serviceWorker(fileURLToPath(new URL('sw.js', import.meta.url)))], // sw.js: the offline copy of the app shell
  build: { outDir: mode === 'test' ? `${repo}dist-test` : `${repo}dist`, emptyOutDir: true, target: 'es2022', chunkSizeWarningLimit: 1500 },
  worker: { format: 'es' },
  appType: 'mpa', // a missing file is a 404, not the index page
  optimizeDeps: { exclude: ['onnxruntime-web'] },
  server: { headers: isolation, fs: { allow: [repo] } },
  preview: { headers: isolation },
}));
