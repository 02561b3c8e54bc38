/** Fixture files shared by the web tests. */
import { readFileSync } from 'node:fs';

export function readJson(relativeToTests: string): any {
  return JSON.parse(readFileSync(new URL(`../${relativeToTests}`, import.meta.url), 'utf8'));
}

/** tests/fixtures/web/motion-000000.json (scripts/make_web_fixture.py) */
export const FIXTURE = readJson('fixtures/web/motion-000000.json');
