/** A clip on the stage: skeleton, root trail, playback clock and camera follow. */
import type { Clip } from '../core/clip';
import { followStep } from '../core/follow';
import { advance, displayFrame, newPlayback, type Playback } from '../core/playback';
import { SkeletonView } from './skeleton-view';
import { Stage } from './stage';
import { RootTrail } from './trail';

export class MotionViewer {
  readonly stage: Stage;
  clip: Clip | null = null;
  playback: Playback = newPlayback();
  follow = true;
  private skeleton: SkeletonView | null = null;
  private trail: RootTrail | null = null;
  private shown = -1;

  constructor(canvas: HTMLCanvasElement) {
    this.stage = new Stage(canvas);
  }

  /** Show a clip; `keepTime` keeps the playback position (live preview of each denoising step). */
  setClip(clip: Clip, keepTime = false): void {
    const sameSkeleton = this.skeleton && this.clip && this.clip.skeleton.parents.join() === clip.skeleton.parents.join();
    if (!sameSkeleton) {
      if (this.skeleton) { this.stage.scene.remove(this.skeleton.group); this.skeleton.dispose(); }
      this.skeleton = new SkeletonView(clip.skeleton);
      this.stage.scene.add(this.skeleton.group);
    }
    if (this.trail) this.trail.setPath(clip.joints, clip.frames, clip.skeleton.parents.length);
    else {
      this.trail = new RootTrail(clip.joints, clip.frames, clip.skeleton.parents.length);
      this.stage.scene.add(this.trail.group);
    }
    this.clip = clip;
    if (!keepTime) {
      this.playback = { ...this.playback, position: 0 };
      const [x, z] = this.rootXZ(0);
      this.stage.pan(x - this.stage.controls.target.x, z - this.stage.controls.target.z);
    } else if (this.playback.position >= clip.frames) {
      this.playback = { ...this.playback, position: 0 };
    }
    this.shown = -1;
    this.showFrame(this.frame);
  }

  get frame(): number {
    return this.clip ? displayFrame(this.playback, this.clip.frames) : 0;
  }

  seek(frame: number): void {
    if (!this.clip) return;
    this.playback = { ...this.playback, position: Math.max(0, Math.min(this.clip.frames - 1, frame)) };
  }

  setJointColours(rgb: Float32Array | null): void {
    this.skeleton?.setJointColours(rgb);
  }

  highlightJoint(joint: number): void {
    this.skeleton?.highlight(joint);
  }

  /** One animation-frame tick of dt seconds: advance, pose, follow, render. */
  tick(dt: number): void {
    if (this.clip) {
      this.playback = advance(this.playback, dt, this.clip.fps, this.clip.frames);
      this.showFrame(this.frame);
      const [x, z] = this.rootXZ(this.frame);
      if (this.follow) {
        const { target } = this.stage.controls;
        this.stage.pan(...followStep([target.x, target.z], [x, z], dt));
      }
      this.stage.setShadowCentre(x, z);
    }
    this.stage.render();
  }

  private showFrame(frame: number): void {
    if (!this.clip || !this.skeleton || !this.trail || frame === this.shown) return;
    this.skeleton.setPose(this.clip.joints, frame);
    this.trail.setFrame(frame);
    this.shown = frame;
  }

  private rootXZ(frame: number): [number, number] {
    if (!this.clip) return [0, 0];
    const o = frame * this.clip.skeleton.parents.length * 3;
    return [this.clip.joints[o], this.clip.joints[o + 2]];
  }
}
