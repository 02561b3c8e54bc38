/** The three.js stage: renderer, camera, lights, ground with grid and shadow, orbit controls. */
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

/** Renderers that draw WebGL on the CPU (Chromium's SwiftShader, Mesa's llvmpipe/softpipe, Windows'
 * Basic Render Driver): a laptop without GPU drivers, a VM, headless Chromium. */
const SOFTWARE_GL = /swiftshader|llvmpipe|softpipe|software|basic render/i;

/** The WebGL renderer's name as the driver gives it ('' if none), from a throwaway context. */
export function glRendererName(): string {
  const gl = document.createElement('canvas').getContext('webgl2') ?? document.createElement('canvas').getContext('webgl');
  if (!gl) return '';
  // Firefox gives the real name as RENDERER (and warns on the extension); Chromium and Safari mask it
  let name = String(gl.getParameter(gl.RENDERER) ?? '');
  if (!name || /^webkit webgl$/i.test(name)) {
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    if (info) name = String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL) ?? '');
  }
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return name;
}

export const isSoftwareGl = (rendererName: string): boolean => SOFTWARE_GL.test(rendererName);

export class Stage {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(40, 1, 0.05, 100);
  readonly controls: OrbitControls;
  private readonly sun = new THREE.DirectionalLight(0xffffff, 2.2);
  /** drawn on the CPU: no shadows, no multisampling, one pixel per CSS pixel (a frame at 1400x900
   * took up to 450 ms with them, blocking the page and taking the cores the worker samples on;
   * docs/performance.md, "Software WebGL") */
  readonly software: boolean;

  constructor(readonly canvas: HTMLCanvasElement, rendererName = glRendererName()) {
    this.software = isSoftwareGl(rendererName);
    // preserveDrawingBuffer: the PNG export and the e2e pixel check read the canvas after a frame
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.software, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(window.devicePixelRatio, 2));
    this.renderer.shadowMap.enabled = !this.software;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;   // three r18x removed PCFSoftShadowMap (it fell back to this, with a console warning)
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;

    const bg = new THREE.Color(0x0d1016);
    this.scene.background = bg;
    this.scene.fog = new THREE.Fog(bg, 9, 22);

    this.scene.add(new THREE.HemisphereLight(0xbcd0ff, 0x1a1f2a, 1.1));
    this.sun.position.set(3, 6, 4);
    this.sun.castShadow = !this.software;
    this.sun.shadow.mapSize.set(2048, 2048);
    const c = this.sun.shadow.camera;
    c.left = -3; c.right = 3; c.top = 3; c.bottom = -3; c.near = 0.5; c.far = 20;
    this.sun.shadow.bias = -0.0005;
    this.scene.add(this.sun, this.sun.target);

    const ground = new THREE.Mesh(
      new THREE.PlaneGeometry(60, 60),
      new THREE.MeshStandardMaterial({ color: 0x161b24, roughness: 0.95, metalness: 0 }),
    );
    ground.rotation.x = -Math.PI / 2;
    ground.receiveShadow = true;
    this.scene.add(ground);

    const grid = new THREE.GridHelper(40, 80, 0x3a4558, 0x242b38);
    grid.position.y = 0.001;
    this.scene.add(grid);

    this.camera.position.set(1.9, 1.35, 2.7);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0.85, 0);
    this.controls.enableDamping = true;
    this.controls.maxPolarAngle = Math.PI * 0.495;
    this.controls.minDistance = 0.8;
    this.controls.maxDistance = 15;
    this.controls.update();
  }

  /** Keep the shadow camera over the subject. */
  setShadowCentre(x: number, z: number): void {
    this.sun.position.set(x + 3, 6, z + 4);
    this.sun.target.position.set(x, 0, z);
  }

  /** Move the orbit target (and the camera with it) by a horizontal offset. */
  pan(dx: number, dz: number): void {
    this.controls.target.x += dx;
    this.controls.target.z += dz;
    this.camera.position.x += dx;
    this.camera.position.z += dz;
  }

  resize(): void {
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    if (w === 0 || h === 0) return;
    const size = this.renderer.getSize(new THREE.Vector2());
    if (size.x === w && size.y === h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  render(): void {
    this.resize();
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }
}
