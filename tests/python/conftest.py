"""Shared fixtures. `full_dataset`: the built dataset the committed model and evaluators were trained
on (`tricmotion data build` of ../shared/data), built once into cache/dataset when it is missing or
of another data version (about a minute on 2 cores). Its tests are marked fulldata."""
import contextlib
import json
import os
import shutil
from pathlib import Path

import pytest

from tricmotion import paths

CACHE = paths.cache_dir()   # read at import, before a test module points TRICMOTION_CACHE elsewhere


@contextlib.contextmanager
def private_cache(folder: Path):
    """TRICMOTION_CACHE pointed at `folder` for the block (a test's text features stay out of cache/)."""
    old = os.environ.get("TRICMOTION_CACHE")
    os.environ["TRICMOTION_CACHE"] = str(folder)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("TRICMOTION_CACHE", None)
        else:
            os.environ["TRICMOTION_CACHE"] = old


@pytest.fixture
def one_thread():
    """torch on one thread for the test (tiny models gain nothing from a 2nd on a busy 2-core machine)."""
    import torch
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def committed_data_version() -> str:
    import torch
    return torch.load(paths.RELEASE_CHECKPOINT, map_location="cpu", weights_only=True)["data_version"]


@pytest.fixture(scope="session")
def full_dataset() -> Path:
    from tricmotion.data.build import BuildConfig, build

    from tricmotion.data.version import same_data

    root = CACHE / "dataset"
    info = root / "build_info.json"
    want = committed_data_version()
    if info.is_file() and same_data(json.loads(info.read_text()).get("data_version"), want):
        return root
    data_dir = paths.shared_dir() / "data"
    if not data_dir.is_dir():
        pytest.fail(f"fulldata tests need the source archives in {data_dir} (deselect them: -m 'not fulldata')")
    report = build(BuildConfig(), data_dir, root, workers=2, sheet=False)
    assert same_data(report["data_version"], want), f"built {report['data_version']}, the committed state needs {want}"
    return root


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    """The stand-in model (tests/fixtures/web/standin-model) as an exported folder: its ONNX files and
    meta.json plus MiniLM's tokenizer (test_sample.py, test_edit.py)."""
    d = tmp_path_factory.mktemp("model")
    for f in ("meta.json", "denoiser.onnx", "text_encoder.onnx"):
        shutil.copy(paths.FIXTURES / "web" / "standin-model" / f, d / f)
    shutil.copy(paths.FIXTURES / "web" / "minilm-tokenizer" / "tokenizer.json", d / "tokenizer.json")
    return d
