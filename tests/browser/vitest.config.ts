import { defineConfig } from 'vitest/config';

// The browser test: run by `npm run test:browser` after `npm run build` (it serves dist/).
export default defineConfig({
  test: {
    include: ['tests/browser/**/*.test.ts'],
    testTimeout: 300_000,
    hookTimeout: 120_000,
    fileParallelism: false,
  },
});
