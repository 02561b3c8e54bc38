/** The skeleton as spheres (joints) and cylinders (bones), posed from joint positions. */
import * as THREE from 'three';
import type { Skeleton } from '../core/clip';

const JOINT_RADIUS = 0.028;
const BONE_RADIUS = 0.018;
const SIDE_COLOURS = { left: 0x5b9cff, right: 0xff8a5b, centre: 0xd9dee8 };
const UP = new THREE.Vector3(0, 1, 0);

function sideOf(name: string): keyof typeof SIDE_COLOURS {
  if (name.startsWith('l_')) return 'left';
  if (name.startsWith('r_')) return 'right';
  return 'centre';
}

export class SkeletonView {
  readonly group = new THREE.Group();
  private readonly joints: THREE.Mesh[] = [];
  private readonly bones: { mesh: THREE.Mesh; child: number; parent: number }[] = [];
  private readonly baseColours: THREE.Color[];
  private readonly tmpA = new THREE.Vector3();
  private readonly tmpB = new THREE.Vector3();

  constructor(readonly skeleton: Skeleton) {
    const sphere = new THREE.SphereGeometry(JOINT_RADIUS, 20, 14);
    const cylinder = new THREE.CylinderGeometry(BONE_RADIUS, BONE_RADIUS, 1, 14, 1);
    this.baseColours = skeleton.jointNames.map((n) => new THREE.Color(SIDE_COLOURS[sideOf(n)]));
    skeleton.parents.forEach((parent, j) => {
      const joint = new THREE.Mesh(sphere, new THREE.MeshStandardMaterial({ color: this.baseColours[j], roughness: 0.45, metalness: 0.1 }));
      joint.castShadow = true;
      this.joints.push(joint);
      this.group.add(joint);
      if (parent >= 0) {
        const mat = new THREE.MeshStandardMaterial({ color: this.baseColours[j].clone().multiplyScalar(0.8), roughness: 0.6, metalness: 0.05 });
        const bone = new THREE.Mesh(cylinder, mat);
        bone.castShadow = true;
        this.bones.push({ mesh: bone, child: j, parent });
        this.group.add(bone);
      }
    });
  }

  /** Pose from a (frames, J, 3) array at one frame. */
  setPose(positions: Float32Array, frame: number): void {
    const J = this.joints.length;
    const o = frame * J * 3;
    for (let j = 0; j < J; j++) this.joints[j].position.set(positions[o + 3 * j], positions[o + 3 * j + 1], positions[o + 3 * j + 2]);
    for (const { mesh, child, parent } of this.bones) {
      const a = this.tmpA.copy(this.joints[parent].position);
      const b = this.tmpB.copy(this.joints[child].position);
      const length = a.distanceTo(b);
      mesh.position.copy(a).add(b).multiplyScalar(0.5);
      mesh.scale.set(1, Math.max(length, 1e-6), 1);
      if (length > 1e-9) mesh.quaternion.setFromUnitVectors(UP, b.sub(a).divideScalar(length));
    }
  }

  /**
   * Colour each joint (and the bone above it) by an RGB triple in [0, 1], as the page's CSS reads it
   * (sRGB: the legend shows the same colours), or reset to side colours with null.
   */
  setJointColours(rgb: Float32Array | null): void {
    const srgb = (o: number) => new THREE.Color().setRGB(rgb![o], rgb![o + 1], rgb![o + 2], THREE.SRGBColorSpace);
    this.joints.forEach((joint, j) => {
      const colour = rgb ? srgb(3 * j) : this.baseColours[j];
      (joint.material as THREE.MeshStandardMaterial).color.copy(colour);
    });
    for (const { mesh, child } of this.bones) {
      const colour = rgb ? srgb(3 * child) : this.baseColours[child];
      (mesh.material as THREE.MeshStandardMaterial).color.copy(colour).multiplyScalar(0.8);
    }
  }

  /** Enlarge one joint (the one picked in the S-Fus chart), or none with -1. */
  highlight(joint: number): void {
    this.joints.forEach((m, j) => m.scale.setScalar(j === joint ? 1.8 : 1));
  }

  dispose(): void {
    this.group.traverse((o) => {
      if (o instanceof THREE.Mesh) (o.material as THREE.Material).dispose();
    });
    (this.joints[0]?.geometry as THREE.BufferGeometry | undefined)?.dispose();
    (this.bones[0]?.mesh.geometry as THREE.BufferGeometry | undefined)?.dispose();
  }
}
