#!/usr/bin/env bash
# Starts the browser demo on the shipped model in public/models.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f public/models/meta.json ]; then
  cat >&2 <<MSG
No model is shipped yet: public/models/meta.json does not exist.
The browser demo needs an exported model (tricmotion export --checkpoint CKPT --out public/models).
Until one is committed, 'make demo' has nothing to show. See README.md, "Status".
MSG
  exit 1
fi
exec npx vite --config web/vite.config.ts
