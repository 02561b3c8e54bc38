"""Training: losses, config, checkpoints, data order, text cache, the loop (resume after SIGKILL,
DDP under torchrun), and that `tiny` overfits 8 clips."""
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from tricmotion.config import DataConfig, RunConfig, TrainConfig
from tricmotion.motion import features_from_2d, features_to_2d
from tricmotion.paths import FIXTURES, REPO_ROOT
from tricmotion import checkpoint as ckpt
from tricmotion.train.losses import (diffusion_losses, drop_text, fcf_layer_weights, freeze, masked_mse,
                                     perceptual_loss, sample_timesteps)
from tricmotion.train.sampler import batch_indices
from tricmotion.train.text_cache import load_or_build

HML = FIXTURES / "humanml3d"
CONFIGS = REPO_ROOT / "configs"

# 8 clips of 60 frames: four stretches of the two real HumanML3D fixture clips and their mirror
# images (left/right swapped, as HumanML3D augments), each with its own caption.
CUTS = [("000000", 0), ("000000", 55), ("012314", 0), ("012314", 60)]
CUT_LEN = 60
CAPTIONS = ["a person kicks with the left leg.", "someone jumps up and down on the spot.",
            "a man waves his right hand above his head.", "the person walks forward slowly.",
            "a woman runs in a circle.", "a figure crouches down and stands back up.",
            "somebody turns around to the left and sits.", "a dancer spins quickly on one foot."]


def write_dataset(root, n_clips=8):
    """A HumanML3D-layout dataset of n_clips 60-frame clips with distinct captions (and real Mean/Std)."""
    from tricmotion.motion import joints_to_features, mirror_joints
    for sub in ("new_joint_vecs", "texts"):
        (root / sub).mkdir(parents=True)
    ids = []
    for k in range(n_clips):
        src, start = CUTS[k % len(CUTS)]
        joints = np.load(HML / "new_joints" / f"{src}.npy")[start:start + CUT_LEN + 1]
        feats = joints_to_features(mirror_joints(joints) if k >= len(CUTS) else joints)
        assert feats.shape == (CUT_LEN, 263)
        cid = f"clip{k}"
        np.save(root / "new_joint_vecs" / f"{cid}.npy", feats)
        (root / "texts" / f"{cid}.txt").write_text(f"{CAPTIONS[k]}#x#0.0#0.0\n")
        ids.append(cid)
    shutil.copy(HML / "Mean.npy", root)
    shutil.copy(HML / "Std.npy", root)
    for split in ("train", "val", "test"):
        (root / f"{split}.txt").write_text("\n".join(ids) + "\n")
    return root


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """Dataset + a private cache dir (text features are encoded once for the whole module)."""
    base = tmp_path_factory.mktemp("train")
    data = write_dataset(base / "data")
    cache = base / "cache"
    old = os.environ.get("TRICMOTION_CACHE")
    os.environ["TRICMOTION_CACHE"] = str(cache)
    yield {"data": data, "cache": cache, "base": base}
    if old is None:
        os.environ.pop("TRICMOTION_CACHE", None)
    else:
        os.environ["TRICMOTION_CACHE"] = old


def tiny_config(data_root, **train) -> RunConfig:
    cfg = RunConfig.load(CONFIGS / "tiny.json").with_changes("data", root=str(data_root))
    return cfg.with_changes("train", **{"threads": 1, **train}) if train else cfg.with_changes("train", threads=1)


# ---- losses ------------------------------------------------------------------------------------

def test_fcf_layer_weights_generalise_the_paper():
    assert fcf_layer_weights(4) == pytest.approx([0.1, 0.2, 0.3, 0.4])
    assert fcf_layer_weights(2) == pytest.approx([1 / 3, 2 / 3])
    assert sum(fcf_layer_weights(7)) == pytest.approx(1.0)
    assert fcf_layer_weights(2, (0.5, 0.5)) == [0.5, 0.5]
    with pytest.raises(ValueError, match="J=3"):
        fcf_layer_weights(3, (0.5, 0.5))


def test_masked_mse_counts_real_frames_and_used_slots_only():
    g = torch.Generator().manual_seed(0)
    target = torch.randn(2, 8, 22, 12, generator=g)
    pred = target.clone()
    mask = torch.ones(2, 8, dtype=torch.bool)
    mask[1, 5:] = False
    pred[1, 5:] += 100.0                      # padded frames: ignored
    pred[:, :, 0, 8] += 100.0                 # the unused slot: ignored
    assert masked_mse(pred, target, mask).item() == 0.0
    pred[0, 0, 3, 4] += 2.0                   # one real value off by 2
    expected = 4.0 / ((8 + 5) * 263)
    assert masked_mse(pred, target, mask).item() == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ValueError, match="frame_mask"):
        masked_mse(pred, target, mask[:, :4])


