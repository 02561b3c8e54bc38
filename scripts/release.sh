#!/usr/bin/env bash
# Ship a checkpoint: everything that is made from the shipped model, in order (docs/training-state.md).
#
#     scripts/release.sh CHECKPOINT NAME      e.g. scripts/release.sh checkpoints/demo/release.pt release-step9000
#
# Sampling at the shipped default guidance, limits.json's guidance.default (the CLI's and, through
# meta.json, the page's; chosen by the action checks: docs/experiments/guidance.md, "The scale").
# 1. the test-split evaluation (docs/evals/NAME-dpm10), the fixed subset a fresh clone reproduces
#    (docs/evals/release-subset300, tests/python/test_committed_state.py; only for release.pt), the action checks
#    (docs/evals/checks-NAME); 2. the export to public/models; 3. what the page and the tests take
#    from the shipped model: the pipeline golden, the intro clip, the gallery. About 15 minutes on the
#    2-core machine. docs/model-card.md's tables are not rewritten: copy the figures from the reports.
set -euo pipefail
if [ $# -ne 2 ]; then sed -n 2,9p "$0"; exit 2; fi
ckpt=$1 name=$2
cd "$(dirname "$0")/.."
py=.venv/bin/python
tm=.venv/bin/tricmotion
export HF_HUB_OFFLINE=1
step() { echo; echo "== $*"; }
g=$($py -c 'from tricmotion.limits import LIMITS; print(LIMITS["guidance"]["default"])')
echo "shipped default guidance (limits.json): $g"

step "evaluation on the test split: docs/evals/$name-dpm10"
$tm eval --checkpoint "$ckpt" --sampler dpm --steps 10 --guidance "$g" --out "docs/evals/$name-dpm10"
if [ "$ckpt" = checkpoints/demo/release.pt ]; then   # the committed training state's own report
  step "the subset a fresh clone reproduces: docs/evals/release-subset300"
  $tm eval --checkpoint "$ckpt" --data cache/dataset --limit 300 --mm-captions 0 --repetitions 2 --seed 0 \
      --threads 2 --out docs/evals/release-subset300
fi
step "action checks: docs/evals/checks-$name"
$tm checks run --checkpoint "$ckpt" --guidance "$g" --out "docs/evals/checks-$name"
step "export: public/models"
$tm export --checkpoint "$ckpt" --guidance "$g" --out public/models
step "the shipped model's pipeline golden, intro clip and gallery"
$py -m tricmotion.goldens pipeline public/models tests/golden/pipeline-shipped.json
$py -m tricmotion.goldens intro
$py scripts/render_gallery.py
echo; echo "done: update docs/model-card.md's tables from docs/evals/$name-dpm10.md and docs/evals/checks-$name.md"
