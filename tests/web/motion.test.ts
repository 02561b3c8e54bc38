import { describe, expect, it } from 'vitest';
import { CONTACT_STEP2, FOOT_JOINTS, LEGS, PLANT_HEIGHTS, SWING_CLEARANCE, featureBlocks, featuresFrom2d, featuresTo2d, featuresToJoints, denormalise, fitBones, footContacts, layoutSlots, lockFeet, normalise, plantFeet, recoverJoints, shownJoints } from '../../web/src/core/motion';
import { betweenMask, extended, keptLegFrames, partMask } from '../../web/src/core/edit';
import { readJson } from './fixtures';

const golden = readJson('golden/motion.json');
const NAMES = readJson('fixtures/web/meta.json').skeleton.joint_names as string[];
const J = 22;

function relErr(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]) / (1 + Math.abs(b[i])));
  return m;
}

describe('HumanML3D features on the web side against tests/golden/motion.json', () => {
  it('has 263 features for 22 joints and one unused 2D slot', () => {
    expect(golden.format).toBe('tricmotion-golden-motion/1');
    expect(featureBlocks(J).dim).toBe(263);
    const slots = Array.from(layoutSlots(J));
    expect(slots.filter((s) => s < 0)).toHaveLength(1);
    expect(slots[8]).toBe(-1);
    expect(new Set(slots.filter((s) => s >= 0)).size).toBe(263);
  });

  for (const c of golden.cases) {
    it(`${c.name}: features -> 2D layout exactly, and back`, () => {
      const x = featuresTo2d(c.features, c.frames, J);
      expect(relErr(x, c.layout2d)).toBe(0);
      expect(relErr(featuresFrom2d(x, c.frames, J), c.features)).toBe(0);
    });

    it(`${c.name}: features -> joints (recover_from_ric) to 1e-5 relative`, () => {
      const joints = featuresToJoints(c.features, c.frames, J);
      expect(relErr(joints, c.joints)).toBeLessThan(1e-5);
    });

    it(`${c.name}: joints -> the skeleton's bones (fit_bones) to 1e-6 relative, every bone at its length`, () => {
      const offsets = Array.from({ length: J }, (_, j) => golden.offsets.slice(3 * j, 3 * j + 3));
      const fitted = fitBones(c.joints, c.frames, golden.parents, offsets);
      expect(relErr(fitted, c.fitted)).toBeLessThan(1e-6);
      for (let f = 0; f < c.frames; f++)
        for (let j = 1; j < J; j++) {
          const p = golden.parents[j], o = f * J * 3;
          const len = Math.hypot(fitted[o + 3 * j] - fitted[o + 3 * p], fitted[o + 3 * j + 1] - fitted[o + 3 * p + 1], fitted[o + 3 * j + 2] - fitted[o + 3 * p + 2]);
          expect(Math.abs(len - Math.hypot(...offsets[j]))).toBeLessThan(1e-6);
        }
    });

    it(`${c.name}: planted feet (foot_contacts, plant_feet) to 1e-6 relative; standing feet stop sliding`, () => {
      const contacts = footContacts(c.features, c.fitted, c.frames, J);
      expect(Array.from(contacts)).toEqual(c.contacts);
      const planted = plantFeet(c.fitted, contacts, c.frames, J);
      expect(relErr(planted, c.planted)).toBeLessThan(1e-6);
      // one joint of each foot standing in two frames in a row: their mean slide is zero; one foot
      // alone standing: the body keeps the model's step (no correction)
      const K = FOOT_JOINTS.length;
      for (let f = 1; f < c.frames; f++) {
        const standing = FOOT_JOINTS.map((_, k) => Boolean(contacts[f * K + k] && contacts[(f - 1) * K + k]));
        const step = (a: ArrayLike<number>, k: number, axis: number) => a[(f * J + FOOT_JOINTS[k]) * 3 + axis] - a[((f - 1) * J + FOOT_JOINTS[k]) * 3 + axis];
        const on = standing.flatMap((s, k) => (s ? [k] : []));
        const bothFeet = (standing[0] || standing[1]) && (standing[2] || standing[3]);
        for (const axis of [0, 2]) {
          if (bothFeet) expect(Math.abs(on.reduce((sum, k) => sum + step(planted, k, axis), 0))).toBeLessThan(1e-5);
          else expect(Math.abs(step(planted, 0, axis) - step(c.fitted, 0, axis))).toBeLessThan(1e-5);
        }
      }
    });

    it(`${c.name}: locked feet (lock_feet) to 1e-5 relative; bone lengths and hips stay`, () => {
      const contacts = Uint8Array.from(c.contacts);
      const locked = lockFeet(Float32Array.from(c.planted), contacts, c.frames, J);
      expect(relErr(locked, c.locked)).toBeLessThan(1e-5);
      for (let f = 0; f < c.frames; f++)
        for (const [hip, knee, ankle, toe] of LEGS) {
          const o = f * J * 3;
          const len = (a: ArrayLike<number>, p: number, q: number) => Math.hypot(a[o + 3 * p] - a[o + 3 * q], a[o + 3 * p + 1] - a[o + 3 * q + 1], a[o + 3 * p + 2] - a[o + 3 * q + 2]);
          for (const [p, q] of [[hip, knee], [knee, ankle], [ankle, toe]]) expect(Math.abs(len(locked, p, q) - len(c.planted, p, q))).toBeLessThan(1e-5);
          expect(locked[o + 3 * hip + 1]).toBe(Math.fround(c.planted[o + 3 * hip + 1]));
        }
    });
  }

  it('locks a shuffling motion as Python does: low swings lifted, no toe under the floor', () => {
    const s = golden.shuffle;
    const locked = lockFeet(s.joints, s.contacts, s.frames, J);
    expect(relErr(locked, s.locked)).toBeLessThan(1e-5);
    let lifted = 0;
    for (let f = 0; f < s.frames; f++)
      for (const [, , , toe] of LEGS) {
        const y = locked[(f * J + toe) * 3 + 1];
        expect(y).toBeGreaterThanOrEqual(-1e-6);
        if (y > Math.max(s.joints[(f * J + toe) * 3 + 1], 0) + 1e-3) lifted++;
      }
    expect(lifted).toBeGreaterThan(0);
  });

  it('keeps the frames an edit keeps as Python does (lock_feet keep), and only those', () => {
    const s = golden.shuffle;
    const locked = lockFeet(s.joints, s.contacts, s.frames, J, s.keep);
    expect(relErr(locked, s.locked_keep)).toBeLessThan(1e-5);
    const per = J * 3;
    for (let f = 0; f < s.frames; f++) {
      const frame = Array.from(locked.subarray(f * per, (f + 1) * per));
      if (s.keep[f]) expect(frame).toEqual(Array.from(Float32Array.from(s.joints.slice(f * per, (f + 1) * per))));
    }
    expect(relErr(locked, s.locked)).toBeGreaterThan(1e-3);   // keep changes what it does not keep too
    expect(() => lockFeet(s.joints, s.contacts, s.frames, J, new Uint8Array(3))).toThrow(/keep has 3 frames/);
  });

  it('plants with an edit\'s kept frames as Python does: each kept frame moved by its target only, the runs between meet them', () => {
    const s = golden.shuffle;
    const sliding = golden.cases.find((c: { name: string }) => c.name === 'sliding');
    const planted = plantFeet(sliding.fitted, s.contacts, s.frames, J, s.keep, s.target);
    expect(relErr(planted, s.planted_keep)).toBeLessThan(1e-5);
    for (let f = 0; f < s.frames; f++) {
      if (!s.keep[f]) continue;
      for (let j = 0; j < J; j++) {
        const o = (f * J + j) * 3;
        expect(Math.abs(planted[o] - sliding.fitted[o] - s.target[2 * f])).toBeLessThan(1e-6);
        expect(Math.abs(planted[o + 2] - sliding.fitted[o + 2] - s.target[2 * f + 1])).toBeLessThan(1e-6);
      }
    }
    // without keep the same joints are planted as before (and differently)
    expect(relErr(plantFeet(sliding.fitted, s.contacts, s.frames, J), sliding.planted)).toBeLessThan(1e-6);
    expect(relErr(planted, sliding.planted)).toBeGreaterThan(1e-3);
  });

  const maxAbs = (a: ArrayLike<number>, b: ArrayLike<number>) => Array.from(a).reduce((m, v, i) => Math.max(m, Math.abs(v - b[i])), 0);

  describe('an edit on the page keeps the feet it showed (shownJoints kept)', () => {
    const c = golden.cases.find((k: { name: string }) => k.name === 'sliding');
    const skeleton = { parents: golden.parents as number[], offsets: Array.from({ length: J }, (_, j) => golden.offsets.slice(3 * j, 3 * j + 3)) };
    const x2d = featuresTo2d(normalise(c.features, golden.mean, golden.std), c.frames, J);
    const per = J * 3;
    const show = (x: Float64Array, frames: number, kept?: { joints: ArrayLike<number>; frames: ArrayLike<number> }) =>
      shownJoints(x, frames, J, golden.mean, golden.std, skeleton, true, kept);
    const frame = (a: ArrayLike<number>, f: number) => Array.from(a).slice(f * per, (f + 1) * per);
    const legMoved = (a: ArrayLike<number>, b: ArrayLike<number>, frames: Iterable<number>) => {
      let m = 0;
      for (const f of frames) for (const leg of LEGS) for (const j of leg) for (let k = 0; k < 3; k++) m = Math.max(m, Math.abs(a[f * per + 3 * j + k] - b[f * per + 3 * j + k]));
      return m;
    };

    it('extend: the first clip stays as shown (to 1 µm), its last swing included', () => {
      const old = 25;   // ends in a swing: without kept its legs move up to 6.5 cm once the clip goes on
      const before = show(x2d.subarray(0, old * J * 12), old);
      const { mask } = extended(x2d.subarray(0, old * J * 12), old, c.frames - old, J);   // the "generated" frames: the fixture's own
      const legs = keptLegFrames(mask, c.frames, J);
      expect(Array.from(legs)).toEqual(Array.from({ length: c.frames }, (_, f) => (f < old ? 1 : 0)));
      const after = show(x2d, c.frames, { joints: before, frames: legs });
      for (let f = 0; f < old; f++) expect(maxAbs(frame(after, f), frame(before, f))).toBeLessThan(1e-6);
      const range = Array.from({ length: old }, (_, f) => f);
      expect(legMoved(show(x2d, c.frames), before, range)).toBeGreaterThan(0.06);   // without kept they move (6.5 cm)
    });

    it('in-between: the kept frames stand where they were shown, whatever the new middle does; the middle is the new motion, travelling to meet them', () => {
      const before = show(x2d, c.frames);
      const between = keptLegFrames(betweenMask(c.frames, 20, 35, J), c.frames, J);
      expect(Array.from(between).filter((v) => !v)).toHaveLength(15);
      // the "regenerated" frames: the root's XZ velocity (features 1, 2) changed in 20-34, so the root
      // of every frame after them lands elsewhere (no re-anchoring here)
      const feats = Float64Array.from(c.features);
      for (let f = 20; f < 35; f++) { feats[f * 263 + 1] += 0.01; feats[f * 263 + 2] -= 0.02; }
      const x2dNew = featuresTo2d(normalise(feats, golden.mean, golden.std), c.frames, J);
      const plain = show(x2dNew, c.frames);
      const after = show(x2dNew, c.frames, { joints: before, frames: between });
      const rel = (a: ArrayLike<number>, f: number, j: number, k: number) => a[f * per + 3 * j + k] - a[f * per + k];
      let plainMoved = 0;
      for (let f = 0; f < c.frames; f++) {
        if (between[f]) {
          expect(maxAbs(frame(after, f), frame(before, f)), `kept frame ${f}`).toBeLessThan(1e-5);   // where and as it was shown
          for (let k = 0; k < 3; k++) plainMoved = Math.max(plainMoved, Math.abs(plain[f * per + k] - before[f * per + k]));
          continue;
        }
        for (let j = 0; j < J; j++) {
          if (LEGS.some((l) => (l as readonly number[]).includes(j))) continue;
          for (let k = 0; k < 3; k++) expect(Math.abs(rel(after, f, j, k) - rel(plain, f, j, k))).toBeLessThan(1e-5);   // the new motion's pose
        }
      }
      expect(plainMoved).toBeGreaterThan(0.05);   // planted without `kept`, the kept frames after the range would have moved
      const bone = (a: ArrayLike<number>, f: number, p: number, q: number) => Math.hypot(...[0, 1, 2].map((k) => a[f * per + 3 * p + k] - a[f * per + 3 * q + k]));
      for (let f = 20; f < 35; f++)
        for (const [hip, knee, ankle, toe] of LEGS)
          for (const [p, q] of [[hip, knee], [knee, ankle], [ankle, toe]]) expect(Math.abs(bone(after, f, p, q) - bone(plain, f, p, q))).toBeLessThan(1e-5);
    });

    it('body part: every frame keeps its legs when the part has none of them', () => {
      const before = show(x2d, c.frames);
      const arms = partMask(c.frames, 'left_arm', NAMES);
      expect(Array.from(keptLegFrames(arms, c.frames, J)).every((v) => v === 1)).toBe(true);
      expect(Array.from(keptLegFrames(partMask(c.frames, 'legs', NAMES), c.frames, J)).every((v) => v === 0)).toBe(true);
      expect(() => show(x2d, c.frames, { joints: before.subarray(0, 10 * per), frames: keptLegFrames(arms, c.frames, J) })).toThrow(/joints shown before have 10 frames/);
      expect(() => keptLegFrames(new Uint8Array(5), c.frames, J)).toThrow(/keptLegFrames/);
    });
  });

  it('locks with the same legs, clearance and contact rule as Python', () => {
    expect(LEGS.map((l) => Array.from(l))).toEqual(golden.legs);
    expect(SWING_CLEARANCE).toBe(golden.swing_clearance);
    expect(CONTACT_STEP2).toBe(golden.contact_step2);
  });

  it('plants the same foot joints at the same heights as Python', () => {
    expect(Array.from(FOOT_JOINTS)).toEqual(golden.foot_joints);
    expect(Array.from(PLANT_HEIGHTS)).toEqual(golden.plant_heights);
    expect(golden.cases.find((c: { name: string }) => c.name === 'sliding').contacts.some((v: number) => v)).toBe(true);
  });

  it('normalises and denormalises with Mean/Std, and recovers joints from the normalised 2D layout', () => {
    const c = golden.cases[0];
    const n = normalise(c.features, golden.mean, golden.std);
    expect(relErr(denormalise(n, golden.mean, golden.std), c.features)).toBeLessThan(1e-12);
    const x2d = featuresTo2d(n, c.frames, J);
    expect(relErr(recoverJoints(x2d, c.frames, J, golden.mean, golden.std), c.joints)).toBeLessThan(1e-5);
  });

  it('refuses wrong sizes', () => {
    expect(() => plantFeet(new Float32Array(2 * J * 3), new Uint8Array(4), 2, J)).toThrow(/plantFeet/);
    expect(() => lockFeet(new Float32Array(2 * J * 3), new Uint8Array(4), 2, J)).toThrow(/lockFeet/);
    expect(() => footContacts(new Float64Array(263), new Float32Array(2 * J * 3), 1, J)).toThrow(/footContacts/);
    expect(() => featuresToJoints(new Float64Array(262), 1, J)).toThrow(/expected 1 x 263/);
    expect(() => featuresFrom2d(new Float64Array(22 * 12 + 1), 1, J)).toThrow(/expected 1 x 22 x 12/);
  });
});
