/** Fixture files shared by the web tests. */
import { readFileSync } from 'node:fs';

export function readJson(relativeToTests: string): any {
  return JSON.parse(readFileSync(new URL(`../${relativeToTests}`, import.meta.url), 'utf8'));
}

/** tests/fixtures/web/motion-000000.json (python -m tricmotion.goldens web) */
export const FIXTURE = readJson('fixtures/web/motion-000000.json');