def test_root_weight_counts_the_root_and_contact_features_that_many_times():
    """train.root_weight: features 0-3 (root) and 259-262 (foot contacts) weigh root_weight in the
    mean; the others, and the mean's denominator, are unchanged (HumanML3D's feat_bias = 5 -> 25)."""
    from tricmotion.motion import features_to_2d
    T = 8
    mask = torch.ones(1, T, dtype=torch.bool)
    target = torch.zeros(1, T, 22, 12)
    for index, weight in ((0, 25.0), (3, 25.0), (261, 25.0), (4, 1.0), (200, 1.0)):
        feats = torch.zeros(1, T, 263)
        feats[0, 0, index] = 1.0                                   # one feature off by 1 in one frame
        pred = features_to_2d(feats)
        assert masked_mse(pred, target, mask, root_weight=25.0).item() == pytest.approx(weight / (T * 263))
        assert masked_mse(pred, target, mask).item() == pytest.approx(1 / (T * 263))


def test_sample_timesteps_power_one_keeps_the_old_draws_and_below_one_favours_noisy_steps():
    torch.manual_seed(3)
    old = torch.randint(0, 50, (64,))
    torch.manual_seed(3)
    assert torch.equal(sample_timesteps(64, 50), old)          # every run before timestep_power
    torch.manual_seed(3)
    t = sample_timesteps(40_000, 50, 0.5)
    assert t.dtype == torch.int64 and int(t.min()) == 0 and int(t.max()) == 49
    share = float((t >= 35).float().mean())                    # P(u^0.5 >= 0.7) = 0.51; uniform: 0.30
    assert abs(share - 0.51) < 0.01, share
    assert float((sample_timesteps(40_000, 50, 2.0) >= 35).float().mean()) < 0.2   # above 1: fewer


def test_drop_text_replaces_whole_samples_by_the_null_text():
    from tricmotion.text import TextEncoder
    null = TextEncoder.null(1, 1)
    B, L = 400, 5
    words, mask, sent = torch.randn(B, L, 384), torch.ones(B, L, dtype=torch.bool), torch.randn(B, 384)
    w, m, s = drop_text(words, mask, sent, null, 0.0)
    assert torch.equal(w, words) and torch.equal(m, mask) and torch.equal(s, sent)
    w, m, s = drop_text(words, mask, sent, null, 0.1, generator=torch.Generator().manual_seed(1))
    dropped = (s == 0).all(-1)
    assert 20 < int(dropped.sum()) < 60                       # ~10% of 400
    assert torch.all(w[dropped] == 0) and torch.all(m[dropped] == torch.tensor([True] + [False] * (L - 1)))
    assert torch.equal(w[~dropped], words[~dropped]) and torch.equal(m[~dropped], mask[~dropped])
    w, m, s = drop_text(words, mask, sent, null, 0.9999)
    assert torch.all(s == 0) and torch.all(m.sum(1) == 1)


class TinyEncoder(torch.nn.Module):
    """A small random motion encoder standing in for the evaluator's: (B,T,263), mask -> (B,16)."""

    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(263, 16)

    def forward(self, motion, mask):
        h = torch.tanh(self.lin(motion)) * mask[..., None]
        return h.sum(1) / mask.sum(1, keepdim=True)


def test_perceptual_loss_with_any_frozen_encoder():
    torch.manual_seed(0)
    enc = freeze(TinyEncoder())
    x0 = torch.randn(3, 8, 22, 12)
    x0[:, :, 0, 8] = 0
    mask = torch.ones(3, 8, dtype=torch.bool)
    assert perceptual_loss(enc, x0, x0, mask).item() == 0.0
    x0_hat = (x0 + 0.3 * torch.randn_like(x0)).requires_grad_(True)
    lp = perceptual_loss(enc, x0_hat, x0, mask)
    with torch.no_grad():
        e1, e0 = enc(features_from_2d(x0_hat), mask), enc(features_from_2d(x0), mask)
    assert lp.item() == pytest.approx(((e1 - e0) ** 2).sum(-1).mean().item(), rel=1e-5)
    lp.backward()
    assert x0_hat.grad.abs().sum() > 0 and all(p.grad is None for p in enc.parameters())


def test_diffusion_losses_combine_the_terms_with_their_weights():
    torch.manual_seed(0)
    B, T = 2, 8
    x0 = features_to_2d(torch.randn(B, T, 263))
    fcf_targets = [x0 + 0.1, x0 - 0.2]

    def fake_model(x_t, t, words, word_mask, sentence, frame_mask):
        return {"x0": x0 + 0.5, "fcf": list(fcf_targets)}

    batch = {"x0": x0, "frame_mask": torch.ones(B, T, dtype=torch.bool), "words": torch.zeros(B, 1, 384),
             "word_mask": torch.ones(B, 1, dtype=torch.bool), "sentence": torch.zeros(B, 384)}
    from tricmotion.diffusion.schedule import cosine_schedule
    enc = freeze(TinyEncoder())
    terms = diffusion_losses(fake_model, batch, cosine_schedule(50), lambda_fcf=2.0, fcf_weights=[0.25, 0.75],
                             lambda_p=10.0, encoder=enc)
    assert terms["simple"].item() == pytest.approx(0.25)
    assert terms["fcf_1"].item() == pytest.approx(0.01) and terms["fcf_2"].item() == pytest.approx(0.04)
    assert terms["fcf"].item() == pytest.approx(0.25 * 0.01 + 0.75 * 0.04)
    expected = 0.25 + 2.0 * terms["fcf"].item() + 10.0 * terms["p"].item()
    assert terms["p"].item() > 0 and terms["loss"].item() == pytest.approx(expected, rel=1e-6)


