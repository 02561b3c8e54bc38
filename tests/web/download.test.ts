/**
 * The words and keys of the model download (web/src/core/download.ts, core/model-cache.ts); the
 * download and the caches themselves run in tests/browser/offline.test.ts.
 */
import { describe, expect, it } from 'vitest';
import { downloadSummary, fileProgressText, sizeText } from '../../web/src/core/download';
import { isOtherCopy, modelCacheKey } from '../../web/src/core/model-cache';

const SHA = 'ab'.repeat(32);

describe('download sizes', () => {
  it('writes both numbers in the unit of the larger, decimal', () => {
    expect(sizeText(3_140_000, 6_822_149)).toBe('3.1 of 6.8 MB');
    expect(sizeText(23_038_813, 23_038_813)).toBe('23.0 of 23.0 MB');
    expect(sizeText(24, 1597)).toBe('0.0 of 1.6 kB');
    expect(sizeText(24, 24)).toBe('24 of 24 bytes');
    expect(sizeText(0, 0)).toBe('0 of 0 bytes');
    expect(sizeText(2.5e9, 3e9)).toBe('2.5 of 3.0 GB');
  });

  it('writes the bytes read alone when the size is unknown, and a count past the size as read', () => {
    expect(sizeText(3_140_000)).toBe('3.1 MB');
    expect(sizeText(7_000_000, 6_822_149)).toBe('7.0 of 6.8 MB');
  });

  it('names the file and says when it came from the cache', () => {
    expect(fileProgressText({ file: 'denoiser.onnx', loaded: 3_140_000, total: 6_822_149, cached: false })).toBe('denoiser.onnx 3.1 of 6.8 MB');
    expect(fileProgressText({ file: 'denoiser.onnx', loaded: 6_822_149, total: 6_822_149, cached: true })).toBe('denoiser.onnx 6.8 of 6.8 MB (cached)');
  });

  it('sums the files for the total and the bar', () => {
    const s = downloadSummary([
      { file: 'denoiser.onnx', loaded: 3_100_000, total: 6_822_149, cached: false },
      { file: 'text_encoder.onnx', loaded: 10_000_000, total: 23_038_813, cached: false },
    ]);
    expect(s.lines).toEqual(['denoiser.onnx 3.1 of 6.8 MB', 'text_encoder.onnx 10.0 of 23.0 MB']);
    expect(s.total).toBe('Total 13.1 of 29.9 MB');
    expect(s.fraction).toBeCloseTo(13_100_000 / 29_860_962, 9);
  });

  it('has no fraction while a size is unknown, no total line for one file, and counts a compressed overshoot as read', () => {
    const unknown = downloadSummary([{ file: 'a', loaded: 5, total: 10, cached: false }, { file: 'b', loaded: 5, cached: false }]);
    expect([unknown.total, unknown.fraction]).toEqual(['Total 10 bytes', undefined]);
    const one = downloadSummary([{ file: 'a', loaded: 5, total: 10, cached: true }]);
    expect([one.lines, one.total, one.fraction]).toEqual([['a 5 of 10 bytes (cached)'], undefined, 0.5]);
    expect(downloadSummary([{ file: 'a', loaded: 12, total: 10, cached: false }, { file: 'b', loaded: 0, total: 0, cached: false }]).fraction).toBe(1);
    expect(downloadSummary([{ file: 'a', loaded: 0, total: 0, cached: false }]).fraction).toBe(1);
  });
});

describe('model cache keys', () => {
  it('adds the sha256 to the URL, so another model under the same URL has another key', () => {
    expect(modelCacheKey('http://127.0.0.1:4173/models/denoiser.onnx', SHA)).toBe(`http://127.0.0.1:4173/models/denoiser.onnx?sha256=${SHA}`);
    expect(modelCacheKey('https://x.org/m/denoiser.onnx?v=2#frag', SHA)).toBe(`https://x.org/m/denoiser.onnx?v=2&sha256=${SHA}`);
    expect(modelCacheKey('https://x.org/m/denoiser.onnx', SHA)).not.toBe(modelCacheKey('https://x.org/m/denoiser.onnx', 'cd'.repeat(32)));
  });

  it('finds the other copies of the same file only', () => {
    const url = 'https://x.org/m/denoiser.onnx';
    const keep = modelCacheKey(url, SHA);
    expect(isOtherCopy(modelCacheKey(url, '0'.repeat(64)), url, keep)).toBe(true);
    expect(isOtherCopy(keep, url, keep)).toBe(false);
    expect(isOtherCopy(modelCacheKey('https://x.org/m/text_encoder.onnx', SHA), url, keep)).toBe(false);
    expect(isOtherCopy(modelCacheKey('https://y.org/m/denoiser.onnx', SHA), url, keep)).toBe(false);
  });
});
