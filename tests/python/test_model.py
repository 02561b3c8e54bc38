"""The TriC-Motion denoiser: config, shapes per ablation, alpha, padding, gradients, ONNX export."""
import dataclasses
import json

import numpy as np
import pytest
import torch

from tricmotion.model import DOMAINS, ModelConfig, TriCMotion, count_parameters
from tricmotion.paths import REPO_ROOT
from tricmotion.text import TextEncoder

TINY = ModelConfig.load(REPO_ROOT / "configs" / "tiny.json")


@pytest.fixture(autouse=True)
def one_thread():
    """The tiny model gains nothing from a 2nd thread, and on a shared, busy 2-core machine OpenMP
    contention made a step ~8x slower with 2 threads than with 1 (measured 0.52 s vs 0.066 s)."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def make_inputs(cfg, B=2, T=16, L=5, real=None, seed=0):
    """Random inputs; `real` = number of real frames of the last sample (the rest padding)."""
    g = torch.Generator().manual_seed(seed)
    frame_mask = torch.ones(B, T, dtype=torch.bool)
    if real is not None:
        frame_mask[-1, real:] = False
    word_mask = torch.ones(B, L, dtype=torch.bool)
    word_mask[-1, L // 2 + 1:] = False
    return dict(x_t=torch.randn(B, T, 22, 12, generator=g), t=torch.randint(0, 50, (B,), generator=g),
                words=torch.randn(B, L, cfg.text_dim, generator=g), word_mask=word_mask,
                sentence=torch.randn(B, cfg.text_dim, generator=g), frame_mask=frame_mask)


def build(cfg=TINY, seed=0, **changes):
    torch.manual_seed(seed)
    return TriCMotion(dataclasses.replace(cfg, **changes))


# --- config -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["tiny", "demo", "base", "large"])
def test_config_files_roundtrip(name):
    path = REPO_ROOT / "configs" / f"{name}.json"
    cfg = ModelConfig.load(path)
    assert ModelConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert cfg.to_dict() == json.loads(path.read_text())["model"]


def test_paper_configs():
    base, large = (ModelConfig.load(REPO_ROOT / "configs" / f"{n}.json") for n in ("base", "large"))
    assert (base.D, base.n_blocks, base.heads, base.ff, base.s) == (256, 4, 4, 1024, 7)
    assert dataclasses.replace(base, s=4) == large
    assert base.pad_frames(196) == 196 and large.pad_frames(196) == 200 and large.max_tokens == 50


@pytest.mark.parametrize("bad", [
    {"D": 66}, {"D": 60, "heads": 8}, {"fusion": "sum"}, {"domains": []}, {"domains": ["time"]},
    {"domains": ["temp"], "ccmd_domains": ["temp", "spa"]}, {"dropout": 1.0}, {"J": 0},
    {"hfa_fft": 1}, {"unknown_key": 3}, {"domains": "temp"}, {"head_context": -1}, {"head_context": True},
])
def test_bad_config_raises(bad):
    with pytest.raises(ValueError):
        ModelConfig.from_dict({**TINY.to_dict(), **bad})


# --- shapes and alpha per ablation ---------------------------------------------------------

ABLATIONS = {
    "full": {},
    "tme_only": {"domains": ("temp",), "ccmd_domains": ("temp",)},
    "tme_stm": {"domains": ("temp", "spa"), "ccmd_domains": ("temp", "spa")},
    "tme_hfa": {"domains": ("temp", "freq"), "ccmd_domains": ()},
    "concat": {"fusion": "concat"},
    "concat_tme_stm": {"domains": ("temp", "spa"), "fusion": "concat", "ccmd_domains": ()},
    "no_fft": {"hfa_fft": False},
    "no_joint": {"hfa_joint_branch": False},
    "no_high": {"hfa_high_band": False},
    "no_joint_no_fft": {"hfa_joint_branch": False, "hfa_fft": False},
    "ccmd_off": {"ccmd_domains": ()},
    "ccmd_temp": {"ccmd_domains": ("temp",)},
    "ccmd_temp_spa": {"ccmd_domains": ("temp", "spa")},
}


@pytest.mark.parametrize("name", list(ABLATIONS))
def test_forward_shapes_and_alpha(name):
    model = build(**ABLATIONS[name])
    cfg = model.cfg
    B, T, N = 2, 24, 24 // cfg.s
    inputs = make_inputs(cfg, B=B, T=T, real=13)
    out = model(**inputs)                                     # train mode
    assert out["x0"].shape == (B, T, 22, 12)
    alpha = out["alpha"]
    assert alpha.shape == (B, cfg.n_blocks, N + 2, 22, 3)
    torch.testing.assert_close(alpha.sum(-1), torch.ones(alpha.shape[:-1]))
    off = [i for i, d in enumerate(DOMAINS) if d not in cfg.domains]
    assert torch.all(alpha[..., off] == 0)
    on = [i for i, d in enumerate(DOMAINS) if d in cfg.domains]
    if cfg.fusion == "concat" or len(on) == 1:
        assert torch.all(alpha[..., on] == 1.0 / len(on))
    else:
        assert alpha[..., on].std() > 0                       # S-Fus weights vary per token
    assert len(out["fcf"]) == cfg.n_blocks
    for est in out["fcf"]:
        if cfg.ccmd_domains:
            assert est.shape == (B, T, 22, 12) and torch.isfinite(est).all()
            assert torch.all(est[-1, 13:] == 0)               # padded frames zeroed
        else:
            assert est is None
    assert torch.all(out["x0"][-1, 13:] == 0)
    model.eval()
    with torch.no_grad():
        ev = model(**inputs)
    assert set(ev) == {"x0", "alpha"}


def test_eval_is_deterministic_with_dropout():
    model = build(dropout=0.3).eval()
    inputs = make_inputs(model.cfg)
    with torch.no_grad():
        torch.testing.assert_close(model(**inputs)["x0"], model(**inputs)["x0"], atol=0, rtol=0)


# --- input checks ---------------------------------------------------------------------------

@pytest.mark.parametrize("change", [
    lambda d: d.update(x_t=d["x_t"][:, :12], frame_mask=d["frame_mask"][:, :12]),   # T/s = 3 odd
    lambda d: d.update(x_t=d["x_t"][:, :14], frame_mask=d["frame_mask"][:, :14]),   # not a multiple of s
    lambda d: d.update(x_t=torch.randn(2, 208, 22, 12), frame_mask=torch.ones(2, 208, dtype=torch.bool)),
    lambda d: d.update(x_t=d["x_t"][..., :11]),
    lambda d: d.update(t=d["t"].float()),
    lambda d: d.update(t=-d["t"] - 1),
    lambda d: d.update(words=d["words"][..., :100]),
    lambda d: d.update(word_mask=torch.zeros_like(d["word_mask"])),
    lambda d: d.update(word_mask=d["word_mask"].float()),
    lambda d: d.update(sentence=d["sentence"][:1]),
    lambda d: d.update(frame_mask=d["frame_mask"].float()),
])
def test_bad_inputs_raise(change):
    model = build()
    inputs = make_inputs(model.cfg)
    change(inputs)
    with pytest.raises(ValueError):
        model(**inputs)


# --- padding --------------------------------------------------------------------------------

def _padded(inputs, T):
    """Same sample, padded with garbage frames to length T."""
    out = dict(inputs)
    B, T0 = inputs["x_t"].shape[:2]
    out["x_t"] = torch.cat([inputs["x_t"], 100 * torch.randn(B, T - T0, 22, 12)], dim=1)
    out["frame_mask"] = torch.cat([inputs["frame_mask"], torch.zeros(B, T - T0, dtype=torch.bool)], dim=1)
    return out


@pytest.mark.parametrize("domains,head_context", [(("temp",), 0), (("temp", "spa"), 0), (("temp", "spa"), 2)])
def test_tme_stm_ignore_padding(domains, head_context):
    """Without HFA the real frames do not depend on the padding: neither its content nor its length
    (an output head that sees neighbouring rows does not see padded ones)."""
    model = build(domains=domains, ccmd_domains=(), head_context=head_context).eval()
    if head_context:
        _wake_head(model)
    inputs = make_inputs(model.cfg, B=1, T=16)
    with torch.no_grad():
        ref = model(**inputs)
        pad = model(**_padded(inputs, 40))
    torch.testing.assert_close(pad["x0"][:, :16], ref["x0"], atol=1e-5, rtol=0)
    torch.testing.assert_close(pad["alpha"][:, :, :6], ref["alpha"], atol=1e-5, rtol=0)


def test_padding_content_never_leaks():
    """Full model: what the padded frames hold does not reach the real frames (they are zeroed)."""
    model = build().eval()
    inputs = make_inputs(model.cfg, B=2, T=32, real=13)
    other = dict(inputs, x_t=inputs["x_t"].clone())
    other["x_t"][-1, 13:] = 1e3 * torch.randn(19, 22, 12)
    with torch.no_grad():
        a, b = model(**inputs), model(**other)
    torch.testing.assert_close(a["x0"], b["x0"], atol=0, rtol=0)
    torch.testing.assert_close(a["alpha"], b["alpha"], atol=0, rtol=0)


def test_hfa_depends_on_pad_length():
    """The documented limitation (hfa.py): HFA's DWT/DFT/conv/GroupNorm span all rows, so the pad
    length (not content) changes the real frames a little. If this starts failing, update the docs."""
    model = build(domains=("temp", "freq"), ccmd_domains=()).eval()
    inputs = make_inputs(model.cfg, B=1, T=16)
    with torch.no_grad():
        ref = model(**inputs)["x0"]
        pad = model(**_padded(inputs, 40))["x0"][:, :16]
    assert (pad - ref).abs().max() > 1e-4


def test_null_text_ignores_length():
    model = build().eval()
    inputs = make_inputs(model.cfg, B=2)
    outs = []
    for L in (1, 7):
        words, mask, sentence = TextEncoder.null(2, L)
        if L == 7:
            mask[:, :4] = True                               # any valid slots: same result
        with torch.no_grad():
            outs.append(model(**dict(inputs, words=words, word_mask=mask, sentence=sentence))["x0"])
    torch.testing.assert_close(outs[0], outs[1], atol=1e-5, rtol=0)


def _wake_head(model, seed=3):
    """Random weights in the head's neighbour Linear (it starts at zero, where it would test nothing)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.head.neighbours.parameters():
            p.copy_(0.1 * torch.randn(p.shape, generator=g))


