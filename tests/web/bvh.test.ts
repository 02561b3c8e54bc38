import { describe, expect, it } from 'vitest';
import { Quaternion, Vector3 } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { clipFromJson, type Clip } from '../../web/src/core/clip';
import { toBvh } from '../../web/src/core/bvh';
import { EULER_ORDERS } from '../../web/src/core/fit';
import { bestRotation, qrot, rotationBetween, toEulerZXY, type Quat, type Vec3 } from '../../web/src/core/quat';
import { FIXTURE } from './fixtures';

/** World positions of every named bone at every frame, from three's BVHLoader and its clip tracks. */
function loadPositions(text: string, names: string[]): Float32Array {
  const { skeleton, clip } = new BVHLoader().parse(text);
  const bones = names.map((n) => {
    const b = skeleton.bones.find((bone) => bone.name === n);
    if (!b) throw new Error(`BVH has no bone ${n}`);
    return b;
  });
  const track = (name: string, prop: string) => clip.tracks.find((t) => t.name === `${name}.${prop}`)!;
  const frames = track(names[0], 'position').times.length;
  const out = new Float32Array(frames * names.length * 3);
  const v = new Vector3();
  for (let t = 0; t < frames; t++) {
    for (const b of bones) {
      const p = track(b.name, 'position').values;
      const q = track(b.name, 'quaternion').values;
      b.position.set(p[3 * t], p[3 * t + 1], p[3 * t + 2]);
      b.quaternion.copy(new Quaternion(q[4 * t], q[4 * t + 1], q[4 * t + 2], q[4 * t + 3]));
    }
    skeleton.bones[0].updateMatrixWorld(true);
    bones.forEach((b, j) => { b.getWorldPosition(v); out.set([v.x, v.y, v.z], (t * names.length + j) * 3); });
  }
  return out;
}