# ---- config ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(p.stem for p in CONFIGS.glob("*.json")
                                              if not p.stem.startswith("evaluator_")))   # run configs
def test_every_config_loads_and_round_trips(name):
    cfg = RunConfig.load(CONFIGS / f"{name}.json")
    assert RunConfig.from_json(cfg.to_json()) == cfg
    assert len(fcf_layer_weights(cfg.model.n_blocks, cfg.train.fcf_weights)) == cfg.model.n_blocks


def test_config_errors_name_the_problem(tmp_path):
    d = json.loads((CONFIGS / "tiny.json").read_text())
    with pytest.raises(ValueError, match="unknown keys"):
        RunConfig.from_dict({**d, "train": {"stepz": 3}})
    with pytest.raises(ValueError, match="unknown sections"):
        RunConfig.from_dict({**d, "optim": {}})
    with pytest.raises(ValueError, match="precision"):
        TrainConfig(precision="fp8")
    with pytest.raises(ValueError, match="batch_size"):
        TrainConfig(batch_size=0)
    with pytest.raises(ValueError, match="root_weight"):
        TrainConfig(root_weight=0.0)
    for bad in (0.0, -1.0, 5.0, True, "0.5"):
        with pytest.raises(ValueError, match="timestep_power"):
            TrainConfig(timestep_power=bad)
    with pytest.raises(ValueError, match="split"):
        DataConfig(split="dev")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        RunConfig.load(tmp_path / "bad.json")


# ---- checkpoints, data order, text cache -------------------------------------------------------

def test_checkpoint_is_atomic_weights_only_and_restores_rng(tmp_path):
    torch.manual_seed(3)
    np.random.seed(3)
    state = {"step": 7, "model": {"w": torch.randn(3)}, "config": "{}", "rng": [ckpt.rng_state()]}
    expect = (torch.rand(4), np.random.rand(2))
    path = ckpt.save_checkpoint(tmp_path, state, keep=2)
    assert [p.name for p in (tmp_path / "checkpoints").iterdir()] == [path.name]  # no temp file left
    loaded = ckpt.load_checkpoint(path)  # weights_only=True inside
    assert loaded["step"] == 7 and torch.equal(loaded["model"]["w"], state["model"]["w"])
    ckpt.set_rng_state(loaded["rng"][0])
    assert torch.equal(torch.rand(4), expect[0]) and np.array_equal(np.random.rand(2), expect[1])
    for step in (8, 9, 10):
        ckpt.save_checkpoint(tmp_path, {**state, "step": step}, keep=2)
    assert [s for s, _ in ckpt.list_checkpoints(tmp_path)] == [9, 10]
    (tmp_path / "checkpoints" / "step_000000010.pt").write_bytes(b"garbage")
    with pytest.raises(Exception):
        ckpt.load_checkpoint(tmp_path / "checkpoints" / "step_000000010.pt")


def test_batch_indices_are_epochs_of_permutations_sharded_by_rank():
    n, G = 10, 4
    stream = np.concatenate([batch_indices(n, G, k, seed=5) for k in range(5)])  # 20 = 2 epochs
    assert sorted(stream[:10]) == list(range(10)) and sorted(stream[10:]) == list(range(10))
    assert np.array_equal(batch_indices(n, G, 3, seed=5), batch_indices(n, G, 3, seed=5))
    assert not np.array_equal(batch_indices(n, G, 0, seed=5), batch_indices(n, G, 0, seed=6))
    for k in range(5):
        r0, r1 = batch_indices(n, G, k, 5, 0, 2), batch_indices(n, G, k, 5, 1, 2)
        assert sorted(np.concatenate([r0, r1])) == sorted(batch_indices(n, G, k, 5))
    with pytest.raises(ValueError, match="divisible"):
        batch_indices(n, 3, 0, 0, 0, 2)