def test_head_context_starts_as_the_plain_head_and_then_sees_its_neighbours():
    """head_context = 1: at init the output equals the plain head's (same other weights); once its
    neighbour weights move, a token's frames change with the next token's input, and only the
    neighbouring tokens' (with TME off nothing else mixes rows)."""
    plain = build(domains=("spa",), ccmd_domains=()).eval()
    model = build(domains=("spa",), ccmd_domains=(), head_context=1).eval()
    missing, unexpected = model.load_state_dict(plain.state_dict(), strict=False)
    assert sorted(missing) == ["head.neighbours.bias", "head.neighbours.weight"] and unexpected == []
    s = model.cfg.s
    inputs = make_inputs(model.cfg, B=1, T=4 * s)           # 4 tokens per joint
    with torch.no_grad():
        torch.testing.assert_close(model(**inputs)["x0"], plain(**inputs)["x0"], atol=0, rtol=0)
        _wake_head(model)
        ref = model(**inputs)["x0"]
        moved = dict(inputs, x_t=inputs["x_t"].clone())
        moved["x_t"][:, 2 * s:3 * s] += 1.0                 # the 3rd token of every joint
        out = model(**moved)["x0"]
    changed = (out - ref).abs().amax(dim=(0, 2, 3)) > 1e-6  # (T,)
    assert changed[s:].all() and not changed[:s].any()      # tokens 2, 3, 4 change; token 1 does not


