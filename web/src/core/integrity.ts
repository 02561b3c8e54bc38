/**
 * The bundle's files against the sha256 and size that meta.json lists for them (`files`, written by
 * `tricmotion export`; python/tricmotion/bundle.py check_file does the same for the CLI). Checked
 * before an onnxruntime session is made or the tokenizer is read: a damaged download or a swapped
 * file is refused with a message naming it, never run.
 */
export interface FileDigest { sha256: string; bytes: number }

/** sha256 of `bytes` as lowercase hex (SubtleCrypto; workers and pages in a secure context). */
export async function sha256Hex(bytes: ArrayBuffer): Promise<string> {
  const digest = await crypto.subtle.digest('SHA-256', bytes);
  return Array.from(new Uint8Array(digest), (b) => b.toString(16).padStart(2, '0')).join('');
}

/** Whether this context can check digests (SubtleCrypto exists only in secure contexts). */
export function canCheckDigests(): boolean {
  return typeof crypto !== 'undefined' && crypto.subtle !== undefined;
}

/**
 * Throws an Error naming `name` when `bytes` is not the file `files` describes, or when `files` does
 * not list it (parseMeta refuses that first); nothing to check without `files` (an older export, or no
 * SubtleCrypto: the worker says so).
 */
export async function checkDigest(files: Record<string, FileDigest> | undefined, name: string, bytes: ArrayBuffer): Promise<void> {
  if (files === undefined) return;
  const want = files[name];
  if (!want) throw new Error(`meta.json: files lacks ${name}, so it cannot be checked (re-run tricmotion export)`);
  if (bytes.byteLength !== want.bytes)
    throw new Error(`${name} is ${bytes.byteLength} bytes, meta.json says ${want.bytes}: the file is damaged or not this model's`);
  const got = await sha256Hex(bytes);
  if (got !== want.sha256) throw new Error(`${name} does not match its sha256 in meta.json (got ${got.slice(0, 12)}…): the file is damaged or not this model's`);
}