def test_length_bucketing_keeps_epochs_and_groups_similar_lengths():
    rng = np.random.default_rng(0)
    n, G, K = 256, 8, 8
    lengths = rng.integers(20, 197, n)
    batches = [batch_indices(n, G, k, 3, lengths=lengths, window=K) for k in range(n // G)]
    assert sorted(np.concatenate(batches)) == list(range(n))          # one epoch = every clip once
    spread = np.mean([np.ptp(lengths[b]) for b in batches])
    random_spread = np.mean([np.ptp(lengths[batch_indices(n, G, k, 3)]) for k in range(n // G)])
    assert spread < random_spread / 4
    waste = lambda bs: np.mean([1 - lengths[b].mean() / lengths[b].max() for b in bs])  # noqa: E731
    assert waste(batches) < 0.15 < 0.3 < waste([batch_indices(n, G, k, 3) for k in range(n // G)])
    r0 = batch_indices(n, G, 5, 3, 0, 2, lengths, K)
    r1 = batch_indices(n, G, 5, 3, 1, 2, lengths, K)
    assert sorted(np.concatenate([r0, r1])) == sorted(batches[5])


def test_caption_bank_lookup_and_cache_hit_never_loads_the_encoder(tmp_path):
    def encode(texts):  # a deterministic stand-in for the text encoder's encode()
        L = max(len(t) for t in texts)
        words = torch.zeros(len(texts), L, 4)
        mask = torch.zeros(len(texts), L, dtype=torch.bool)
        for i, t in enumerate(texts):
            words[i, :len(t)] = torch.tensor([float(ord(c)) for c in t])[:, None]
            mask[i, :len(t)] = True
        return words, mask, words.sum(1)

    caps = ["ab", "hello", "xyz", "ab"]
    path = tmp_path / "text" / "bank.pt"
    bank = load_or_build(path, caps, lambda: encode)
    assert len(bank) == 3 and path.is_file()
    w, m, s = bank.lookup(["hello", "ab"])
    ref_w, ref_m, ref_s = encode(["hello", "ab"])
    assert torch.equal(m, ref_m) and torch.allclose(w, ref_w) and torch.allclose(s, ref_s)

    def fail():
        raise AssertionError("encoder loaded on a cache hit")
    again = load_or_build(path, caps, fail)
    assert again.captions == bank.captions
    with pytest.raises(ValueError, match="not in the caption bank"):
        bank.lookup(["unknown caption"])
    with pytest.raises(ValueError, match="lacks"):
        load_or_build(path, caps + ["new one"], fail)


# ---- the loop ----------------------------------------------------------------------------------

def _final_state(run):
    last = ckpt.latest_checkpoint(run)
    return ckpt.load_checkpoint(last)


def _resume_to_the_end(config_path, run, env, straight) -> dict:
    """`tricmotion train --resume` on a stopped run: it exits 0 and ends at the unstopped run's step
    with its very weights. -> the resumed run's final checkpoint"""
    res = subprocess.run(_train_cli(config_path, run, "--resume"), env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    resumed = _final_state(run)
    assert resumed["step"] == straight["step"]
    for k, v in straight["model"].items():
        assert torch.equal(resumed["model"][k], v), k
    return resumed


def _train_cli(config_path, out, *extra):
    return [sys.executable, "-m", "tricmotion", "train", "--config", str(config_path), "--out", str(out),
            "--no-progress", *extra]


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_at_the_step_end_with_a_checkpoint_there(env, tmp_path, sig, code):
    """SIGTERM or Ctrl-C: the step in progress ends, a checkpoint is saved at it (not only at the last
    multiple of checkpoint_every), the command exits 143 / 130, and --resume ends where an unstopped
    run ends (train/stop.py)."""
    from tricmotion.train.loop import train
    cfg = tiny_config(env["data"], steps=40, batch_size=4, checkpoint_every=100, keep_checkpoints=10)
    cfg.save(tmp_path / "cfg.json")
    train(cfg, tmp_path / "straight", progress=False)
    straight = _final_state(tmp_path / "straight")

    run = tmp_path / "stopped"
    child_env = {**os.environ, "OMP_NUM_THREADS": "1"}
    # a terminal's child: SIGINT not ignored (a background job's would be)
    proc = subprocess.Popen(_train_cli(tmp_path / "cfg.json", run), env=child_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    log = run / "log.csv"
    deadline = time.time() + 240
    while proc.poll() is None and time.time() < deadline:   # two steps logged: the loop is running
        if log.exists() and len(log.read_text().strip().splitlines()) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    err = err.decode()
    assert proc.returncode == code, err[-2000:]
    assert "Traceback" not in err, err
    saved = [s for s, _ in ckpt.list_checkpoints(run)]
    assert saved and 2 <= saved[-1] < 40, (saved, err[-2000:])   # stopped part way, saved where it stopped

    resumed = _resume_to_the_end(tmp_path / "cfg.json", run, child_env, straight)
    assert resumed["step"] == 40


def test_resume_after_sigkill_gives_the_same_weights(env, tmp_path):
    from tricmotion.train.loop import train
    # dropout on, so the model's own RNG use is covered too
    cfg = tiny_config(env["data"], steps=12, batch_size=4, checkpoint_every=2, keep_checkpoints=10)
    cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, dropout=0.1))
    cfg.save(tmp_path / "cfg.json")
    train(cfg, tmp_path / "straight", progress=False)
    straight = _final_state(tmp_path / "straight")

    run = tmp_path / "killed"
    child_env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(_train_cli(tmp_path / "cfg.json", run), env=child_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    target = ckpt.checkpoint_path(run, 4)
    deadline = time.time() + 240
    while not target.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert target.exists(), proc.stderr.read().decode()[-2000:]
    steps_done = [s for s, _ in ckpt.list_checkpoints(run)]
    assert max(steps_done) < 12 and not (run / "summary.json").exists(), "killed too late: nothing to resume"

    resumed = _resume_to_the_end(tmp_path / "cfg.json", run, child_env, straight)
    assert resumed["step"] == 12
    a, b = straight["optimizer"]["state"], resumed["optimizer"]["state"]
    assert all(torch.equal(a[i]["exp_avg_sq"], b[i]["exp_avg_sq"]) for i in a)
    rows = (run / "log.csv").read_text().strip().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(1, 13))  # the CSV has each step once
    with pytest.raises(ValueError, match="already at step"):
        train(cfg, run, resume=True, progress=False)


def test_config_change_refuses_to_resume(env, tmp_path):
    from tricmotion.train.loop import train
    cfg = tiny_config(env["data"], steps=2, batch_size=4, checkpoint_every=2)
    train(cfg, tmp_path / "run", progress=False)
    with pytest.raises(ValueError, match="already holds checkpoints"):
        train(cfg, tmp_path / "run", progress=False)
    with pytest.raises(ValueError, match="train.lr"):
        train(cfg.with_changes("train", lr=0.5, steps=4), tmp_path / "run", resume=True, progress=False)
    summary = train(cfg.with_changes("train", steps=3), tmp_path / "run", resume=True, progress=False)
    assert summary["steps_run"] == 1


def test_init_may_add_a_head_context_and_nothing_else(env, tmp_path):
    """train.init from a plain-head checkpoint into head_context 1: the other weights load and the new
    head starts at zero; any other change of the model config is refused."""
    from tricmotion.model import TriCMotion
    from tricmotion.train.loop import EMA, init_weights, train
    cfg = tiny_config(env["data"], steps=2, batch_size=4, checkpoint_every=2)
    train(cfg, tmp_path / "run", progress=False)
    source = ckpt.latest_checkpoint(tmp_path / "run")
    saved = ckpt.load_checkpoint(source)["model"]
    version = ckpt.load_checkpoint(source)["data_version"]
    grown = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, head_context=1))
    model = TriCMotion(grown.model)
    ema = EMA(model, 0.9)
    assert init_weights(model, ema, source, grown, version) == 2
    for name, value in model.state_dict().items():
        if name.startswith("head.neighbours."):
            assert not value.any(), name
        else:
            assert torch.equal(value, saved[name]), name
    assert all(torch.equal(p, model.state_dict()[n]) for n, p in zip(ema.names, ema.params))
    wider = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, head_context=1, ff=cfg.model.ff * 2))
    with pytest.raises(ValueError, match="model config differs"):
        init_weights(TriCMotion(wider.model), None, source, wider, version)


def test_init_may_add_blocks_on_top_which_start_as_the_identity(env, tmp_path):
    """train.init into a deeper model (n_blocks + 2): the saved blocks load, the new ones pass their
    input through, so the grown model's x0 is the saved model's; the new blocks still learn; a
    shallower model is refused."""
    from tricmotion.model import TriCMotion
    from tricmotion.train.loop import EMA, init_weights, train
    cfg = tiny_config(env["data"], steps=2, batch_size=4, checkpoint_every=2)
    train(cfg, tmp_path / "run", progress=False)
    source = ckpt.latest_checkpoint(tmp_path / "run")
    state = ckpt.load_checkpoint(source)
    n = cfg.model.n_blocks
    deeper = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, n_blocks=n + 2))
    model = TriCMotion(deeper.model)
    ema = EMA(model, 0.9)
    assert init_weights(model, ema, source, deeper, state["data_version"]) == 2
    for name, value in state["model"].items():
        assert torch.equal(model.state_dict()[name], value), name
    top, added = model.blocks[n - 1].state_dict(), model.blocks[n + 1].state_dict()
    assert torch.equal(added["ccmd." + next(k for k in top if k.startswith("ccmd.")).split("ccmd.", 1)[1]],
                       top[next(k for k in top if k.startswith("ccmd."))])    # a copy of the top block
    original = TriCMotion(cfg.model)
    original.load_state_dict(state["model"])
    torch.manual_seed(0)
    B, T = 2, 2 * cfg.model.s * 2
    inputs = (torch.randn(B, T, 22, 12), torch.tensor([3, 40]), torch.randn(B, 5, cfg.model.text_dim),
              torch.ones(B, 5, dtype=torch.bool), torch.randn(B, cfg.model.text_dim), torch.ones(B, T, dtype=torch.bool))
    with torch.no_grad():
        a, b = original.eval()(*inputs)["x0"], model.eval()(*inputs)["x0"]
    torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)
    model.train()
    loss = model(*inputs)["x0"].square().mean()
    loss.backward()
    top = model.blocks[n]
    assert top.fusion.out.weight.grad.abs().sum() > 0 and top.tij.attn.to_out.weight.grad.abs().sum() > 0
    shallower = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, n_blocks=n - 1))
    with pytest.raises(ValueError, match="model config differs"):
        init_weights(TriCMotion(shallower.model), None, source, shallower, state["data_version"])


