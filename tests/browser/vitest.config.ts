import { defineConfig } from 'vitest/config';

// The browser test: run by `npm run test:browser` after `npm run build:test` (it serves dist-test/: the page with its test hooks).
export default defineConfig({
  test: {
    include: ['tests/browser/**/*.test.ts'],
    testTimeout: 300_000,
    hookTimeout: 120_000,
    fileParallelism: false,
  },
});