function maxDiff(a: Float32Array, b: Float32Array): number {
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

describe('BVH export', () => {
  const clip: Clip = clipFromJson(FIXTURE);

  it("reproduces the fixture clip's joint positions through three's BVHLoader within 1e-4 m", () => {
    const { text, maxError } = toBvh(clip);
    expect(maxError).toBeLessThan(1e-5);
    const back = loadPositions(text, clip.skeleton.jointNames);
    expect(back.length).toBe(clip.joints.length);
    expect(maxDiff(back, clip.joints)).toBeLessThan(1e-4);
  });

  it('is a standard BVH: hierarchy, channel order, End Sites on the 5 leaves, frame count and time', () => {
    const { text } = toBvh(clip);
    const lines = text.split('\n');
    expect(lines[0]).toBe('HIERARCHY');
    expect(lines[1]).toBe('ROOT pelvis');
    // ZXY for every joint that stays away from that order's gimbal lock, else another of the six
    const orders = `(${EULER_ORDERS.map((o) => [...o].map((a) => `${a}rotation`).join(' ')).join('|')})`;
    expect(text).toMatch(new RegExp(`CHANNELS 6 Xposition Yposition Zposition ${orders}\n`));
    expect(text.match(new RegExp(`CHANNELS 3 ${orders}\n`, 'g'))).toHaveLength(21);
    expect(text.match(/CHANNELS 3 Zrotation Xrotation Yrotation/g)!.length).toBeGreaterThanOrEqual(15);
    expect(text.match(/End Site/g)).toHaveLength(5);
    expect(text.match(/^\s*JOINT /gm)).toHaveLength(21);
    expect(text).toContain('MOTION\nFrames: 116\nFrame Time: 0.050000\n');
    const motion = lines.slice(lines.indexOf('MOTION') + 3).filter((l) => l.trim() !== '');
    expect(motion).toHaveLength(116);
    for (const row of motion) expect(row.split(' ')).toHaveLength(6 + 3 * 21);
    // braces balance
    expect(text.match(/{/g)!.length).toBe(text.match(/}/g)!.length);
  });

  it('says how far positions move when bone lengths change (generated motions)', () => {
    const stretched = { ...clip, joints: clip.joints.slice() };
    const J = 22;
    // lengthen the left forearm (l_elbow -> l_wrist, joint 20) by 5 cm in the last frame
    const t = clip.frames - 1;
    const o = (t * J + 20) * 3;
    const e = (t * J + 18) * 3;
    const d: Vec3 = [0, 1, 2].map((k) => stretched.joints[o + k] - stretched.joints[e + k]) as Vec3;
    const n = Math.hypot(...d);
    for (let k = 0; k < 3; k++) stretched.joints[o + k] += (d[k] / n) * 0.05;
    const { maxError } = toBvh(stretched);
    expect(maxError).toBeGreaterThan(0.049);
    expect(maxError).toBeLessThan(0.051);
  });

  it("moves the hips against the pelvis where a rigid skeleton cannot: position channels at a zero OFFSET, read back exactly by three's BVHLoader", () => {
    const moved = { ...clip, joints: clip.joints.slice() };
    const J = 22;
    // the left hip (joint 1) 8 cm further from the pelvis over the second half: no rigid skeleton has that
    for (let t = Math.floor(clip.frames / 2); t < clip.frames; t++) {
      for (const j of [1, 4, 7, 10]) moved.joints[(t * J + j) * 3] += 0.08;   // l_hip and the leg below it
    }
    const { text, maxError } = toBvh(moved);
    expect(maxError).toBeLessThan(1e-5);
    expect(text).toMatch(/JOINT l_hip\n\t+\{\n\t+OFFSET 0.000000 0.000000 0.000000\n\t+CHANNELS 6 Xposition Yposition Zposition /);
    expect(text.match(/CHANNELS 6 /g)).toHaveLength(7);                     // the root and the six children of pelvis and spine3
    const back = loadPositions(text, clip.skeleton.jointNames);
    expect(maxDiff(back, moved.joints)).toBeLessThan(1e-4);
    // the rigid clip keeps the standard file
    expect(toBvh(clip).text.match(/CHANNELS 6 /g)).toHaveLength(1);
  });

  it('refuses non-finite positions', () => {
    const bad = { ...clip, joints: clip.joints.slice() };
    bad.joints[100] = NaN;
    expect(() => toBvh(bad)).toThrow(/non-finite/);
  });
});

describe('rotation helpers', () => {
  const rand = (() => { let s = 1; return () => ((s = (s * 16807) % 2147483647) / 2147483647) * 2 - 1; })();
  const randomQuat = (): Quat => { const q: Quat = [rand(), rand(), rand(), rand()]; const n = Math.hypot(...q); return q.map((x) => x / n) as Quat; };

  it('recovers a rotation from rotated vector sets (Horn) and maps directions (shortest arc)', () => {
    for (let i = 0; i < 50; i++) {
      const q = randomQuat();
      const from: Vec3[] = [[rand(), rand(), rand()], [rand(), rand(), rand()], [rand(), rand(), rand()]];
      const to = from.map((v) => qrot(q, v));
      const r = bestRotation(from, to);
      from.forEach((v, k) => qrot(r, v).forEach((x, c) => expect(x).toBeCloseTo(to[k][c], 9)));
      const s = rotationBetween(from[0], to[0]);
      const a = qrot(s, from[0]);
      a.forEach((x, c) => expect(x).toBeCloseTo(to[0][c], 9));
    }
    const back = rotationBetween([0, 1, 0], [0, -1, 0]);
    qrot(back, [0, 1, 0]).forEach((x, c) => expect(x).toBeCloseTo([0, -1, 0][c], 12));
  });

  it('decomposes into ZXY Euler angles that three.js composes back', () => {
    for (let i = 0; i < 50; i++) {
      const q = randomQuat();
      const e = toEulerZXY(q);
      const z = new Quaternion().setFromAxisAngle(new Vector3(0, 0, 1), e.z);
      const x = new Quaternion().setFromAxisAngle(new Vector3(1, 0, 0), e.x);
      const y = new Quaternion().setFromAxisAngle(new Vector3(0, 1, 0), e.y);
      const r = z.multiply(x).multiply(y);
      const dot = Math.abs(r.w * q[0] + r.x * q[1] + r.y * q[2] + r.z * q[3]);
      expect(dot).toBeCloseTo(1, 9);
    }
  });
});
