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

/** The joints of the 4 contact features, in their order (l_ankle, l_foot, r_ankle, r_foot). */
export const FOOT_JOINTS = [7, 10, 8, 11] as const;
/** m: the highest a foot joint stands in contact, per FOOT_JOINTS (motion.py PLANT_HEIGHTS). */
export const PLANT_HEIGHTS = [0.15, 0.05, 0.15, 0.05] as const;

/**
 * Which foot joint stands on the floor in which frame (python/tricmotion/motion.py foot_contacts):
 * the model's contact feature says so (> 0.5) and the joint is no higher than PLANT_HEIGHTS; frame
 * by frame. features (frames, 263) denormalised; joints (frames, J, 3) -> (frames, 4) 0/1.
 */
export function footContacts(features: ArrayLike<number>, joints: ArrayLike<number>, frames: number, J: number): Uint8Array {
  const D = features.length / frames;
  if (!Number.isInteger(D) || joints.length !== frames * J * 3) throw new Error(`footContacts: ${features.length} feature values and ${joints.length} joint values for ${frames} frames`);
  const contactAt = featureBlocks(J).contact;
  const K = FOOT_JOINTS.length;
  const out = new Uint8Array(frames * K);
  for (let f = 0; f < frames; f++)
    FOOT_JOINTS.forEach((joint, k) => {
      out[f * K + k] = features[f * D + contactAt + k] > 0.5 && joints[(f * J + joint) * 3 + 1] <= PLANT_HEIGHTS[k] ? 1 : 0;
    });
  return out;
}

/**
 * A body standing on both feet does not glide (python/tricmotion/motion.py plant_feet;
 * tests/golden/motion.json ties the two): from frame f to f+1, where both feet have a joint in
 * contact in both frames, the whole body moves in X and Z by minus the mean slide of those joints;
 * steps on one foot keep the model's path. The correction adds up over the clip, frame 0 stays,
 * poses and bone lengths are unchanged. joints (frames, J, 3), contacts (frames, 4) -> (frames, J, 3).
 * FOOT_JOINTS' first two are the left foot's, the last two the right's.
 */
export function plantFeet(joints: ArrayLike<number>, contacts: ArrayLike<number>, frames: number, J: number,
  keep?: ArrayLike<boolean | number>, target?: ArrayLike<number>): Float32Array {
  const K = FOOT_JOINTS.length;
  if (joints.length !== frames * J * 3 || contacts.length !== frames * K) throw new Error(`plantFeet: ${joints.length} joint values and ${contacts.length} contacts for ${frames} frames`);
  // step[f] (f = 1..frames-1): the body's move from frame f-1 to f where both feet stand, else 0
  const step = new Float64Array(frames * 2);
  for (let f = 1; f < frames; f++) {
    let sx = 0;
    let sz = 0;
    let n = 0;
    const standing = (k: number) => Boolean(contacts[f * K + k] && contacts[(f - 1) * K + k]);
    const bothFeet = (standing(0) || standing(1)) && (standing(2) || standing(3));
    FOOT_JOINTS.forEach((joint, k) => {
      if (!bothFeet || !standing(k)) return;
      const a = ((f - 1) * J + joint) * 3;
      const b = (f * J + joint) * 3;
      sx += joints[b] - joints[a];
      sz += joints[b + 2] - joints[a + 2];
      n++;
    });
    if (n) {
      step[2 * f] = -sx / n;
      step[2 * f + 1] = -sz / n;
    }
  }
  const shift = keep ? editShift(step, frames, keep, target) : cumulative(step, frames);
  const out = new Float32Array(joints.length);
  for (let f = 0; f < frames; f++) {
    for (let j = 0; j < J; j++) {
      const o = (f * J + j) * 3;
      out[o] = joints[o] + shift[2 * f];
      out[o + 1] = joints[o + 1];
      out[o + 2] = joints[o + 2] + shift[2 * f + 1];
    }
  }
  return out;
}

function cumulative(step: Float64Array, frames: number): Float64Array {
  const shift = new Float64Array(frames * 2);
  for (let f = 1; f < frames; f++) for (let c = 0; c < 2; c++) shift[2 * f + c] = shift[2 * (f - 1) + c] + step[2 * f + c];
  return shift;
}