# --- training -----------------------------------------------------------------------------

def test_gradients_reach_every_parameter():
    model = build(dropout=0.1).train()
    out = model(**make_inputs(model.cfg, B=2, T=16, real=11))
    loss = out["x0"].square().mean() + sum(f.square().mean() for f in out["fcf"])
    loss.backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert missing == []


def test_count_parameters():
    model = build()
    ccmd = sum(p.numel() for n, p in model.named_parameters() if ".ccmd." in n)
    assert ccmd > 0
    assert count_parameters(model, inference_only=False) == sum(p.numel() for p in model.parameters())
    assert count_parameters(model) == count_parameters(model, inference_only=False) - ccmd
    off = build(ccmd_domains=())
    assert count_parameters(off) == count_parameters(off, inference_only=False) == count_parameters(model)


def test_bf16_autocast_runs():
    model = build().train()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = model(**make_inputs(model.cfg, T=16, real=9))
    assert torch.isfinite(out["x0"].float()).all()
    ref = build().train()(**make_inputs(model.cfg, T=16, real=9))["x0"]
    assert (out["x0"].float() - ref).abs().max() < 0.1 * ref.abs().max()


# --- ONNX --------------------------------------------------------------------------------

NAMES = ["x_t", "t", "words", "word_mask", "sentence", "frame_mask"]


