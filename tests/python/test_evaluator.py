"""Evaluator models, checkpoints, training and the evaluation engine, on a tiny dataset in
HumanML3D layout cut from the two fixture clips (a fake, deterministic text encoder stands in for MiniLM)."""
import json
import zlib

import numpy as np
import pytest
import torch

from tricmotion.data.dataset import load_split
from tricmotion.evaluator import protocol
from tricmotion.evaluator.embed import Evaluator
from tricmotion.evaluator.model import (TextMotionModel, info_nce, load_checkpoint, load_model,
                                        load_motion_encoder, save_checkpoint)
from tricmotion.evaluator.text_features import CaptionFeatures
from tricmotion.evaluator.train import bucketed_batches, config_path, load_config, train
from tricmotion.paths import FIXTURES

HML = FIXTURES / "humanml3d"
WORDS = ["walk", "run", "kick", "wave", "jump", "turn", "sit", "bow"]
STYLES = ["happy", "sad", "old", "tired", "proud"]


class FakeTextEncoder:
    """Each word a fixed random 384-d vector (seeded by its crc32): deterministic and fast."""
    calls = 0

    def encode(self, texts):
        FakeTextEncoder.calls += 1
        toks = [t.split() for t in texts]
        L = max(len(t) for t in toks)
        words, mask = np.zeros((len(texts), L, 384), np.float32), np.zeros((len(texts), L), bool)
        for b, t in enumerate(toks):
            for j, w in enumerate(t):
                words[b, j] = np.random.default_rng(zlib.crc32(w.encode())).normal(size=384)
                mask[b, j] = True
        return torch.from_numpy(words), torch.from_numpy(mask), torch.from_numpy(words.mean(1))


def make_dataset(root, n_groups=40, per_group=8, n_train_groups=12):
    """Clips are windows of the fixture clips; a group = one (source, start) region and its caption set.
    Test: n_groups x per_group clips; train and val: n_train_groups x 4."""
    for sub in ("new_joint_vecs", "texts"):
        (root / sub).mkdir(parents=True)
    sources = [np.load(HML / "new_joint_vecs" / f"{c}.npy").astype(np.float32) for c in ("000000", "012314")]
    labels, splits = {}, {"train": [], "val": [], "test": []}
    rng = np.random.default_rng(0)
    for split, groups, per in (("train", n_train_groups, 4), ("val", n_train_groups, 4), ("test", n_groups, per_group)):
        for g in range(groups):
            src = sources[g % 2]
            start = (g * 7) % (len(src) - 60)
            caption = f"a person does {WORDS[g % 8]} {STYLES[(g // 8) % 5]} {g}"
            for k in range(per):
                cid = f"{split}{g:03d}_{k}"
                s = start + int(rng.integers(0, 8))
                np.save(root / "new_joint_vecs" / f"{cid}.npy", src[s:s + 40 + int(rng.integers(0, 20))])
                (root / "texts" / f"{cid}.txt").write_text(f"{caption}#x#0.0#0.0\n{caption} again#x#0.0#0.0\n")
                labels[cid] = {"group": f"g{g}"}
                splits[split].append(cid)
    for split, ids in splits.items():
        (root / f"{split}.txt").write_text("\n".join(ids) + "\n")
    (root / "labels.json").write_text(json.dumps(labels))
    (root / "build_info.json").write_text(json.dumps({"data_version": "test-version-1"}))
    for name in ("Mean.npy", "Std.npy"):
        (root / name).write_bytes((HML / name).read_bytes())
    return root


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("hml"))


@pytest.fixture
def texts(tmp_path):
    return CaptionFeatures(tmp_path / "text_cache.npz", encoder=FakeTextEncoder())


TINY = {"embed_dim": 16, "temperature": 0.1, "text": {"dim": 32, "layers": 1, "heads": 2, "ff": 64, "dropout": 0.0}}
TINY_MOTION = {"transformer": {"kind": "transformer", "dim": 32, "layers": 1, "heads": 2, "ff": 64, "patch": 4,
                               "dropout": 0.0},
               "conv": {"kind": "conv", "dim": 32, "blocks": 2, "kernel": 3, "downsample": 2, "dropout": 0.0}}


