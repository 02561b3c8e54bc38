/**
 * onnxruntime sessions as the runtime-independent Model of core/generate. The same code runs in the
 * worker (onnxruntime-web) and in Vitest (onnxruntime-node): both share onnxruntime-common's API.
 */
import type * as OrtTypes from 'onnxruntime-web';
import type { DenoiserBatch, DenoiserOutput, Model } from '../core/generate';
import type { LoadedMeta } from '../core/meta';

/** The part of an onnxruntime module this adapter needs. */
export interface OrtLike {
  Tensor: typeof OrtTypes.Tensor;
}

export function sessionModel(ort: OrtLike, meta: LoadedMeta, textEncoder: OrtTypes.InferenceSession, denoiser: OrtTypes.InferenceSession): Model {
  const names = meta.meta.onnx;
  const C = meta.meta.text.dim;
  const J = meta.joints;
  const floats = async (t: OrtTypes.Tensor) => Float32Array.from((await t.getData()) as Float32Array);
  return {
    encodeText: async (ids) => {
      const L = ids.length;
      const inputs = names.text_encoder.inputs;
      const feeds: Record<string, OrtTypes.Tensor> = {
        [inputs.input_ids]: new ort.Tensor('int64', BigInt64Array.from(ids, BigInt), [1, L]),
        [inputs.attention_mask]: new ort.Tensor('int64', new BigInt64Array(L).fill(1n), [1, L]),
      };
      if (inputs.token_type_ids) feeds[inputs.token_type_ids] = new ort.Tensor('int64', new BigInt64Array(L), [1, L]);
      const out = await textEncoder.run(feeds);
      return floats(out[names.text_encoder.outputs.words]);
    },
    denoise: async (b: DenoiserBatch): Promise<DenoiserOutput> => {
      const n = names.denoiser.inputs;
      const feeds: Record<string, OrtTypes.Tensor> = {
        [n.x_t]: new ort.Tensor('float32', b.x_t, [b.B, b.T, J, 12]),
        [n.t]: new ort.Tensor('int64', BigInt64Array.from(b.t, BigInt), [b.B]),
        [n.words]: new ort.Tensor('float32', b.words, [b.B, b.L, C]),
        [n.word_mask]: new ort.Tensor('bool', b.word_mask, [b.B, b.L]),
        [n.sentence]: new ort.Tensor('float32', b.sentence, [b.B, C]),
        [n.frame_mask]: new ort.Tensor('bool', b.frame_mask, [b.B, b.T]),
      };
      // a guidance-distilled denoiser takes the scale (core/meta.ts); the page's batch carries it then
      if (n.guidance !== undefined) {
        if (b.guidance === undefined) throw new Error('this denoiser takes the guidance scale as an input; the batch has none');
        feeds[n.guidance] = new ort.Tensor('float32', Float32Array.from(b.guidance), [b.B]);
      }
      const out = await denoiser.run(feeds);
      const alpha = out[names.denoiser.outputs.alpha];
      return { x0: await floats(out[names.denoiser.outputs.x0]), alpha: await floats(alpha), alphaDims: [...alpha.dims] };
    },
  };
}
