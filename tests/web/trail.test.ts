import { describe, expect, it } from 'vitest';
import * as THREE from 'three';
import { RootTrail } from '../../web/src/viewer/trail';

/** positions (T, J, 3) with the root at (t, 0, 2t) */
const path = (frames: number, joints = 2) => {
  const p = new Float32Array(frames * joints * 3);
  for (let t = 0; t < frames; t++) { p[t * joints * 3] = t; p[t * joints * 3 + 2] = 2 * t; }
  return p;
};

describe('the root trail', () => {
  it('takes each step\'s new path with the same objects and materials (no shader program made again)', () => {
    const trail = new RootTrail(path(5), 5, 2);
    const materials = () => { const m: THREE.Material[] = []; trail.group.traverse((o) => { if (o instanceof THREE.Line || o instanceof THREE.Mesh) m.push(o.material as THREE.Material); }); return m; };
    const before = materials();
    const children = [...trail.group.children];
    trail.setPath(path(9), 9, 2);
    expect(materials()).toEqual(before);
    expect(materials().every((m, i) => m === before[i])).toBe(true);
    expect(trail.group.children).toEqual(children);
    trail.setFrame(8);
    const marker = trail.group.children[2];
    expect([marker.position.x, marker.position.z]).toEqual([8, 16]);
    const past = trail.group.children[1] as THREE.Line;
    expect(past.geometry.drawRange.count).toBe(9);
  });
});