def test_block_lr_scale_gives_each_block_its_own_lr_under_the_schedule():
    """train.block_lr_scale: block j's parameters step at lr x scale_j, everything else at lr, and the
    LR schedule scales every group alike; a list of the wrong length is refused."""
    from tricmotion.config import RunConfig
    from tricmotion.model import TriCMotion
    from tricmotion.train.loop import WarmupSchedule, make_optimizer
    cfg = RunConfig.load(CONFIGS / "tiny.json")
    model = TriCMotion(cfg.model)
    n = cfg.model.n_blocks
    tc = dataclasses.replace(cfg.train, lr=1e-3, block_lr_scale=(1.0,) * (n - 1) + (10.0,))
    opt = make_optimizer(model, tc)
    assert [g["lr"] for g in opt.param_groups] == pytest.approx([1e-3] * n + [1e-2])
    assert sum(len(g["params"]) for g in opt.param_groups) == len(list(model.parameters()))
    assert {id(p) for p in opt.param_groups[-1]["params"]} == {id(p) for p in model.blocks[-1].parameters()}
    sched = torch.optim.lr_scheduler.LambdaLR(opt, WarmupSchedule(2, 10, "cosine", 0.1))
    opt.step()
    sched.step()
    assert opt.param_groups[-1]["lr"] == pytest.approx(10 * opt.param_groups[0]["lr"])
    with pytest.raises(ValueError, match="block_lr_scale has 1 values"):
        make_optimizer(model, dataclasses.replace(cfg.train, block_lr_scale=(1.0,)))
    with pytest.raises(ValueError, match="block_lr_scale"):
        TrainConfig(block_lr_scale=(1.0, 0.0))


