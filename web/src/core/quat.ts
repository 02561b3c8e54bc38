/** Small quaternion and vector helpers. Quaternions are [w, x, y, z], unit length, rotating column vectors. */

export type Vec3 = [number, number, number];
export type Quat = [number, number, number, number];

export const IDENTITY: Quat = [1, 0, 0, 0];

export function qmul(a: Quat, b: Quat): Quat {
  return [
    a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
    a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
    a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
    a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
  ];
}

export function qinv(q: Quat): Quat {
  return [q[0], -q[1], -q[2], -q[3]];
}

export function qnormalize(q: Quat): Quat {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}

/** Rotate v by q: q v q^-1. */
export function qrot(q: Quat, v: Vec3): Vec3 {
  const [w, x, y, z] = q;
  // t = 2 (q.xyz x v); v' = v + w t + q.xyz x t
  const tx = 2 * (y * v[2] - z * v[1]);
  const ty = 2 * (z * v[0] - x * v[2]);
  const tz = 2 * (x * v[1] - y * v[0]);
  return [
    v[0] + w * tx + (y * tz - z * ty),
    v[1] + w * ty + (z * tx - x * tz),
    v[2] + w * tz + (x * ty - y * tx),
  ];
}

export function sub(a: Vec3, b: Vec3): Vec3 {
  return [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
}

export function add(a: Vec3, b: Vec3): Vec3 {
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
}

export function norm(a: Vec3): number {
  return Math.hypot(a[0], a[1], a[2]);
}

/** The shortest rotation taking direction a to direction b (neither need be unit length). */
export function rotationBetween(a: Vec3, b: Vec3): Quat {
  const na = norm(a);
  const nb = norm(b);
  if (na < 1e-12 || nb < 1e-12) return IDENTITY;
  const ua: Vec3 = [a[0] / na, a[1] / na, a[2] / na];
  const ub: Vec3 = [b[0] / nb, b[1] / nb, b[2] / nb];
  const dot = ua[0] * ub[0] + ua[1] * ub[1] + ua[2] * ub[2];
  if (dot < -1 + 1e-12) {
    // opposite: half a turn about any axis perpendicular to a
    const axis: Vec3 = Math.abs(ua[0]) < 0.9 ? [0, -ua[2], ua[1]] : [-ua[1], ua[0], 0];
    const n = norm(axis);
    return [0, axis[0] / n, axis[1] / n, axis[2] / n];
  }
  return qnormalize([1 + dot, ua[1] * ub[2] - ua[2] * ub[1], ua[2] * ub[0] - ua[0] * ub[2], ua[0] * ub[1] - ua[1] * ub[0]]);
}

/** Eigenvector of the largest eigenvalue of a symmetric 4x4 matrix (cyclic Jacobi). */
function topEigenvector4(m: number[][]): Quat {
  const a = m.map((r) => r.slice());
  const v = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
  for (let sweep = 0; sweep < 50; sweep++) {
    let off = 0;
    for (let p = 0; p < 4; p++) for (let q = p + 1; q < 4; q++) off += a[p][q] * a[p][q];
    if (off < 1e-30) break;
    for (let p = 0; p < 4; p++) {
      for (let q = p + 1; q < 4; q++) {
        if (Math.abs(a[p][q]) < 1e-300) continue;
        const theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
        const c = 1 / Math.sqrt(t * t + 1);
        const s = t * c;
        for (let k = 0; k < 4; k++) {
          const akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (let k = 0; k < 4; k++) {
          const apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (let k = 0; k < 4; k++) {
          const vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  let best = 0;
  for (let i = 1; i < 4; i++) if (a[i][i] > a[best][best]) best = i;
  return qnormalize([v[0][best], v[1][best], v[2][best], v[3][best]]);
}

/**
 * The rotation q that best maps each from[i] onto to[i] (least squares, Horn 1987's quaternion
 * method). Exact when the two sets differ by a rotation.
 */
export function bestRotation(from: Vec3[], to: Vec3[]): Quat {
  let sxx = 0, sxy = 0, sxz = 0, syx = 0, syy = 0, syz = 0, szx = 0, szy = 0, szz = 0;
  from.forEach((a, i) => {
    const b = to[i];
    sxx += a[0] * b[0]; sxy += a[0] * b[1]; sxz += a[0] * b[2];
    syx += a[1] * b[0]; syy += a[1] * b[1]; syz += a[1] * b[2];
    szx += a[2] * b[0]; szy += a[2] * b[1]; szz += a[2] * b[2];
  });
  const n = [
    [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
    [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
    [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
    [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
  ];
  return topEigenvector4(n);
}

/** Euler angles (radians) of q for R = Rz(z) Rx(x) Ry(y), the BVH channel order "Zrotation Xrotation Yrotation". */
export function toEulerZXY(q: Quat): { x: number; y: number; z: number } {
  const [w, x, y, z] = q;
  const m01 = 2 * (x * y - w * z);
  const m11 = 1 - 2 * (x * x + z * z);
  const m20 = 2 * (x * z - w * y);
  const m21 = 2 * (y * z + w * x);
  const m22 = 1 - 2 * (x * x + y * y);
  const m00 = 1 - 2 * (y * y + z * z);
  const m10 = 2 * (x * y + w * z);
  const ex = Math.asin(Math.max(-1, Math.min(1, m21)));
  if (Math.abs(m21) < 1 - 1e-9) return { x: ex, y: Math.atan2(-m20, m22), z: Math.atan2(-m01, m11) };
  return { x: ex, y: 0, z: Math.atan2(m10, m00) };
}
