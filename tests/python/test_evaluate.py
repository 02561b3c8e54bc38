"""`tricmotion eval`: batched guided sampling for the test split, and its bad-input errors."""
import numpy as np
import pytest

from tricmotion.cli import main
from tricmotion.goldens import export_fixture as helpers
from tricmotion.text import TextEncoder
from tricmotion.trained import load_trained, sample_captions


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval")
    data = helpers.write_dataset(tmp / "data")
    return helpers.untrained_checkpoint(tmp / "run", data), data


def test_sample_captions_gives_one_finite_motion_per_caption_at_its_length(checkpoint):
    ckpt, _ = checkpoint
    trained = load_trained(ckpt)
    text = TextEncoder()
    lengths = [20, 45]
    outs = sample_captions(trained, text, ["a person walks forward", "a person waves"], lengths, "dpm", 3, 4.0, 0)
    assert [o.shape for o in outs] == [(20, 263), (45, 263)]
    assert all(np.isfinite(o).all() for o in outs)
    again = sample_captions(trained, text, ["a person walks forward", "a person waves"], lengths, "dpm", 3, 4.0, 0)
    np.testing.assert_array_equal(outs[1], again[1])  # seeded: the same motion twice


def test_bad_inputs_exit_2_with_a_message(checkpoint, tmp_path, capsys):
    ckpt, data = checkpoint
    assert main(["eval", "--checkpoint", str(tmp_path / "none.pt"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["eval", "--checkpoint", str(ckpt), "--sampler", "euler", "--out", str(tmp_path / "o")]) == 2
    assert "--sampler must be one of" in capsys.readouterr().err
    missing_eval = ["--evaluator", str(tmp_path / "eval.pt")]
    assert main(["eval", "--checkpoint", str(ckpt), *missing_eval, "--out", str(tmp_path / "o")]) == 2
    assert "tricmotion evaluator train --name eval" in capsys.readouterr().err


def test_report_paths_keep_a_dot_in_the_name():
    from tricmotion.files import report_path

    assert report_path("runs/checks-ramp27-0-1-0.5", ".json").name == "checks-ramp27-0-1-0.5.json"
    assert report_path("runs/eval.md", ".json").name == "eval.json"
    assert report_path("runs/eval", ".md").name == "eval.md"