/** plantFeet's shift with an edit's kept frames (motion.py edit_shift): `target` (frames, 2) on them
 * (default 0); a run of other frames after a kept one adds up its steps and, when a kept frame follows,
 * gives back what it misses there evenly over its steps; a run at the start counts back from the kept
 * frame after it; one at the end adds up freely. step[f]: the move from frame f-1 to f. */
function editShift(step: Float64Array, frames: number, keep: ArrayLike<boolean | number>, target?: ArrayLike<number>): Float64Array {
  if (keep.length !== frames) throw new Error(`plantFeet: keep has ${keep.length} frames, the clip ${frames}`);
  if (target && target.length !== frames * 2) throw new Error(`plantFeet: target has ${target.length} values, the clip needs ${frames} x 2`);
  const tgt = (f: number, c: number) => (target ? target[2 * f + c] : 0);
  const shift = new Float64Array(frames * 2);
  for (let f = 0; f < frames; f++) if (keep[f]) for (let c = 0; c < 2; c++) shift[2 * f + c] = tgt(f, c);
  for (let a = 0; a < frames; a++) {
    if (keep[a] || (a > 0 && !keep[a - 1])) continue;
    let b = a;
    while (b < frames && !keep[b]) b++;                   // the run [a, b) of frames not kept
    for (let c = 0; c < 2; c++) {
      if (a === 0 && b < frames) {
        let sum = 0;                                      // counted back from the kept frame b
        for (let f = b - 1; f >= 0; f--) {
          sum += step[2 * (f + 1) + c];
          shift[2 * f + c] = tgt(b, c) - sum;
        }
        continue;
      }
      for (let f = a; f < b; f++) shift[2 * f + c] = (f > 0 ? shift[2 * (f - 1) + c] : 0) + (f > 0 ? step[2 * f + c] : 0);
      if (a > 0 && b < frames) {
        const missed = shift[2 * (b - 1) + c] + step[2 * b + c] - tgt(b, c);
        for (let f = a; f < b; f++) shift[2 * f + c] -= missed * ((f - a + 1) / (b - a + 1));
      }
    }
  }
  return shift;
}

/** (hip, knee, ankle, toe) of the left and the right leg (motion.py LEGS). */
export const LEGS = [[1, 4, 7, 10], [2, 5, 8, 11]] as const;
/** m: no swing between two stances peaks lower (motion.py SWING_CLEARANCE, the data's 10th percentile). */
export const SWING_CLEARANCE = 0.062;
/** m^2: HumanML3D's foot contact rule, a foot joint's squared step per frame (motion.py CONTACT_STEP2). */
export const CONTACT_STEP2 = 0.002;

/** [start, stop) of every run of true in flags. */
function runsOf(flags: ArrayLike<boolean>): [number, number][] {
  const out: [number, number][] = [];
  for (let t = 0; t < flags.length; t++) {
    if (!flags[t]) continue;
    const s = t;
    while (t < flags.length && flags[t]) t++;
    out.push([s, t]);
  }
  return out;
}

/**
 * A standing foot stays where it landed; a swinging foot clears the floor (python/tricmotion/motion.py
 * lock_feet, whose docstring has the rules; tests/golden/motion.json ties the two). Per leg: stance
 * where the toe's contact is set or the toe, no higher than PLANT_HEIGHTS, stepped less than
 * CONTACT_STEP2; the toe held at the stance's first position; in a swing its offset eases to zero by
 * the next landing, and a low swing between two stances rises to SWING_CLEARANCE x sin(pi phase); no
 * toe under the floor. Knee and ankle by two-bone IK from the hip, the knee toward where it was; bone
 * lengths, hips, body and arms stay. joints (frames, J, 3), contacts (frames, 4) -> (frames, J, 3).
 * keep (frames,), for an edit: frames whose joints stay exactly as given (already locked when they
 * were made); a stance running out of them holds the toe where the last kept frame has it, and a
 * swing that touches them is not lifted.
 */
