/**
 * HumanML3D's motion representation on the web side (python/tricmotion/motion.py is the reference;
 * tests/golden/motion.json ties the two):
 *   263-dim features per frame: root angular velocity about Y (1), root XZ velocity (2), root height
 *   (1), root-relative positions of joints 1..J-1 (3 each), their 6D rotations (6 each), velocities of
 *   all J joints (3 each), 4 foot contacts;
 *   the MoGenTS 2D layout (frames, J, 12): joints 1..: [0:3] position, [3:9] 6D rotation; all joints
 *   [9:12] velocity; joint 0: [0:4] root values, [4:8] contacts, [8] unused (0);
 *   recover_from_ric: features -> joint positions.
 */

export const CHANNELS_2D = 12;

/** Offsets of the feature blocks for J joints (J = 22 gives 263). */
export function featureBlocks(J: number) {
  const ric = 4;
  const rot = ric + (J - 1) * 3;
  const vel = rot + (J - 1) * 6;
  const contact = vel + J * 3;
  return { root: 0, ric, rot, vel, contact, dim: contact + 4 };
}

/** For each of the J x 12 slots of the 2D layout, the feature index it holds (-1: unused). */
export function layoutSlots(J: number): Int32Array {
  const b = featureBlocks(J);
  const slot = new Int32Array(J * CHANNELS_2D).fill(-1);
  for (let j = 1; j < J; j++) {
    for (let k = 0; k < 3; k++) slot[j * 12 + k] = b.ric + (j - 1) * 3 + k;
    for (let k = 0; k < 6; k++) slot[j * 12 + 3 + k] = b.rot + (j - 1) * 6 + k;
  }
  for (let j = 0; j < J; j++) for (let k = 0; k < 3; k++) slot[j * 12 + 9 + k] = b.vel + j * 3 + k;
  for (let k = 0; k < 4; k++) {
    slot[k] = b.root + k;
    slot[4 + k] = b.contact + k;
  }
  return slot;
}

/** (frames, D) features -> (frames, J, 12). */
export function featuresTo2d(features: ArrayLike<number>, frames: number, J: number): Float64Array {
  const { dim } = featureBlocks(J);
  if (features.length !== frames * dim) throw new Error(`featuresTo2d: expected ${frames} x ${dim} values, got ${features.length}`);
  const slots = layoutSlots(J);
  const out = new Float64Array(frames * slots.length);
  for (let f = 0; f < frames; f++)
    for (let s = 0; s < slots.length; s++) if (slots[s] >= 0) out[f * slots.length + s] = features[f * dim + slots[s]];
  return out;
}

/** (frames, J, 12) -> (frames, D) features (the unused slot is ignored). */
export function featuresFrom2d(x: ArrayLike<number>, frames: number, J: number): Float64Array {
  const { dim } = featureBlocks(J);
  const slots = layoutSlots(J);
  if (x.length !== frames * slots.length) throw new Error(`featuresFrom2d: expected ${frames} x ${J} x 12 values, got ${x.length}`);
  const out = new Float64Array(frames * dim);
  for (let f = 0; f < frames; f++)
    for (let s = 0; s < slots.length; s++) if (slots[s] >= 0) out[f * dim + slots[s]] = x[f * slots.length + s];
  return out;
}

/** (x - mean) / std per feature, over (frames, D). */
export function normalise(features: ArrayLike<number>, mean: ArrayLike<number>, std: ArrayLike<number>): Float64Array {
  const D = mean.length;
  return Float64Array.from(features, (v, i) => (v - mean[i % D]) / std[i % D]);
}

/** x * std + mean per feature, over (frames, D). */
export function denormalise(x: ArrayLike<number>, mean: ArrayLike<number>, std: ArrayLike<number>): Float64Array {
  const D = mean.length;
  return Float64Array.from(x, (v, i) => v * std[i % D] + mean[i % D]);
}

/**
 * HumanML3D's recover_from_ric: (frames, D) features -> (frames, J, 3) joint positions (float64
 * inside). The root yaw integrates the angular velocity (frame 0: none), the root XZ integrates the
 * linear velocity turned back by the yaw of the frame it arrives at, the height is read directly.
 */
