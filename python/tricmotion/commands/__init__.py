"""The `tricmotion` commands: one module per verb, tricmotion/commands/<verb>.py, each defining
`register(subparsers)` that adds its parser with `set_defaults(func=...)`. The library packages
(data/, train/, evaluator/, export/, ...) define no command: tests/python/test_layers.py checks that
only the modules here have a `register`. tricmotion/cli.py runs them (one error path for all).

COMMANDS is the dispatch table: `tricmotion --help` lists it without importing any command, and only
the module of the command being run is imported (`tricmotion sample` on the ONNX model loads neither
torch nor onnx). A command that needs PyTorch imports it when it runs, not when it registers."""

# command -> (module that registers it, one-line help shown by `tricmotion --help`)
COMMANDS = {
    "data": ("tricmotion.commands.data", "build the training dataset"),
    "evaluator": ("tricmotion.commands.evaluator", "text-motion evaluators (TMR-style retrieval models)"),
    "train": ("tricmotion.commands.train", "train a TriC-Motion denoiser (1 process, or DDP under torchrun)"),
    "export": ("tricmotion.commands.export", "export a checkpoint to the web model folder (ONNX + meta.json)"),
    "sample": ("tricmotion.commands.sample", "text -> motion (.npy, .json or .bvh) on the shipped ONNX model or a checkpoint"),
    "edit": ("tricmotion.commands.edit", "edit a motion JSON: in-between, body part, extend (chains past 9.8 s)"),
    "eval": ("tricmotion.commands.eval", "sample a checkpoint on the test split and score it (T2M protocol)"),
    "checks": ("tricmotion.commands.checks", "per-label action checks: calibrate them on GT, run them on a model"),
}