def tiny_model(kind, seed=0):
    torch.manual_seed(seed)
    return TextMotionModel({**TINY, "motion": TINY_MOTION[kind]}).eval()


@pytest.mark.parametrize("kind", ["transformer", "conv"])
def test_motion_encoders_ignore_padding_and_give_unit_embeddings(kind):
    model = tiny_model(kind)
    x = torch.randn(3, 37, 263)
    short = model.encode_motion(x, torch.ones(3, 37, dtype=torch.bool))
    padded_x = torch.cat([x, 5 * torch.randn(3, 30, 263)], 1)     # garbage in the padding
    mask = torch.zeros(3, 67, dtype=torch.bool)
    mask[:, :37] = True
    padded = model.encode_motion(padded_x, mask)
    assert short.shape == (3, 16)
    torch.testing.assert_close(short.norm(dim=-1), torch.ones(3))
    torch.testing.assert_close(short, padded, atol=1e-5, rtol=1e-5)
    different = model.encode_motion(x.flip(1), torch.ones(3, 37, dtype=torch.bool))
    assert (different - short).abs().max() > 1e-3                 # the content matters


def test_encode_motion_rejects_bad_shapes():
    model = tiny_model("transformer")
    with pytest.raises(ValueError, match="263"):
        model.encode_motion(torch.zeros(2, 10, 262), torch.ones(2, 10, dtype=torch.bool))
    with pytest.raises(ValueError, match="valid frame"):
        model.encode_motion(torch.zeros(2, 10, 263), torch.zeros(2, 10, dtype=torch.bool))


def test_info_nce_masks_negatives_of_the_same_group():
    g = torch.Generator().manual_seed(0)
    t = torch.nn.functional.normalize(torch.randn(5, 8, generator=g), dim=-1)
    m = torch.nn.functional.normalize(torch.randn(5, 8, generator=g), dim=-1)
    groups = torch.tensor([0, 0, 1, 2, 1])
    logits = (t @ m.T / 0.1).numpy()
    same = (groups[:, None] == groups[None, :]).numpy() & ~np.eye(5, dtype=bool)

    def ce(lg, mask):
        lg = np.where(mask, -np.inf, lg)
        return np.mean([np.log(np.exp(lg[i]).sum()) - lg[i, i] for i in range(len(lg))])

    expected = 0.5 * (ce(logits, same) + ce(logits.T, same.T))
    assert info_nce(t, m, groups, 0.1).item() == pytest.approx(expected, rel=1e-5)
    assert info_nce(t, m, torch.arange(5), 0.1).item() > info_nce(t, m, groups, 0.1).item()
    # a second label column (caption ids): items 2 and 3 have one caption, so they are not negatives either
    both = torch.stack([groups, torch.tensor([0, 1, 2, 2, 3])], 1)
    same2 = same.copy()
    same2[2, 3] = same2[3, 2] = True
    expected2 = 0.5 * (ce(logits, same2) + ce(logits.T, same2.T))
    assert info_nce(t, m, both, 0.1).item() == pytest.approx(expected2, rel=1e-5)


def test_checkpoints_are_atomic_and_loaded_weights_only(tmp_path):
    model = tiny_model("transformer")
    path = tmp_path / "ck" / "best.pt"
    save_checkpoint(path, {"model": model.state_dict(), "config": {"name": "eval", "model": {**TINY,
                                                                   "motion": TINY_MOTION["transformer"]}}})
    assert [p.name for p in path.parent.iterdir()] == ["best.pt"]   # no temporary file left
    loaded = load_model(path)
    torch.testing.assert_close(loaded.state_dict(), model.state_dict())
    torch.save({"model": {}, "config": {}, "evil": object()}, tmp_path / "pickled.pt")
    with pytest.raises(Exception):
        load_checkpoint(tmp_path / "pickled.pt")                   # arbitrary objects are refused
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not an evaluator checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError, match="evaluator train"):
        load_checkpoint(tmp_path / "missing.pt")