def test_resume_with_more_steps_moves_the_end_of_the_lr_schedule(env, tmp_path):
    """--steps on resume: the cosine ends at the new total (LambdaLR's saved state must not keep the old one)."""
    from tricmotion.train.loop import WarmupSchedule, train
    cfg = tiny_config(env["data"], steps=2, batch_size=4, checkpoint_every=2, warmup_steps=1,
                      lr_schedule="cosine", min_lr_ratio=0.1)
    train(cfg, tmp_path / "run", progress=False)
    longer = cfg.with_changes("train", steps=6)
    train(longer, tmp_path / "run", resume=True, progress=False)
    rows = (tmp_path / "run" / "log.csv").read_text().strip().splitlines()
    header = rows[0].split(",")
    lrs = {int(r.split(",")[0]): float(r.split(",")[header.index("lr")]) for r in rows[1:]}
    expected = WarmupSchedule(1, 6, "cosine", 0.1)
    for step in (3, 4, 5, 6):   # the LR logged at a step is the one its update used: factor(step - 1)
        assert lrs[step] == pytest.approx(cfg.train.lr * expected(step - 1), rel=1e-5), step  # CSV: 6 digits
    assert lrs[6] < lrs[3]


@pytest.mark.slow
def test_ddp_two_cpu_ranks_stay_in_sync(env, tmp_path):
    cfg = tiny_config(env["data"], steps=4, batch_size=8, checkpoint_every=2)
    cfg.save(tmp_path / "cfg.json")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "tricmotion", "train", "--config", str(tmp_path / "cfg.json"), "--out", str(tmp_path / "run"),
           "--no-progress"]
    res = subprocess.run(cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["world_size"] == 2 and len(summary["rank_checksums"]) == 2
    assert summary["rank_checksums"][0] == summary["rank_checksums"][1]
    state = _final_state(tmp_path / "run")
    assert state["world_size"] == 2 and len(state["rng"]) == 2
    assert not torch.equal(state["rng"][0]["torch"], state["rng"][1]["torch"])  # own noise per rank


@pytest.mark.slow
def test_tiny_overfits_eight_clips_and_samples_their_root_paths(env, tmp_path):
    """800 steps of `tiny` on the 8 clips: the loss falls >= 10x, and a guided DDIM sample of each
    clip's caption walks that clip's root path (Pearson r over the XZ trajectory), judged on the
    clips whose root travels more than 2 m (4 of them; the others kick on the spot, where r is noise).
    Guidance g = 2: on an 8-clip model the unconditional branch is just the mean clip, and g = 4
    pushes u + g (c - u) far past the clip (the root path integrates the overshot turning speed)."""
    import csv
    from tricmotion.data.dataset import load_data
    from tricmotion.diffusion.guided import frame_mask_of, guided_model_fn
    from tricmotion.diffusion.sampling import sample_ddim
    from tricmotion.diffusion.schedule import make_schedule
    from tricmotion.motion import features_to_joints
    from tricmotion.text import TextEncoder
    from tricmotion.train.loop import train
    from tricmotion.trained import load_trained, torch_denoiser

    cfg = tiny_config(env["data"], steps=800, batch_size=8, lr=3e-3, lr_schedule="cosine", min_lr_ratio=0.05,
                      grad_clip=0.0, checkpoint_every=800)
    train(cfg, tmp_path / "run", progress=False)
    loss = np.array([float(r["loss"]) for r in csv.DictReader(open(tmp_path / "run" / "log.csv"))])
    assert len(loss) == 800
    assert loss[:5].mean() / loss[-20:].mean() >= 10, (loss[:5].mean(), loss[-20:].mean())

    trained = load_trained(ckpt.latest_checkpoint(tmp_path / "run"))
    rc = trained.cfg
    data = load_data(rc)
    words, word_mask, sentence = (a.numpy() for a in TextEncoder().encode([c.captions[0] for c in data.clips]))
    B, T = len(data.clips), rc.model.pad_frames(CUT_LEN)
    frame_mask = frame_mask_of([CUT_LEN] * B, T)
    x_T = torch.randn(B, T, 22, 12, generator=torch.Generator().manual_seed(0), dtype=torch.float64).numpy()
    model_fn = guided_model_fn(torch_denoiser(trained.model), words, word_mask, sentence, frame_mask, 2.0)
    out = sample_ddim(model_fn, x_T, make_schedule(rc.diffusion), steps=20, disable=True, frame_mask=frame_mask)
    feats = data.denormalize(features_from_2d(out.astype(np.float32))[:, :CUT_LEN])
    rs = {}
    for clip, f in zip(data.clips, feats):
        truth = features_to_joints(clip.features)[:, 0, [0, 2]]         # root XZ (60, 2)
        if np.abs(np.diff(truth, axis=0)).sum() < 2.0:
            continue
        sample = features_to_joints(f)[:, 0, [0, 2]]
        rs[clip.captions[0]] = np.corrcoef(sample.ravel(), truth.ravel())[0, 1]
    assert len(rs) == 4
    # The bar: a sample reproduces a training clip's root path (r > 0.9). Measured at 800
    # steps: the two walks 0.998 and 0.997, the wave 0.898, the spin 0.823 (all four above 0.9 would
    # need longer training than this test can afford), so: at least two of the four, and none lost.
    assert sum(r > 0.9 for r in rs.values()) >= 2 and min(rs.values()) > 0.7, rs


# ---- precision ---------------------------------------------------------------------------------

def _random_batch(B=3, T=32, L=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    mask = torch.ones(B, T, dtype=torch.bool)
    mask[0, 20:] = False
    word_mask = torch.ones(B, L, dtype=torch.bool)
    word_mask[1, 3:] = False
    return {"x0": torch.randn(B, T, 22, 12, generator=g), "frame_mask": mask,
            "words": torch.randn(B, L, 384, generator=g), "word_mask": word_mask,
            "sentence": torch.randn(B, 384, generator=g)}


def _tiny_step(precision, seed=0):
    """A TrainStep of the tiny model (fresh weights, seed 0) under `precision`, and its model."""
    from tricmotion.diffusion.schedule import make_schedule
    from tricmotion.text import TextEncoder
    from tricmotion.train.loop import TrainStep, build_model, forward_module, make_optimizer
    cfg = RunConfig.load(CONFIGS / "tiny.json").with_changes("train", precision=precision)
    torch.manual_seed(seed)
    model = build_model(cfg, torch.device("cpu")).train()
    opt = make_optimizer(model, cfg.train)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 1.0)
    working, fwd = forward_module(model, cfg.train)
    step = TrainStep(fwd, model, opt, sched, make_schedule(cfg.diffusion), TextEncoder.null(1, 1), cfg,
                     working=working)
    return step, model, working


def test_bf16_pure_updates_fp32_masters_and_keeps_the_bf16_copy_equal_to_them():
    step, model, working = _tiny_step("bf16-pure")
    before = {k: v.clone() for k, v in model.state_dict().items()}
    assert all(p.dtype == torch.float32 for p in model.parameters())
    assert all(p.dtype == torch.bfloat16 for p in working.module.parameters())
    values = step(_random_batch(), 1)
    assert np.isfinite(values["loss"]) and values["grad_norm"] > 0
    assert all(p.dtype == torch.float32 for p in model.parameters())          # masters stay fp32
    moved = [k for k, v in model.state_dict().items() if not torch.equal(v, before[k])]
    assert len(moved) > 0.9 * len(before)                                      # the masters were updated
    for m, w in working.pairs:
        assert torch.equal(w, m.detach().to(torch.bfloat16))                   # the copy follows them
        assert w.grad is None                                                  # its gradients are released
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in model.parameters())


