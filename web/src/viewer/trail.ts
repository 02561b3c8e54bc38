/** The root trail: the pelvis path projected on the ground, bright up to the current frame. */
import * as THREE from 'three';

export class RootTrail {
  readonly group = new THREE.Group();
  private readonly past: THREE.Line;
  private readonly whole: THREE.Line;
  private readonly marker: THREE.Mesh;

  constructor(positions: Float32Array, frames: number, joints: number) {
    this.whole = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x3a4a66, transparent: true, opacity: 0.7 }));
    this.past = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x7fb2ff }));
    this.marker = new THREE.Mesh(new THREE.RingGeometry(0.05, 0.075, 32), new THREE.MeshBasicMaterial({ color: 0x7fb2ff, side: THREE.DoubleSide }));
    this.marker.rotation.x = -Math.PI / 2;
    this.group.add(this.whole, this.past, this.marker);
    this.setPath(positions, frames, joints);
  }

  /** A new path (the next denoising step's clip): new line geometry, the same objects and materials.
   * A material made and disposed per step would make three.js compile its shader program again each
   * time, which is most of the page's main thread on a software renderer (scripts/bench_browser.ts). */
  setPath(positions: Float32Array, frames: number, joints: number): void {
    const pts = new Float32Array(frames * 3);
    for (let t = 0; t < frames; t++) {
      pts[3 * t] = positions[t * joints * 3];
      pts[3 * t + 1] = 0.004;
      pts[3 * t + 2] = positions[t * joints * 3 + 2];
    }
    const attribute = new THREE.BufferAttribute(pts, 3);
    for (const line of [this.whole, this.past]) {
      line.geometry.dispose();
      line.geometry = new THREE.BufferGeometry().setAttribute('position', attribute);
    }
  }

  setFrame(frame: number): void {
    this.past.geometry.setDrawRange(0, frame + 1);
    const p = this.past.geometry.getAttribute('position');
    this.marker.position.set(p.getX(frame), 0.005, p.getZ(frame));
  }

  dispose(): void {
    this.whole.geometry.dispose();
    this.past.geometry.dispose();
    this.group.traverse((o) => {
      if (o instanceof THREE.Line || o instanceof THREE.Mesh) (o.material as THREE.Material).dispose();
    });
    this.marker.geometry.dispose();
  }
}
