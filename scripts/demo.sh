#!/usr/bin/env bash
# Starts the browser demo on the shipped model in public/models: builds the page (Vite) into dist/
# and serves it with `vite preview` (cross-origin isolated, so onnxruntime-web can use WASM threads).
#   PORT=8080 ./scripts/demo.sh      (default 4173; HOST=0.0.0.0 to serve beyond this machine)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f public/models/meta.json ]; then
  cat >&2 <<MSG
No model is shipped yet: public/models/meta.json does not exist.
The browser demo needs an exported model (tricmotion export --checkpoint CKPT --out public/models).
Until one is committed, 'make demo' has nothing to generate with. 'npm run dev' still opens the page
(viewer, exports and controls on the example clip public/intro.json, with a message that the model is missing).
MSG
  exit 1
fi
for f in denoiser.onnx text_encoder.onnx tokenizer.json tokenizer_config.json; do
  if [ ! -f "public/models/$f" ]; then
    echo "public/models/$f is missing: the model in public/models is incomplete (re-run tricmotion export)." >&2
    exit 1
  fi
done
npx vite build --config web/vite.config.ts --logLevel warn
echo "TriC-Motion Web: http://${HOST:-127.0.0.1}:${PORT:-4173}/  (Ctrl-C to stop)"
exec npx vite preview --config web/vite.config.ts --host "${HOST:-127.0.0.1}" --port "${PORT:-4173}" --strictPort
