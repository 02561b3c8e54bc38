/**
 * glTF binary (.glb) export of a joint-position clip with three's GLTFExporter: the content
 * python/tricmotion/glb_export.py writes (see there): one node (a three Bone) per joint at the fitted
 * skeleton's rest offsets (the root at its frame-0 position), a skin over them (added by a small
 * exporter plugin: GLTFExporter writes skins only for skinned meshes, and importers such as
 * Blender make an armature only of a skin's joints), one animation with the fitted rotations
 * (continuous quaternions) of every joint with children, the root's translation and a stretched fit's
 * offsets (./fit fitClip), keys at t / fps,
 * LINEAR; asset.extras carry the title, fps, frames and fit error.
 */
import { AnimationClip, Bone, BufferAttribute, Matrix4, QuaternionKeyframeTrack, Scene, VectorKeyframeTrack } from 'three';
import { GLTFExporter } from 'three/examples/jsm/exporters/GLTFExporter.js';
import { childrenOf, type Clip } from './clip';
import { continuousQuaternions, fitClip, position, restOffsets } from './fit';

export interface GlbResult {
  data: ArrayBuffer;
  maxError: number;
  meanError: number;
  /** whether the fit is stretched (translation keys on the children of the pelvis and spine3) */
  stretched: boolean;
}

/** The scene of bones (rest pose) and the animation clip the exporter writes. */
export function skeletonAnimation(clip: Clip): { scene: Scene; bones: Bone[]; animation: AnimationClip; maxError: number; meanError: number; stretched: boolean } {
  if (clip.frames < 1) throw new Error('glTF export: the clip has no frames');
  if (!clip.joints.every(Number.isFinite)) throw new Error('glTF export: the clip has non-finite joint positions');
  const { parents, jointNames } = clip.skeleton;
  const offsets = restOffsets(clip);
  const fit = fitClip(clip, offsets);
  const quats = continuousQuaternions(fit.local);
  const children = childrenOf(clip.skeleton);
  const bones = jointNames.map((name, j) => {
    const b = new Bone();
    b.name = name;
    b.position.fromArray(j === 0 ? position(clip, 0, 0) : offsets[j]);
    return b;
  });
  parents.forEach((p, j) => { if (p >= 0) bones[p].add(bones[j]); });
  const scene = new Scene();
  scene.add(bones[0]);

  const times = Array.from({ length: clip.frames }, (_, t) => t / clip.fps);
  const root: number[] = [];
  for (let t = 0; t < clip.frames; t++) root.push(...position(clip, t, 0));
  const tracks = [new VectorKeyframeTrack(`${jointNames[0]}.position`, times, root)];
  for (const j of fit.stretched) tracks.push(new VectorKeyframeTrack(`${jointNames[j]}.position`, times, fit.placed!.flatMap((frame) => frame[j])));
  children.forEach((kids, j) => {
    if (kids.length === 0) return;
    const values: number[] = [];
    for (const frame of quats) { const [w, x, y, z] = frame[j]; values.push(x, y, z, w); }
    tracks.push(new QuaternionKeyframeTrack(`${jointNames[j]}.quaternion`, times, values));
  });
  const animation = new AnimationClip(clip.title || 'motion', (clip.frames - 1) / clip.fps, tracks);
  return { scene, bones, animation, maxError: fit.maxError, meanError: fit.meanError, stretched: fit.stretched.length > 0 };
}

export async function toGlb(clip: Clip): Promise<GlbResult> {
  const { scene, bones, animation, maxError, meanError, stretched } = skeletonAnimation(clip);
  const exporter = new GLTFExporter();
  exporter.register((w) => {
    const writer = w as unknown as {
      json: { skins?: object[]; asset: { extras?: object } };
      nodeMap: Map<object, number>;
      processAccessor(attribute: BufferAttribute): number;
    };
    return { afterParse() {
      // a skin over the bones, inverse bind matrices of the rest pose (as processSkin writes them)
      scene.updateMatrixWorld(true);
      const inverse = new Float32Array(bones.length * 16);
      bones.forEach((b, i) => new Matrix4().copy(b.matrixWorld).invert().toArray(inverse, i * 16));
      const json = writer.json;
      const joints = bones.map((b) => writer.nodeMap.get(b));
      json.skins = [{ name: 'skeleton', joints, skeleton: joints[0], inverseBindMatrices: writer.processAccessor(new BufferAttribute(inverse, 16)) }];
      json.asset.extras = {
        title: clip.title, fps: clip.fps, frames: clip.frames,
        fit_error_m: { max: Number(maxError.toFixed(6)), mean: Number(meanError.toFixed(6)) },
      };
    } } as never;
  });
  const data = await exporter.parseAsync(scene, { binary: true, animations: [animation] });
  if (!(data instanceof ArrayBuffer)) throw new Error('glTF export: the exporter did not return binary data');
  return { data, maxError, meanError, stretched };
}