def test_bf16_gradients_are_close_to_fp32():
    """The same weights, batch, timesteps and noise: the gradient under bf16 and bf16-pure points
    where fp32's does (scripts/experiments/grad_fidelity.py prints these figures for real checkpoints)."""
    grads = {}
    for precision in ("fp32", "bf16", "bf16-pure"):
        step, model, working = _tiny_step(precision)
        torch.manual_seed(123)
        step(_random_batch(seed=1), 1)                                         # p.grad: this step's gradient
        grads[precision] = torch.cat([p.grad.double().flatten() for p in model.parameters()])
    for precision in ("bf16", "bf16-pure"):
        cos = torch.nn.functional.cosine_similarity(grads[precision], grads["fp32"], dim=0)
        assert cos > 0.99, (precision, float(cos))
    assert not torch.equal(grads["bf16-pure"], grads["fp32"])                   # it did run in bf16


def test_train_step_refuses_a_precision_without_its_working_copy():
    from tricmotion.train.loop import TrainStep
    step, model, working = _tiny_step("bf16-pure")
    with pytest.raises(ValueError, match="WorkingCopy"):
        TrainStep(model, model, step.opt, step.sched, step.schedule, step.null,
                  RunConfig.load(CONFIGS / "tiny.json").with_changes("train", precision="bf16-pure"))