export function featuresToJoints(features: ArrayLike<number>, frames: number, J: number): Float32Array {
  const b = featureBlocks(J);
  if (features.length !== frames * b.dim) throw new Error(`featuresToJoints: expected ${frames} x ${b.dim} values, got ${features.length}`);
  const out = new Float32Array(frames * J * 3);
  let halfYaw = 0;
  let rootX = 0;
  let rootZ = 0;
  for (let f = 0; f < frames; f++) {
    const o = f * b.dim;
    if (f > 0) halfYaw += features[o - b.dim]; // the previous frame's angular velocity
    const c = Math.cos(2 * halfYaw);
    const s = Math.sin(2 * halfYaw);
    if (f > 0) {
      const dx = features[o - b.dim + 1];
      const dz = features[o - b.dim + 2];
      rootX += dx * c - dz * s;
      rootZ += dx * s + dz * c;
    }
    const p = f * J * 3;
    out[p] = rootX;
    out[p + 1] = features[o + 3];
    out[p + 2] = rootZ;
    for (let j = 1; j < J; j++) {
      const r = o + b.ric + (j - 1) * 3;
      const x = features[r];
      const z = features[r + 2];
      out[p + 3 * j] = x * c - z * s + rootX;
      out[p + 3 * j + 1] = features[r + 1];
      out[p + 3 * j + 2] = x * s + z * c + rootZ;
    }
  }
  return out;
}

/** The model's normalised 2D output (frames, J, 12) -> joint positions (frames, J, 3). */
export function recoverJoints(x2d: ArrayLike<number>, frames: number, J: number, mean: ArrayLike<number>, std: ArrayLike<number>): Float32Array {
  return featuresToJoints(denormalise(featuresFrom2d(x2d, frames, J), mean, std), frames, J);
}

/**
 * Joints on the skeleton's bones (python/tricmotion/motion.py fit_bones; tests/golden/motion.json
 * ties the two): each bone keeps its direction (parent to child) and takes the length of its rest
 * offset, from the root (which stays) outward; a zero-length bone takes its rest direction. The
 * model predicts root-relative positions whose bone lengths wander; after this every frame has the
 * skeleton's bones, so the BVH export reproduces what the page shows.
 * joints (frames, J, 3); parents (J,), parents before children; offsets (J, 3) rest offsets in metres.
 */
export function fitBones(joints: ArrayLike<number>, frames: number, parents: readonly number[], offsets: readonly (readonly number[])[]): Float32Array {
  const J = parents.length;
  if (joints.length !== frames * J * 3) throw new Error(`fitBones: expected ${frames} x ${J} x 3 values, got ${joints.length}`);
  if (offsets.length !== J) throw new Error(`fitBones: ${offsets.length} offsets for ${J} joints`);
  const out = new Float32Array(joints.length);
  const pos = new Float64Array(J * 3);
  for (let f = 0; f < frames; f++) {
    const o = f * J * 3;
    for (let k = 0; k < 3; k++) pos[k] = joints[o + k];
    for (let j = 1; j < J; j++) {
      const p = parents[j];
      const [ox, oy, oz] = offsets[j];
      const length = Math.hypot(ox, oy, oz);
      let dx = joints[o + 3 * j] - joints[o + 3 * p];
      let dy = joints[o + 3 * j + 1] - joints[o + 3 * p + 1];
      let dz = joints[o + 3 * j + 2] - joints[o + 3 * p + 2];
      let n = Math.hypot(dx, dy, dz);
      if (!(n > 1e-9)) [dx, dy, dz, n] = [ox, oy, oz, Math.max(length, 1e-12)];
      pos[3 * j] = pos[3 * p] + (dx / n) * length;
      pos[3 * j + 1] = pos[3 * p + 1] + (dy / n) * length;
      pos[3 * j + 2] = pos[3 * p + 2] + (dz / n) * length;
    }
    for (let k = 0; k < 3 * J; k++) out[o + k] = pos[k];
  }
  return out;
}