@pytest.mark.parametrize("head_context", [0, 1])
def test_onnx_export_matches_pytorch(tmp_path, head_context):
    onnx = pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    model = build(seed=1, head_context=head_context)
    if head_context:
        _wake_head(model)
    graph = model.inference_module()
    path = tmp_path / "tiny.onnx"
    dyn = {"x_t": {0: "B", 1: "T"}, "t": {0: "B"}, "words": {0: "B", 1: "L"}, "word_mask": {0: "B", 1: "L"},
           "sentence": {0: "B"}, "frame_mask": {0: "B", 1: "T"}, "x0": {0: "B", 1: "T"}, "alpha": {0: "B", 2: "R"}}
    example = make_inputs(model.cfg, B=2, T=16, L=6)
    torch.onnx.export(graph, tuple(example[n] for n in NAMES), str(path), dynamo=False, opset_version=17,
                      input_names=NAMES, output_names=["x0", "alpha"], dynamic_axes=dyn)
    proto = onnx.load(str(path))
    ops = {n.op_type for n in proto.graph.node}
    assert not ops & {"DFT", "STFT", "RandomNormal", "RandomNormalLike", "RandomUniform", "Bernoulli",
                      "Dropout", "Atan"}
    assert not [i.name for i in proto.graph.initializer if "ccmd" in i.name]
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    for B, T, L, real in [(3, 40, 9, 29), (1, 8, 2, None), (2, 200, 12, 187)]:
        inputs = make_inputs(model.cfg, B=B, T=T, L=L, real=real, seed=T)
        with torch.no_grad():
            ref = graph(**inputs)
        got = sess.run(None, {n: inputs[n].numpy() for n in NAMES})
        for ours, theirs in zip(got, ref):
            assert ours.shape == tuple(theirs.shape)
            np.testing.assert_allclose(ours, theirs.numpy(), atol=1e-4, rtol=0)


def test_ccmd_fused_form_equals_eq8():
    """Disentangler's one-bmm form is the literal W_do E - W_do C of Eq. 8."""
    from tricmotion.model.ccmd import Disentangler, masked_pool
    torch.manual_seed(0)
    d = Disentangler(16)
    f = torch.randn(2, 22, 6, 16)
    mask = torch.ones(2, 1, 6, 1)
    mask[1, :, 4:] = 0
    pooled = masked_pool(f, mask)
    literal = d.w_do(d.factual(f, pooled)) - d.w_do(d.counterfactual(f, pooled))
    torch.testing.assert_close(d(f, mask), literal, atol=1e-5, rtol=1e-5)
    # the pooling ignores padded rows: average and max over the 4 real rows of sample 1
    real = f[1, :, :4]
    torch.testing.assert_close(pooled[1], real.mean((0, 1)) + real.amax((0, 1)))


def test_explicit_attention_equals_sdpa():
    """The CPU path of attend() (explicit softmax) gives what the CUDA path (SDPA) computes."""
    from tricmotion.model.attention import attend
    q, k, v = torch.randn(3, 5, 16), torch.randn(3, 7, 16), torch.randn(3, 7, 16)
    mask = torch.ones(3, 7, dtype=torch.bool)
    mask[1, 3:] = False
    mask[2, 1:] = False
    ref = torch.nn.functional.scaled_dot_product_attention(
        *(t.view(3, -1, 4, 4).transpose(1, 2) for t in (q, k, v)), attn_mask=mask[:, None, None])
    torch.testing.assert_close(attend(q, k, v, mask, heads=4), ref.transpose(1, 2).reshape(3, 5, 16))
