/**
 * The page's BVH and GLB exports against Python's (tests/golden/bvh.json, python -m tricmotion.goldens bvh):
 * the same rest offsets, rotations and BVH text (numbers to 1e-4), and both GLBs (Python's, written
 * with numpy, and the page's, written by three's GLTFExporter) read back by three's GLTFLoader with
 * the joints where the clip has them, within the fit error.
 */
import { describe, expect, it } from 'vitest';
import { AnimationMixer, Bone, LoopOnce, Vector3, type Object3D } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import type { Clip } from '../../web/src/core/clip';
import { toBvh } from '../../web/src/core/bvh';
import { EULER_GAIN, EULER_ORDERS, LOCK, TIE, ODD_ORDERS, PRIOR_GAIN, PRIOR_SLACK, PROCRUSTES_ITERATIONS, ROTATION_PRIOR, STRETCH_TOLERANCE, continuousQuaternions, fitClip, restOffsets } from '../../web/src/core/fit';
import { toGlb } from '../../web/src/core/gltf';
import { readJson } from './fixtures';

interface Case {
  name: string; frames: number; fps: number; joint_names: string[]; parents: number[]; offsets: number[] | null;
  joints: number[]; rest: number[]; quaternions: number[]; max_error: number; mean_error: number; stretched: number[]; bvh: string; glb: string;
}
const golden: { format: string; constants: Record<string, number | string[]>; cases: Case[] } = readJson('golden/bvh.json');

// GLTFExporter reads its blobs with FileReader, which Node does not have
class NodeFileReader {
  result: ArrayBuffer | null = null;
  onloadend: (() => void) | null = null;
  readAsArrayBuffer(blob: Blob) { void blob.arrayBuffer().then((b) => { this.result = b; this.onloadend?.(); }); }
}
(globalThis as { FileReader?: unknown }).FileReader ??= NodeFileReader;

const rows = (flat: number[], width: number) => Array.from({ length: flat.length / width }, (_, i) => flat.slice(width * i, width * i + width));

function clipOf(c: Case): Clip {
  return {
    joints: Float32Array.from(c.joints), frames: c.frames, fps: c.fps, title: c.name,
    skeleton: { jointNames: c.joint_names, parents: c.parents, offsets: c.offsets ? rows(c.offsets, 3) as [number, number, number][] : undefined },
  };
}

/** Largest difference between the numbers of two texts whose other words must match. */
function numberDiff(a: string, b: string): number {
  const ta = a.trim().split(/\s+/), tb = b.trim().split(/\s+/);
  expect(ta.length).toBe(tb.length);
  let m = 0;
  ta.forEach((w, i) => {
    const x = Number(w), y = Number(tb[i]);
    if (Number.isNaN(x) || Number.isNaN(y)) expect(w).toBe(tb[i]);
    else m = Math.max(m, Math.abs(x - y));
  });
  return m;
}