export function lockFeet(joints: ArrayLike<number>, contacts: ArrayLike<number>, frames: number, J: number, keep?: ArrayLike<boolean | number>): Float32Array {
  const K = FOOT_JOINTS.length;
  if (joints.length !== frames * J * 3 || contacts.length !== frames * K) throw new Error(`lockFeet: ${joints.length} joint values and ${contacts.length} contacts for ${frames} frames`);
  if (keep && keep.length !== frames) throw new Error(`lockFeet: keep has ${keep.length} frames, not ${frames}`);
  const kept = (f: number) => Boolean(keep?.[f]);
  const out = Float32Array.from(joints);
  const ik = new Float64Array(6);
  const at = (f: number, j: number, c: number) => joints[(f * J + j) * 3 + c];
  for (let side = 0; side < 2; side++) {
    const [hip, knee, ankle, toe] = LEGS[side];
    const k = 2 * side + 1;
    const stance = new Array<boolean>(frames);
    for (let f = 0; f < frames; f++) {
      let step2 = Infinity;
      if (f > 0) step2 = (at(f, toe, 0) - at(f - 1, toe, 0)) ** 2 + (at(f, toe, 1) - at(f - 1, toe, 1)) ** 2 + (at(f, toe, 2) - at(f - 1, toe, 2)) ** 2;
      stance[f] = Boolean(contacts[f * K + k]) || (step2 < CONTACT_STEP2 && at(f, toe, 1) <= PLANT_HEIGHTS[k]);
    }
    const dx = new Float64Array(frames);
    const dz = new Float64Array(frames);
    const lift = new Float64Array(frames);
    const runs = runsOf(stance);
    for (const [s, e] of runs) {
      let anchor = s;
      for (let f = s; f < e; f++) if (kept(f)) anchor = f;
      for (let f = s; f < e; f++) {
        if (kept(f)) continue;
        dx[f] = at(anchor, toe, 0) - at(f, toe, 0);
        dz[f] = at(anchor, toe, 2) - at(f, toe, 2);
      }
    }
    runs.forEach(([, e], r) => {
      const stop = r + 1 < runs.length ? runs[r + 1][0] : frames;
      if (stop === e) return;
      let peak = -Infinity;
      let touchesKept = false;
      for (let f = e; f < stop; f++) {
        peak = Math.max(peak, at(f, toe, 1));
        touchesKept ||= kept(f);
      }
      for (let f = e; f < stop; f++) {
        const phase = (f - e + 1) / (stop - e + 1);
        const ease = 1 - phase * phase * (3 - 2 * phase);
        dx[f] = ease * dx[e - 1];
        dz[f] = ease * dz[e - 1];
        if (stop < frames && peak < SWING_CLEARANCE && !touchesKept) lift[f] = Math.max(0, SWING_CLEARANCE * Math.sin(Math.PI * phase) - at(f, toe, 1));
      }
    });
    for (let f = 0; f < frames; f++) {
      if (kept(f)) continue;                                  // the frame stays as given
      const o = f * J * 3;
      twoBoneIk(joints, o + 3 * hip, o + 3 * knee, o + 3 * ankle, dx[f], Math.max(lift[f], -at(f, toe, 1)), dz[f], ik);
      for (let c = 0; c < 3; c++) {
        out[o + 3 * knee + c] = ik[c];
        out[o + 3 * ankle + c] = ik[3 + c];
        out[o + 3 * toe + c] = ik[3 + c] + joints[o + 3 * toe + c] - joints[o + 3 * ankle + c];
      }
    }
  }
  return out;
}

/**
 * motion.py two_bone_ik for one frame: the hip, knee and ankle at offsets h, k, a of p; the ankle's
 * target is the ankle moved by (dx, dy, dz). Writes knee' (out[0..2]) and ankle' (out[3..5]), thigh
 * and shin kept, the knee bending toward where it was.
 */