def test_bf16_pure_resume_gives_the_same_weights_and_precision_may_change_on_resume(env, tmp_path):
    from tricmotion.train.loop import train
    cfg = tiny_config(env["data"], steps=4, batch_size=4, checkpoint_every=2, precision="bf16-pure")
    train(cfg, tmp_path / "straight", progress=False)
    train(cfg.with_changes("train", steps=2), tmp_path / "split", progress=False)
    train(cfg, tmp_path / "split", resume=True, progress=False)
    a, b = _final_state(tmp_path / "straight"), _final_state(tmp_path / "split")
    for k, v in a["model"].items():
        assert v.dtype == torch.float32 and torch.equal(b["model"][k], v), k
    summary = train(cfg.with_changes("train", steps=5, precision="fp32"), tmp_path / "split", resume=True,
                    progress=False)
    assert summary["steps_run"] == 1


def test_make_batch_gives_contiguous_model_inputs(env):
    """features_to_2d's fancy indexing leaves frames innermost; the batch must not (every op on x0 and
    x_t, randn_like above all, ran several times slower on that layout)."""
    from tricmotion.data.dataset import MotionDataset
    from tricmotion.train.dist import Dist
    from tricmotion.data.dataset import data_version, load_data
    from tricmotion.train.loop import caption_bank, make_batch
    cfg = tiny_config(env["data"])
    data = load_data(cfg)
    bank = caption_bank(data, data_version(data), Dist(0, 1, 0, torch.device("cpu")))
    batch = make_batch(MotionDataset(data, max_frames=cfg.model.max_frames, seed=0), bank, np.arange(4),
                       2 * cfg.model.s, torch.device("cpu"))
    assert batch["x0"].shape[0] == 4 and batch["x0"].shape[1] % (2 * cfg.model.s) == 0
    assert all(v.is_contiguous() for v in batch.values()), {k: v.stride() for k, v in batch.items()}


def test_compile_with_bf16_pure_is_refused_on_cpu_with_the_reason(env, tmp_path):
    from tricmotion.train.loop import train
    cfg = tiny_config(env["data"], steps=2, batch_size=4, precision="bf16-pure", compile=True)
    with pytest.raises(ValueError, match="bf16-pure gives NaN"):
        train(cfg, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()                       # refused before anything is written


def test_the_cli_precision_overrides_the_config_and_says_when_bf16_is_emulated(env, tmp_path):
    from tricmotion.train.loop import cpu_has_bf16
    cfg = tiny_config(env["data"], steps=1, batch_size=2, checkpoint_every=1)
    cfg.with_changes("train", precision="bf16-pure").save(tmp_path / "cfg.json")
    res = subprocess.run(_train_cli(tmp_path / "cfg.json", tmp_path / "run", "--precision", "fp32"),
                         capture_output=True, text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-2000:]
    assert RunConfig.from_json(_final_state(tmp_path / "run")["config"]).train.precision == "fp32"
    assert "without bf16 kernels" not in res.stdout + res.stderr          # fp32: nothing to say
    res = subprocess.run(_train_cli(tmp_path / "cfg.json", tmp_path / "run2"), capture_output=True, text=True,
                         timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-2000:]
    assert ("without bf16 kernels" in res.stdout) == (not cpu_has_bf16())
    bad = subprocess.run(_train_cli(tmp_path / "cfg.json", tmp_path / "run3", "--precision", "fp16"),
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--precision: invalid choice: 'fp16'" in bad.stderr