/** Joint positions (F, J) from a GLB through GLTFLoader and an AnimationMixer, at t / fps. */
async function glbPositions(data: ArrayBuffer, names: string[], frames: number, fps: number): Promise<{ pos: Float32Array; keys: number; skins: number }> {
  const gltf = await new GLTFLoader().parseAsync(data, '');
  const bones = names.map((n) => {
    const b = gltf.scene.getObjectByName(n);
    if (!b) throw new Error(`the GLB has no node ${n}`);
    return b as Object3D;
  });
  expect(gltf.animations).toHaveLength(1);
  const animation = gltf.animations[0];
  const mixer = new AnimationMixer(gltf.scene);
  const action = mixer.clipAction(animation);
  action.setLoop(LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const pos = new Float32Array(frames * names.length * 3);
  const v = new Vector3();
  for (let t = 0; t < frames; t++) {
    mixer.setTime(t / fps);
    gltf.scene.updateMatrixWorld(true);
    bones.forEach((b, j) => { b.getWorldPosition(v); pos.set([v.x, v.y, v.z], (t * names.length + j) * 3); });
  }
  const json = gltf.parser.json as { skins?: unknown[] };
  expect(bones.every((b) => b instanceof Bone)).toBe(true);       // joints of a skin: GLTFLoader makes Bones
  return { pos, keys: animation.tracks[0].times.length, skins: json.skins?.length ?? 0 };
}

function maxDistance(a: ArrayLike<number>, b: ArrayLike<number>): number {
  let m = 0;
  for (let i = 0; i < a.length; i += 3) m = Math.max(m, Math.hypot(a[i] - b[i], a[i + 1] - b[i + 1], a[i + 2] - b[i + 2]));
  return m;
}

describe('BVH and GLB exports against tests/golden/bvh.json (Python)', () => {
  it('the golden file has the four cases, and the fit uses its constants', () => {
    expect(golden.format).toBe('tricmotion-golden-bvh/1');
    expect(golden.cases.map((c) => c.name)).toEqual(['fixture', 'synthetic', 'generated', 'lie-down']);
    expect(golden.constants).toEqual({ procrustes_iterations: PROCRUSTES_ITERATIONS, rotation_prior: ROTATION_PRIOR, prior_gain: PRIOR_GAIN, prior_slack: PRIOR_SLACK,
      euler_gain: EULER_GAIN, tie: TIE, lock: LOCK, stretch_tolerance: STRETCH_TOLERANCE, euler_orders: [...EULER_ORDERS], odd_orders: [...ODD_ORDERS] });
  });

  it('holds a rigid fit and stretched ones, and BVH channels in an odd order', () => {
    expect(golden.cases.filter((c) => c.stretched.length === 0).length).toBeGreaterThan(0);
    expect(golden.cases.filter((c) => c.stretched.length > 0).length).toBeGreaterThan(0);
    expect(golden.cases.some((c) => /CHANNELS \d (\w+position )*(Zrotation Yrotation Xrotation|Yrotation Xrotation Zrotation|Xrotation Zrotation Yrotation)/.test(c.bvh))).toBe(true);
  });

  for (const c of golden.cases) {
    describe(c.name, () => {
      const clip = clipOf(c);

      it('fits the same rest offsets and rotations', () => {
        const rest = restOffsets(clip);
        expect(maxDistance(rest.flat(), c.rest)).toBeLessThan(1e-9);
        const fit = fitClip(clip, rest);
        expect(fit.stretched).toEqual(c.stretched);
        expect(fit.maxError).toBeCloseTo(c.max_error, 8);
        expect(fit.meanError).toBeCloseTo(c.mean_error, 8);
        const q = continuousQuaternions(fit.local).flat(2);
        let m = 0;
        q.forEach((x, i) => { m = Math.max(m, Math.abs(x - c.quaternions[i])); });
        expect(m).toBeLessThan(1e-7);
      });

      it('writes the same BVH text (numbers to 1e-4)', () => {
        const { text, maxError } = toBvh(clip);
        expect(numberDiff(text, c.bvh)).toBeLessThan(1e-4);
        expect(maxError).toBeCloseTo(c.max_error, 8);
      });

      it("Python's GLB and the page's load in three's GLTFLoader with the joints within the fit error", async () => {
        const python = Buffer.from(c.glb, 'base64');
        const fromPython = await glbPositions(python.buffer.slice(python.byteOffset, python.byteOffset + python.byteLength), c.joint_names, c.frames, c.fps);
        const page = await toGlb(clip);
        const fromPage = await glbPositions(page.data, c.joint_names, c.frames, c.fps);
        for (const g of [fromPython, fromPage]) {
          expect(g.keys).toBe(c.frames);
          expect(g.skins).toBe(1);
          expect(maxDistance(g.pos, clip.joints)).toBeLessThan(c.max_error + 1e-4);
        }
        expect(maxDistance(fromPage.pos, fromPython.pos)).toBeLessThan(1e-5);
        expect(page.maxError).toBeCloseTo(c.max_error, 8);
      });
    });
  }
});
