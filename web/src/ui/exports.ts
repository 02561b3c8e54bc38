/** The export buttons: BVH, glTF binary (GLB), JSON of joint positions, PNG of the canvas, WebM video of one loop. */
import { toBvh } from '../core/bvh';
import { toGlb } from '../core/gltf';
import { clipToJson, type Clip } from '../core/clip';
import { fileStem, secondsTag } from '../core/filename';
import type { MotionViewer } from '../viewer/motion-viewer';
import type { Notices } from './notices';

function download(blob: Blob, name: string): void {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/** How far the file's skeleton lands from the motion: the rotation fit's error. */
function fitNote(maxError: number, meanError: number, stretched: boolean): string {
  const note = `on the skeleton the joints are within ${(maxError * 1000).toFixed(1)} mm of the motion, ${(meanError * 1000).toFixed(1)} mm on average`;
  return stretched ? `${note}; the motion moves the hips, spine and collars against the pelvis and chest, which no rigid skeleton shows, so those joints carry position keys` : note;
}

/** The stem of the clip's export files: the one the page gave it, else its title's first words and length. */
function stem(clip: Clip): string {
  return clip.fileName ?? fileStem(clip.title, [secondsTag(clip.frames, clip.fps)]);
}

export class Exports {
  private recording = false;

  constructor(private readonly viewer: MotionViewer, private readonly notices: Notices) {
    const on = (id: string, f: () => void | Promise<void>) =>
      document.getElementById(id)!.addEventListener('click', () => {
        Promise.resolve()
          .then(f)
          .catch((e: unknown) => notices.show('error', `Export failed: ${e instanceof Error ? e.message : String(e)}`, 'export'));
      });
    on('export-bvh', () => this.bvh());
    on('export-glb', () => this.glb());
    on('export-json', () => this.json());
    on('export-png', () => this.png());
    on('export-webm', () => this.webm());
  }

  private clip() {
    if (!this.viewer.clip) throw new Error('there is no motion to export yet');
    return this.viewer.clip;
  }

  bvh(): void {
    const clip = this.clip();
    const { text, maxError, meanError, stretched } = toBvh(clip);
    download(new Blob([text], { type: 'text/plain' }), `${stem(clip)}.bvh`);
    this.notices.show('info', `BVH saved (${fitNote(maxError, meanError, stretched)}). In Blender: File > Import > Motion Capture (.bvh), Forward -Z, Up Y, Scale FPS off, Update Scene FPS on.`, 'export');
  }

  async glb(): Promise<void> {
    const clip = this.clip();
    const { data, maxError, meanError, stretched } = await toGlb(clip);
    download(new Blob([data], { type: 'model/gltf-binary' }), `${stem(clip)}.glb`);
    this.notices.show('info', `GLB saved (${fitNote(maxError, meanError, stretched)}). In Blender: set the scene to ${clip.fps} fps, then File > Import > glTF 2.0.`, 'export');
  }

  json(): void {
    const clip = this.clip();
    download(new Blob([clipToJson(clip)], { type: 'application/json' }), `${stem(clip)}.json`);
  }

  async png(): Promise<void> {
    const clip = this.clip();
    this.viewer.stage.render();
    const blob = await new Promise<Blob | null>((resolve) => this.viewer.stage.canvas.toBlob(resolve, 'image/png'));
    if (!blob) throw new Error('the canvas could not be read');
    download(blob, `${stem(clip)}-frame${this.viewer.frame}.png`);
  }

  /** Record one pass of the clip from frame 0 at normal speed. */
  async webm(): Promise<void> {
    const clip = this.clip();
    if (this.recording) throw new Error('a recording is already running');
    if (typeof MediaRecorder === 'undefined') throw new Error('this browser has no MediaRecorder');
    const type = ['video/webm;codecs=vp9', 'video/webm;codecs=vp8', 'video/webm'].find((t) => MediaRecorder.isTypeSupported(t));
    if (!type) throw new Error('this browser cannot record WebM');
    const stream = this.viewer.stage.canvas.captureStream(clip.fps * 2);
    const recorder = new MediaRecorder(stream, { mimeType: type, videoBitsPerSecond: 6_000_000 });
    const chunks: Blob[] = [];
    recorder.ondataavailable = (e) => { if (e.data.size > 0) chunks.push(e.data); };
    const stopped = new Promise<void>((resolve) => { recorder.onstop = () => resolve(); });
    const saved = { ...this.viewer.playback };
    this.recording = true;
    this.notices.show('info', `Recording ${(clip.frames / clip.fps).toFixed(1)} s of video…`, 'export');
    try {
      this.viewer.playback = { ...saved, position: 0, playing: true, speed: 1, loop: false };
      recorder.start(250);
      await new Promise((r) => setTimeout(r, (clip.frames / clip.fps) * 1000 + 150));
      recorder.stop();
      await stopped;
    } finally {
      stream.getTracks().forEach((t) => t.stop());
      this.viewer.playback = { ...saved, playing: saved.playing };
      this.recording = false;
    }
    download(new Blob(chunks, { type: 'video/webm' }), `${stem(clip)}.webm`);
    this.notices.show('info', 'WebM saved.', 'export');
  }
}