def save_from_config(name, path):
    cfg = load_config(config_path(name))
    torch.manual_seed(cfg["seed"])
    save_checkpoint(path, {"model": TextMotionModel(cfg["model"]).state_dict(), "config": cfg})
    return cfg


def test_eval_and_percep_differ_and_percep_gives_a_frozen_differentiable_encoder(tmp_path):
    cfg_eval = save_from_config("eval", tmp_path / "eval.pt")
    cfg_percep = save_from_config("percep", tmp_path / "percep.pt")
    assert cfg_eval["seed"] != cfg_percep["seed"]
    assert cfg_eval["model"]["motion"]["kind"] != cfg_percep["model"]["motion"]["kind"]
    with pytest.raises(ValueError, match="scores the metrics"):
        load_motion_encoder(tmp_path / "eval.pt")
    encoder = load_motion_encoder(tmp_path / "percep.pt")
    scorer = load_model(tmp_path / "eval.pt").motion_encoder
    mats_a = [p for p in encoder.parameters() if p.ndim >= 2]       # (norm scales start at 1 in both)
    mats_b = [p for p in scorer.parameters() if p.ndim >= 2]
    assert not any(a.shape == b.shape and torch.equal(a, b) for a in mats_a for b in mats_b)
    assert all(not p.requires_grad for p in encoder.parameters())
    encoder.train()
    assert not encoder.training and not encoder.model.training      # stays in eval mode
    motion = torch.randn(2, 50, 263, requires_grad=True)
    mask = torch.ones(2, 50, dtype=torch.bool)
    out = encoder(motion, mask)
    assert out.shape == (2, cfg_percep["model"]["embed_dim"])
    torch.testing.assert_close(encoder(motion, mask), out)          # deterministic (no dropout)
    out[:, 0].sum().backward()
    assert motion.grad is not None and motion.grad.abs().sum() > 0


def test_caption_features_are_cached_on_disk(tmp_path):
    path = tmp_path / "cache.npz"
    FakeTextEncoder.calls = 0
    feats = CaptionFeatures(path, encoder=FakeTextEncoder())
    assert feats.ensure(["a person walks", "a person runs fast"]) == 2
    words, mask = feats.batch(["a person runs fast", "a person walks"])
    assert words.shape == (2, 4, 384) and mask.tolist() == [[True] * 4, [True] * 3 + [False]]
    again = CaptionFeatures(path, encoder=FakeTextEncoder())
    calls = FakeTextEncoder.calls
    assert again.ensure(["a person walks"]) == 0 and FakeTextEncoder.calls == calls   # read from disk
    np.testing.assert_array_equal(again.batch(["a person walks"])[0][0, :3], words[1, :3])
    with pytest.raises(ValueError, match="empty caption"):
        again.ensure(["  "])


def tiny_config(kind="transformer", epochs=4):
    return {"name": "percep" if kind == "conv" else "eval", "seed": 3, "model": {**TINY, "motion": TINY_MOTION[kind]},
            "train": {"batch_size": 8, "lr": 0.002, "weight_decay": 0.0, "warmup_steps": 0, "max_epochs": epochs,
                      "patience": 10, "grad_clip": 1.0, "max_frames": 196}}


