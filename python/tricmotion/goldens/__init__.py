"""The golden and fixture files the tests compare against, each written by one module here:

    python -m tricmotion.goldens                 # lists them
    python -m tricmotion.goldens NAME [ARGS]     # rewrites one (ARGS: see its docstring)

Python and TypeScript share numbers only through these files, never through copied constants.
The tests regenerate what is cheap in memory and assert that it equals the committed file.
"""
GOLDENS = {
    "samplers": "tests/golden/{schedule,rng,samplers,inpainting}.json: the schedule, the RNG, every sampler step, inpainting",
    "motion": "tests/golden/motion.json: HumanML3D feature recovery (web/src/core/motion.ts)",
    "text": "tests/golden/text.json and the tokenizer fixture: token ids of the page's tokenizer",
    "pipeline": "tests/golden/pipeline-*.json: text -> motion end to end (stand-in or shipped model)",
    "retrieval": "tests/golden/retrieval.json and two bank fixtures: retrieval's choice, reference and step (web/src/core/retrieval.ts)",
    "edit": "tests/golden/edit.json: the edits' masks, windows and root re-anchoring (web/src/core/edit.ts)",
    "bvh": "tests/golden/bvh.json: the BVH and GLB exports (rotation fit, continuous Euler) for web/src/core",
    "bundle": "tests/golden/bundle-spec.json: the model bundle's names (web/src/core/meta.ts)",
    "meta": "tests/golden/meta-cases.json: edited meta.json files and read_meta's verdicts (web/src/core/meta.ts)",
    "clip": "tests/golden/clip-cases.json: clip JSON inputs and clip_schema's verdicts (web/src/core/clip-schema.ts)",
    "web": "tests/fixtures/web/{motion-000000,meta}.json: a real clip and a model-less meta.json",
    "standin_model": "tests/fixtures/web/standin-model: a tiny ONNX stand-in for the page's tests",
    "export_fixture": "tests/fixtures/export: a tiny exported denoiser and PyTorch's outputs (Node parity)",
    "intro": "public/intro.json: the motion the page shows first, made by the shipped model",
    "mocap": "tests/fixtures/mocap: small clips cut from the mocap archives in ../shared/data",
}