function twoBoneIk(p: ArrayLike<number>, h: number, k: number, a: number, dx: number, dy: number, dz: number, out: Float64Array): void {
  const hx = p[h], hy = p[h + 1], hz = p[h + 2];
  const kx = p[k] - hx, ky = p[k + 1] - hy, kz = p[k + 2] - hz;                 // hip -> knee
  const sx = p[a] - p[k], sy = p[a + 1] - p[k + 1], sz = p[a + 2] - p[k + 2];  // knee -> ankle
  const l1 = Math.hypot(kx, ky, kz);
  const l2 = Math.hypot(sx, sy, sz);
  const vx = p[a] + dx - hx, vy = p[a + 1] + dy - hy, vz = p[a + 2] + dz - hz;
  const dRaw = Math.hypot(vx, vy, vz);
  const n = Math.max(dRaw, 1e-9);
  const ux = vx / n, uy = vy / n, uz = vz / n;
  const d = Math.min(Math.max(dRaw, Math.abs(l1 - l2) + 1e-6), l1 + l2 - 1e-6);
  const along = (l1 * l1 - l2 * l2 + d * d) / (2 * d);
  const radius = Math.sqrt(Math.max(l1 * l1 - along * along, 0));
  const ku = kx * ux + ky * uy + kz * uz;
  let px = kx - ku * ux, py = ky - ku * uy, pz = kz - ku * uz;
  const pn = Math.max(Math.hypot(px, py, pz), 1e-9);
  px /= pn; py /= pn; pz /= pn;
  out[0] = hx + along * ux + radius * px;
  out[1] = hy + along * uy + radius * py;
  out[2] = hz + along * uz + radius * pz;
  out[3] = hx + d * ux;
  out[4] = hy + d * uy;
  out[5] = hz + d * uz;
}

/**
 * The joints the page shows for the model's normalised 2D output (python/tricmotion/pipeline.py
 * joints_of): recovered from the features, on the skeleton's bones when offsets are given, and with
 * planted and locked feet (plantFeet, then lockFeet) unless plant is false. x2d (frames, J, 12) -> (frames, J, 3).
 * kept, for an edit of a clip the page showed: `joints` what was shown before (at least as many frames
 * as `frames` marks), `frames` (frames,) those whose legs the edit keeps (keptLegFrames). Their legs are
 * the ones shown before, moved with the root, and lockFeet leaves them (its keep), so an edit does
 * not move the feet of what it keeps, and the new frames' stances start from where those feet stand.
 */
export function shownJoints(
  x2d: ArrayLike<number>, frames: number, J: number, mean: ArrayLike<number>, std: ArrayLike<number>,
  skeleton: { parents: readonly number[]; offsets?: readonly (readonly number[])[] | null }, plant = true,
  kept?: { joints: ArrayLike<number>; frames: ArrayLike<boolean | number> },
): Float32Array {
  const features = denormalise(featuresFrom2d(x2d, frames, J), mean, std);
  const raw = featuresToJoints(features, frames, J);
  if (!raw.every(Number.isFinite)) throw new Error('the model produced non-finite joint positions');
  const joints = skeleton.offsets ? fitBones(raw, frames, skeleton.parents, skeleton.offsets) : raw;
  if (!plant) return joints;
  const contacts = footContacts(features, joints, frames, J);
  if (!kept) return lockFeet(plantFeet(joints, contacts, frames, J), contacts, frames, J);
  if (kept.frames.length !== frames) throw new Error(`shownJoints: ${kept.frames.length} kept flags for ${frames} frames`);
  // kept frames stand where they were shown (their root's X, Z), whatever planting does elsewhere
  const target = new Float64Array(frames * 2);
  for (let f = 0; f < frames; f++) {
    if (!kept.frames[f]) continue;
    const o = f * J * 3;
    if (o + J * 3 > kept.joints.length) throw new Error(`shownJoints: frame ${f} is kept but the joints shown before have ${kept.joints.length / (J * 3)} frames`);
    target[2 * f] = kept.joints[o] - joints[o];
    target[2 * f + 1] = kept.joints[o + 2] - joints[o + 2];
  }
  const planted = plantFeet(joints, contacts, frames, J, kept.frames, target);
  for (let f = 0; f < frames; f++) {
    if (!kept.frames[f]) continue;
    const o = f * J * 3;
    for (const leg of LEGS)
      for (const j of leg)
        for (let c = 0; c < 3; c++) planted[o + 3 * j + c] = kept.joints[o + 3 * j + c] - kept.joints[o + c] + planted[o + c];
  }
  return lockFeet(planted, contacts, frames, J, kept.frames);
}