def test_training_learns_checkpoints_and_resumes(dataset, texts, tmp_path):
    out = tmp_path / "run"
    logs = []
    report = train(tiny_config(epochs=4), dataset, out, texts, progress=False, log=logs.append, threads=1)
    assert {p.name for p in out.iterdir()} == {"best.pt", "last.pt", "test_retrieval.json"}
    history = load_checkpoint(out / "last.pt")["state"]["history"]
    assert history[-1]["loss"] < history[0]["loss"]
    written = json.loads((out / "test_retrieval.json").read_text())
    assert written["test"]["t2m"] == report["test"]["t2m"] and written["data_version"] == "test-version-1"
    # on train-like data it retrieves above chance (test groups are unseen: only check val here)
    assert report["val"]["t2m"]["R@1"] > report["val"]["chance"]["R@1"]
    assert any("test (" in line and "text->motion R@1" in line for line in logs)
    # resume: two more epochs continue from epoch 4
    report2 = train(tiny_config(epochs=6), dataset, out, texts, progress=False, log=logs.append, threads=1)
    assert any("resumed after epoch 4" in line for line in logs)
    assert report2["epochs_run"] == 6
    bad = tiny_config(epochs=6)
    bad["seed"] = 4
    with pytest.raises(ValueError, match="another config"):
        train(bad, dataset, out, texts, progress=False, log=logs.append, threads=1)


def test_evaluation_engine_end_to_end(dataset, texts, tmp_path):
    test = load_split(dataset, "test")
    ev = Evaluator(tiny_model("transformer"), texts)
    gen = protocol.resample(test, np.random.default_rng(5))
    T = max(len(m) for m in gen.motions)
    padded = np.zeros((len(gen.motions), T, 263), np.float32)
    for i, m in enumerate(gen.motions):
        padded[i, :len(m)] = m
    mm = [[gen.motions[i]] * 10 for i in range(4)]
    result = protocol.evaluate_motions(ev, padded, [len(m) for m in gen.motions], gen.captions, gen.groups, test,
                                       name="resampled", out=tmp_path / "table", repetitions=3, mm_motions=mm,
                                       progress=False)
    assert list(result["rows"]) == ["GT", "resampled"]
    gt = result["rows"]["GT"]
    assert len(gt["top1"]["values"]) == 3 and "multimodality" not in gt
    assert result["rows"]["resampled"]["multimodality"]["mean"] == 0.0   # identical generations
    md = (tmp_path / "table.md").read_text().splitlines()
    assert md[3].startswith("| GT | ") and md[4].startswith("| resampled | ") and md[3].endswith("| - |")
    assert json.loads((tmp_path / "table.json").read_text())["rows"]["GT"]["fid"]["values"] == gt["fid"]["values"]
    rows = protocol.evaluate_rows(ev, test, {"GT": protocol.gt_row(test),
                                             "mean pose": lambda r: protocol.with_mean_pose(protocol.resample(test, r))},
                                  repetitions=2, progress=False)["rows"]
    assert rows["mean pose"]["diversity"]["mean"] < 0.5 * rows["GT"]["diversity"]["mean"]   # only lengths vary
    assert rows["mean pose"]["fid"]["mean"] > 10 * rows["GT"]["fid"]["mean"]


def test_motion_set_rejects_bad_input():
    with pytest.raises(ValueError, match="as many"):
        protocol.MotionSet([np.zeros((4, 263))], ["a", "b"], ["g"])
    with pytest.raises(ValueError, match="non-finite"):
        protocol.MotionSet([np.full((4, 263), np.nan)], ["a"], ["g"])
    with pytest.raises(ValueError, match="lengths"):
        protocol.MotionSet.from_padded(np.zeros((2, 5, 263)), [3, 9], ["a", "b"], ["g", "h"])


def test_cli_registers_evaluator_train():
    import argparse

    from tricmotion.commands import evaluator as command
    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers())
    args = parser.parse_args(["evaluator", "train", "--name", "percep", "--threads", "1"])
    assert args.func is command.run and args.name == "percep" and args.threads == 1
    with pytest.raises(SystemExit):
        parser.parse_args(["evaluator", "train", "--name", "both"])


def test_bucketed_batches_cover_each_item_once_with_less_padding():
    r = np.random.default_rng(0)
    lengths = r.integers(20, 197, size=1000)
    batches = bucketed_batches(lengths, 64, r)
    assert batches.shape == (15, 64) and len(np.unique(batches)) == batches.size
    random_batches = r.permutation(1000)[:960].reshape(15, 64)
    assert lengths[batches].max(1).sum() < 0.8 * lengths[random_batches].max(1).sum()
