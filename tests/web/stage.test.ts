/** Which WebGL renderers the stage treats as software (web/src/viewer/stage.ts: no shadows, no MSAA). */
import { describe, expect, it } from 'vitest';
import { isSoftwareGl } from '../../web/src/viewer/stage';

describe('software WebGL', () => {
  it('names the CPU renderers as software', () => {
    for (const name of ['ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero) (0x0000C0DE)), SwiftShader driver)',
      'llvmpipe (LLVM 15.0.6, 256 bits)', 'softpipe', 'Google SwiftShader', 'Microsoft Basic Render Driver'])
      expect(isSoftwareGl(name), name).toBe(true);
  });
  it('leaves GPUs alone', () => {
    for (const name of ['ANGLE (Intel, Intel(R) Iris(R) Xe Graphics (0x000046A6) Direct3D11 vs_5_0 ps_5_0, D3D11)',
      'ANGLE (Apple, ANGLE Metal Renderer: Apple M2, Unspecified Version)', 'Mesa Intel(R) UHD Graphics 620 (KBL GT2)',
      'NVIDIA GeForce RTX 3060/PCIe/SSE2', 'AMD Radeon Pro 5500M OpenGL Engine', ''])
      expect(isSoftwareGl(name), name).toBe(false);
  });
});
