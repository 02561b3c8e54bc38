"""Diffusion: the cosine schedule, q_sample, the step functions, the samplers, CFG, and the golden files."""
import json
import math

import numpy as np
import pytest
import torch

from tricmotion.diffusion import (
    DiffusionConfig, cosine_schedule, ddim_step, ddpm_step, dpmpp_2m_step, guided_x0,
    make_schedule, q_sample, sample_ddim, sample_ddpm, sample_dpmpp_2m, timestep_subsequence,
)
from tricmotion.diffusion.guided import guided_model_fn, sample_guided
from tricmotion.rng import GaussianRNG

T = 50
SCHED = cosine_schedule(T)


def f_cos(u: float) -> float:
    return math.cos((u / T + 0.008) / 1.008 * math.pi / 2) ** 2


# ---- config and schedule ---------------------------------------------------------------------------

def test_config_defaults_roundtrip_and_errors():
    c = DiffusionConfig()
    assert (c.steps, c.schedule, c.prediction, c.guidance, c.text_drop) == (50, "cosine", "x0", 4.0, 0.1)
    assert DiffusionConfig.from_dict(c.to_dict()) == c
    assert DiffusionConfig.from_dict({"steps": 20}).steps == 20
    for bad, word in [({"stepz": 3}, "unknown"), ({"schedule": "linear"}, "schedule"),
                      ({"prediction": "eps"}, "prediction"), ({"text_drop": 1.5}, "text_drop"), ({"steps": 0}, "steps")]:
        with pytest.raises(ValueError, match=word):
            DiffusionConfig.from_dict(bad)
    assert np.array_equal(make_schedule(DiffusionConfig(steps=20))["alpha_bar"], cosine_schedule(20)["alpha_bar"])


def test_schedule_values():
    s = SCHED
    assert all(v.shape == (T,) and v.dtype == np.float64 for v in s.values())
    assert np.all(np.diff(s["alpha_bar"]) < 0) and s["alpha_bar"][0] < 1 and s["alpha_bar"][-1] > 0
    assert np.all(s["betas"] <= 0.999) and s["betas"][-1] == 0.999  # the last cosine beta is 1, clipped
    for t in (0, 1, 17, 30, 48):  # the formula, independently: beta_t = 1 - f(t+1) / f(t)
        assert s["betas"][t] == pytest.approx(1 - f_cos(t + 1) / f_cos(t), rel=1e-12)
        assert s["alpha_bar"][t] == pytest.approx(f_cos(t + 1) / f_cos(0), rel=1e-12)
    assert np.allclose(s["alpha_bar"], np.cumprod(1 - s["betas"]), rtol=1e-14)
    assert np.array_equal(s["alpha_bar_prev"], np.concatenate([[1.0], s["alpha_bar"][:-1]]))
    assert np.allclose(s["sqrt_alpha_bar"] ** 2 + s["sqrt_one_minus_alpha_bar"] ** 2, 1, atol=1e-15)
    assert np.allclose(np.exp(2 * s["lambda"]), s["alpha_bar"] / (1 - s["alpha_bar"]), rtol=1e-12)
    assert np.allclose(s["sqrt_recip_alpha_bar"] * s["sqrt_alpha_bar"], 1)
    assert s["posterior_variance"][0] == 0
    assert s["posterior_log_variance_clipped"][0] == s["posterior_log_variance_clipped"][1]
    assert np.allclose(np.exp(s["posterior_log_variance_clipped"][1:]), s["posterior_variance"][1:], rtol=1e-12)
    with pytest.raises(ValueError, match="T"):
        cosine_schedule(1)


@pytest.mark.parametrize("kind", ["torch", "numpy"])
def test_q_sample_moments(kind):
    t_list = [0, 10, 30, 49]
    n = 20000
    x0 = np.full((len(t_list), n), 0.7)
    noise = GaussianRNG(3).normal(x0.shape).astype(np.float64)
    t = np.array(t_list)
    if kind == "torch":
        x0, noise, t = torch.from_numpy(x0), torch.from_numpy(noise), torch.from_numpy(t)
    xt = np.asarray(q_sample(x0, t, noise, SCHED))
    for row, ti in enumerate(t_list):
        ab = SCHED["alpha_bar"][ti]
        assert xt[row].mean() == pytest.approx(math.sqrt(ab) * 0.7, abs=4 * math.sqrt((1 - ab) / n))
        assert xt[row].var() == pytest.approx(1 - ab, rel=0.04)


def test_q_sample_errors():
    x = torch.zeros(2, 3)
    with pytest.raises(ValueError, match=r"\[0, 50\)"):
        q_sample(x, torch.tensor([0, 50]), x, SCHED)
    with pytest.raises(ValueError, match="shape"):
        q_sample(x, torch.tensor([0]), x, SCHED)
    with pytest.raises(ValueError, match="noise"):
        q_sample(x, torch.tensor([0, 1]), torch.zeros(2, 4), SCHED)


# ---- step functions --------------------------------------------------------------------------------

def test_ddpm_posterior_matches_bayes():
    """q(x_{t-1} | x_t, x0) from Bayes' rule on q(x_{t-1} | x0) q(x_t | x_{t-1}), computed here."""
    x0, xt = np.array([0.4, -1.2]), np.array([1.1, 0.3])
    for t in (1, 5, 25, 49):
        a, ab_prev, beta = SCHED["alphas"][t], SCHED["alpha_bar"][t - 1], SCHED["betas"][t]
        prec = 1 / (1 - ab_prev) + a / beta
        mean = (math.sqrt(ab_prev) * x0 / (1 - ab_prev) + math.sqrt(a) * xt / beta) / prec
        assert np.allclose(ddpm_step(SCHED, xt, x0, t, np.zeros(2)), mean, rtol=1e-12)
        unit = ddpm_step(SCHED, xt, x0, t, np.ones(2)) - mean
        assert np.allclose(unit, math.sqrt(1 / prec), rtol=1e-10)
    assert np.allclose(ddpm_step(SCHED, xt, x0, 0), x0)  # t = 0: the x0 estimate, no noise
    with pytest.raises(ValueError, match="noise"):
        ddpm_step(SCHED, xt, x0, 3)


def test_ddim_eta1_consecutive_is_ddpm_and_eta0_needs_no_noise():
    rng = GaussianRNG(0)
    x, x0, n = (rng.normal(8).astype(np.float64) for _ in range(3))
    for t in (1, 7, 30, 49):
        assert np.allclose(ddim_step(SCHED, x, x0, t, t - 1, n, eta=1.0), ddpm_step(SCHED, x, x0, t, n), rtol=1e-10, atol=1e-12)
    assert np.array_equal(ddim_step(SCHED, x, x0, 20, 10), ddim_step(SCHED, x, x0, 20, 10, n * 0 + 5.0))
    with pytest.raises(ValueError, match="t_prev"):
        ddim_step(SCHED, x, x0, 10, 10)


def test_dpmpp_first_order_step_is_ddim():
    """DPM-Solver++(1) is DDIM (Lu et al. 2022): with no history the two steps agree."""
    rng = GaussianRNG(1)
    x, x0 = (rng.normal(8).astype(np.float64) for _ in range(2))
    for t, tp in [(49, 44), (30, 12), (5, 0)]:
        assert np.allclose(dpmpp_2m_step(SCHED, x, x0, t, tp), ddim_step(SCHED, x, x0, t, tp), rtol=1e-10, atol=1e-13)
    assert np.array_equal(dpmpp_2m_step(SCHED, x, x0, 0, -1, x0 * 2, 5), x0)  # last step: the x0 estimate
    with pytest.raises(ValueError, match="t_last"):
        dpmpp_2m_step(SCHED, x, x0, 20, 10, x0, 15)


def test_guidance_formula():
    c, u = np.array([1.0, 3.0]), np.array([0.5, -1.0])
    assert np.array_equal(guided_x0(c, u, 0.0), u) and np.array_equal(guided_x0(c, u, 1.0), c)
    assert np.allclose(guided_x0(c, u, 4.0), u + 4 * (c - u))
    assert np.allclose(guided_x0(c, u, 4.0), 4 * c - 3 * u)


def test_timestep_subsequence():
    assert timestep_subsequence(50, 50) == list(range(49, -1, -1))
    assert timestep_subsequence(50, 1) == [49]
    assert timestep_subsequence(50, 10) == [49, 44, 38, 33, 27, 22, 16, 11, 5, 0]  # round half up of 49 k / 9
    for K in range(2, 51):
        ts = timestep_subsequence(50, K)
        assert len(ts) == K and ts[0] == 49 and ts[-1] == 0 and all(a > b for a, b in zip(ts, ts[1:]))
        assert ts == [math.floor(49 * (K - 1 - i) / (K - 1) + 0.5) for i in range(K)]
    for bad in (0, 51, 2.0):
        with pytest.raises(ValueError, match="steps"):
            timestep_subsequence(50, bad)


# ---- samplers --------------------------------------------------------------------------------------

def noisy(x0, eps, t):
    return math.sqrt(SCHED["alpha_bar"][t]) * x0 + math.sqrt(1 - SCHED["alpha_bar"][t]) * eps


ORACLE_RUNS = [(sample_ddpm, {}), (sample_ddim, {"steps": 10}), (sample_ddim, {"steps": 50, "eta": 1.0}),
               (sample_dpmpp_2m, {"steps": 10}), (sample_dpmpp_2m, {"steps": 20})]


@pytest.mark.parametrize("sampler, kw", ORACLE_RUNS)
def test_oracle_lands_on_x0(sampler, kw):
    """A perfect denoiser (returns the true x0): every sampler ends on x0; the deterministic ones also
    stay on the forward trajectory sqrt(ab) x0 + sqrt(1 - ab) eps of the starting noise."""
    rng = GaussianRNG(5)
    x0 = rng.normal((3, 8, 22, 4)).astype(np.float64) * 0.7 + 0.2
    eps = rng.normal(x0.shape).astype(np.float64)
    seen = []
    deterministic = kw.get("eta", 0.0) == 0.0 and sampler is not sample_ddpm
    out = sampler(lambda x, t: x0, noisy(x0, eps, 49), SCHED, noise_fn=rng.normal, disable=True,
                  callback=lambda d: seen.append(np.abs(d["x"] - noisy(x0, eps, d["t"])).max()), **kw)
    assert np.abs(out - x0).max() < 1e-12
    if deterministic:
        assert max(seen) < 1e-9


def gaussian_denoiser(mu: float, sd: float):
    """E[x0 | x_t] for data x0 ~ N(mu, sd^2) elementwise: the exact x0 prediction."""
    def fn(x, t_batch):
        ab = SCHED["alpha_bar"][int(t_batch[0])]
        return mu + sd**2 * math.sqrt(ab) / (ab * sd**2 + 1 - ab) * (x - math.sqrt(ab) * mu)
    return fn


def test_ode_samplers_converge_and_dpm_beats_ddim():
    """For Gaussian data the probability-flow ODE is solved exactly by keeping
    z = (x_t - sqrt(ab) mu) / sqrt(ab sd^2 + 1 - ab) constant. Error of the state entering the last
    step (t = 0) against that solution: DDIM is first order, DPM-Solver++ 2M much better."""
    mu, sd = 0.3, 0.5
    x = GaussianRNG(8).normal((500, 8)).astype(np.float64)
    ab = SCHED["alpha_bar"]
    z = (x - math.sqrt(ab[49]) * mu) / math.sqrt(ab[49] * sd**2 + 1 - ab[49])
    exact = math.sqrt(ab[0]) * mu + math.sqrt(ab[0] * sd**2 + 1 - ab[0]) * z
    err = {}
    for name, sampler in (("ddim", sample_ddim), ("dpm", sample_dpmpp_2m)):
        for K in (10, 20, 50):
            last = {}
            sampler(gaussian_denoiser(mu, sd), x, SCHED, steps=K, disable=True, callback=lambda d: last.update(x=d["x"]))
            err[name, K] = np.abs(last["x"] - exact).max()
    assert err["ddim", 10] > err["ddim", 20] > err["ddim", 50]
    assert err["dpm", 10] > err["dpm", 20] > err["dpm", 50]
    for K in (10, 20, 50):
        assert err["dpm", K] < 0.7 * err["ddim", K]
    assert err["dpm", 50] < err["ddim", 50] / 4 and err["dpm", 50] < 0.015


def test_ddpm_distribution_and_ddim_eta1_equals_ddpm():
    """DDPM on Gaussian data: the sample variance follows the chain's own closed form
    v_{t-1} = (coef1 k_t + coef2)^2 v_t + posterior variance; DDIM(K = T, eta = 1) with the same noise
    is the same chain."""
    mu, sd = 0.3, 0.5
    x = GaussianRNG(9).normal((4000, 8)).astype(np.float64)
    v = 1.0
    for t in range(49, -1, -1):
        ab = SCHED["alpha_bar"][t]
        k = sd**2 * math.sqrt(ab) / (ab * sd**2 + 1 - ab)
        v = (SCHED["posterior_mean_coef1"][t] * k + SCHED["posterior_mean_coef2"][t]) ** 2 * v + SCHED["posterior_variance"][t]
    out = sample_ddpm(gaussian_denoiser(mu, sd), x, SCHED, noise_fn=GaussianRNG(10).normal, disable=True)
    n = out.size
    assert out.mean() == pytest.approx(mu, abs=4 * sd / math.sqrt(n))
    assert out.std() == pytest.approx(math.sqrt(v), rel=0.02)
    assert 0.9 * sd < math.sqrt(v) < sd  # fixed-small variance at T = 50 is a little narrow
    same = sample_ddim(gaussian_denoiser(mu, sd), x, SCHED, steps=50, eta=1.0, noise_fn=GaussianRNG(10).normal, disable=True)
    assert np.allclose(same, out, rtol=1e-9, atol=1e-11)


def test_stochastic_samplers_need_noise_and_deterministic_ones_do_not_draw():
    x = np.zeros((1, 4, 2))
    with pytest.raises(ValueError, match="noise_fn"):
        sample_ddpm(lambda x, t: x, x, SCHED, disable=True)
    with pytest.raises(ValueError, match="noise_fn"):
        sample_ddim(lambda x, t: x, x, SCHED, steps=5, eta=0.5, disable=True)
    with pytest.raises(ValueError, match="all T = 50 steps"):
        sample_ddpm(lambda x, t: x, x, SCHED, steps=10, noise_fn=GaussianRNG(0).normal, disable=True)

    def forbidden(shape):
        raise AssertionError("drew noise")

    for sampler in (sample_ddim, sample_dpmpp_2m):
        a = sampler(gaussian_denoiser(0.1, 0.5), x + 1, SCHED, steps=7, noise_fn=forbidden, disable=True)
        b = sampler(gaussian_denoiser(0.1, 0.5), x + 1, SCHED, steps=7, disable=True)
        assert np.array_equal(a, b)


def test_ddpm_noise_draw_order():
    """DDPM draws x-shaped noise once per step with t > 0 (49 draws for T = 50)."""
    calls = []
    rng = GaussianRNG(2)
    sample_ddpm(lambda x, t: x * 0.5, rng.normal((1, 4, 3)).astype(np.float64), SCHED,
                noise_fn=lambda s: calls.append(s) or rng.normal(s), disable=True)
    assert calls == [(1, 4, 3)] * 49 and rng.counter == 50 * 6


@pytest.mark.parametrize("sampler, kw, K", [(sample_ddpm, {}, 50), (sample_ddim, {"steps": 12}, 12),
                                            (sample_dpmpp_2m, {"steps": 10}, 10)])
def test_callback_keys_and_frame_mask(sampler, kw, K):
    """Callback once per step with {i, t, x, denoised, alpha}; padded frames stay exactly 0 even when the
    model writes garbage there."""
    rng = GaussianRNG(4)
    mask = np.ones((2, 6), dtype=bool)
    mask[0, 4:] = False
    alpha = np.full((2, 3, 22, 3), 1 / 3)

    def model_fn(x, t):
        return {"x0": np.tanh(x) + 5.0, "alpha": alpha}

    seen = []
    out = sampler(model_fn, rng.normal((2, 6, 22, 4)).astype(np.float64), SCHED, frame_mask=mask,
                  noise_fn=rng.normal, disable=True, callback=seen.append, **kw)
    assert [d["i"] for d in seen] == list(range(K))
    assert [d["t"] for d in seen] == timestep_subsequence(T, K)
    assert all(set(d) == {"i", "t", "x", "denoised", "alpha"} and d["alpha"] is alpha for d in seen)
    for arr in [out] + [d[k] for d in seen for k in ("x", "denoised")]:
        assert np.all(arr[0, 4:] == 0) and np.all(arr[1] != 0) and np.all(arr[0, :4] != 0)
    with pytest.raises(ValueError, match="frame_mask"):
        sampler(model_fn, np.zeros((2, 6, 22, 4)), SCHED, frame_mask=mask[:, :5], noise_fn=rng.normal, disable=True, **kw)


def test_torch_and_numpy_paths_agree():
    def fake(x, t):
        return 1.5 * (x * 0.8).tanh() - 0.2 if torch.is_tensor(x) else 1.5 * np.tanh(x * 0.8) - 0.2

    x = GaussianRNG(6).normal((2, 6, 22, 4)).astype(np.float64)
    for sampler, kw in ORACLE_RUNS:
        a = sampler(fake, x, SCHED, noise_fn=GaussianRNG(7).normal, disable=True, **kw)
        b = sampler(fake, torch.from_numpy(x), SCHED, noise_fn=GaussianRNG(7).normal, disable=True, **kw)
        assert torch.is_tensor(b) and b.dtype == torch.float64
        assert np.allclose(a, b.numpy(), rtol=1e-12, atol=1e-12)


# ---- inpainting (edits) -----------------------------------------------------------------------------

INPAINT_SAMPLERS = [(sample_ddpm, {}), (sample_ddim, {"steps": 10, "eta": 1.0}), (sample_dpmpp_2m, {"steps": 8})]


def _known_case(shape=(2, 6, 22, 4)):
    known = GaussianRNG(11).normal(shape).astype(np.float64)
    known_mask = np.zeros(shape, bool)
    known_mask[0, :2] = True            # a kept time range
    known_mask[1, :, [0, 3]] = True     # kept joint rows
    return known, known_mask


@pytest.mark.parametrize("sampler, kw", INPAINT_SAMPLERS)
def test_inpainting_keeps_the_known_part_exactly_and_follows_q_at_each_step(sampler, kw):
    """The output's known part is x0_known bit for bit; at every step the known part of the state
    entering it is sqrt(ab) x0_known + sqrt(1 - ab) eps with eps the step's first draw; padded frames
    stay 0 even where the mask says known."""
    known, known_mask = _known_case()
    frame_mask = np.ones((2, 6), bool)
    frame_mask[1, 4:] = False
    rng = GaussianRNG(5)
    draws = []
    seen = []
    out = sampler(lambda x, t: np.tanh(x) + 0.5, rng.normal(known.shape).astype(np.float64), SCHED,
                  noise_fn=lambda s: draws.append(rng.normal(s)) or draws[-1], disable=True, callback=seen.append,
                  frame_mask=frame_mask, known=known, known_mask=known_mask, **kw)
    kept = known_mask & frame_mask[:, :, None, None]
    assert np.array_equal(out[kept], known[kept]) and not out[1, 4:].any()
    assert not np.array_equal(out[~known_mask], np.zeros_like(out[~known_mask]))
    per_step = 1 if sampler is sample_dpmpp_2m else 2          # inpainting draw, then the sampler's
    for d in seen[:-1]:
        eps = draws[per_step * d["i"]]
        noisy = SCHED["sqrt_alpha_bar"][d["t"]] * known + SCHED["sqrt_one_minus_alpha_bar"][d["t"]] * eps
        np.testing.assert_allclose(d["x"][kept], noisy[kept], rtol=0, atol=1e-12)
        assert np.array_equal(d["denoised"][kept], known[kept])


def test_inpainting_with_nothing_known_is_the_plain_deterministic_sampler_and_checks_its_arguments():
    x = GaussianRNG(6).normal((1, 4, 22, 4)).astype(np.float64)
    zero = np.zeros(x.shape, bool)
    plain = sample_dpmpp_2m(lambda x, t: np.tanh(x), x, SCHED, steps=6, disable=True)
    edited = sample_dpmpp_2m(lambda x, t: np.tanh(x), x, SCHED, steps=6, disable=True,
                             noise_fn=GaussianRNG(1).normal, known=np.ones(x.shape), known_mask=zero)
    np.testing.assert_array_equal(plain, edited)
    with pytest.raises(ValueError, match="both known"):
        sample_dpmpp_2m(lambda x, t: x, x, SCHED, steps=3, disable=True, known=x)
    with pytest.raises(ValueError, match="shape of x"):
        sample_dpmpp_2m(lambda x, t: x, x, SCHED, steps=3, disable=True, noise_fn=GaussianRNG(1).normal,
                        known=x[:, :2], known_mask=zero[:, :2])
    with pytest.raises(ValueError, match="pass noise_fn"):
        sample_dpmpp_2m(lambda x, t: x, x, SCHED, steps=3, disable=True, known=x, known_mask=zero)


def test_sample_guided_pads_the_known_values_and_keeps_them():
    def denoise(inputs):
        return 0.9 * inputs["x_t"], np.zeros((inputs["x_t"].shape[0], 1, 1, 22, 3), np.float32)

    B, L, C = 1, 3, 4
    args = (np.ones((B, L, C), np.float32), np.ones((B, L), bool), np.ones((B, C), np.float32), [10], 14, SCHED)
    known = GaussianRNG(2).normal((1, 10, 22, 12)).astype(np.float64)
    known_mask = np.zeros(known.shape, bool)
    known_mask[0, 6:] = True
    out = sample_guided(denoise, *args, "dpm", 5, 2.0, seed=3, known=known, known_mask=known_mask)
    assert out.shape == (1, 14, 22, 12)
    np.testing.assert_array_equal(out[0, 6:10], known[0, 6:])
    assert not out[0, 10:].any()
    with pytest.raises(ValueError, match="known_mask must be"):
        sample_guided(denoise, *args, "dpm", 5, 2.0, seed=3, known=known, known_mask=known_mask[:, :, :4])


# ---- classifier-free guidance through the bundle's denoiser call (diffusion/guided.py) ------------------------------------------------------

def test_guided_model_fn_one_denoiser_call_on_prompts_and_null_text():
    calls = []

    def denoise(inputs):          # a fake bundle denoiser: x0 = 0.5 x + sum(sentence) + 0.3
        calls.append({k: v.copy() for k, v in inputs.items()})
        shift = inputs["sentence"].sum(-1)[:, None, None, None]
        alpha = np.repeat(inputs["sentence"][:, None, :1, None, None], 22, axis=3).repeat(3, axis=4)
        return 0.5 * inputs["x_t"] + shift + 0.3, alpha

    B, L, C = 2, 5, 4
    words, word_mask = np.ones((B, L, C), np.float32), np.ones((B, L), bool)
    sentence = np.array([[1.0, 0, 0, 0], [2.0, 0, 0, 0]], np.float32)
    frame_mask = np.ones((B, 6), bool)
    fn = guided_model_fn(denoise, words, word_mask, sentence, frame_mask, 4.0)
    x = GaussianRNG(1).normal((B, 6, 22, 4)).astype(np.float64)
    out = fn(x, np.full(B, 30))
    assert len(calls) == 1
    c = calls[0]
    assert c["x_t"].shape == (2 * B, 6, 22, 4) and c["x_t"].dtype == np.float32 and c["t"].tolist() == [30] * 4
    assert c["sentence"][:, 0].tolist() == [1.0, 2.0, 0.0, 0.0] and c["t"].dtype == np.int64
    assert not c["words"][B:].any() and c["word_mask"][B:].tolist() == [[True] + [False] * (L - 1)] * B  # the null text
    xf = x.astype(np.float32).astype(np.float64)
    cond = 0.5 * xf + np.array([1.0, 2.0])[:, None, None, None] + 0.3
    uncond = 0.5 * xf + 0.3
    assert out["x0"].dtype == np.float64
    np.testing.assert_allclose(out["x0"], uncond + 4.0 * (cond - uncond), atol=1e-5)
    assert out["alpha"].shape == (B, 1, 1, 22, 3) and (out["alpha"][1] == 2.0).all()
    seen = []
    sample_dpmpp_2m(fn, x, SCHED, steps=4, disable=True, callback=seen.append)
    assert len(calls) == 5 and all("alpha" in d for d in seen)


def test_sample_guided_is_seeded_and_masks_each_rows_padding():
    def denoise(inputs):
        return 0.9 * inputs["x_t"], np.zeros((inputs["x_t"].shape[0], 1, 1, 22, 3), np.float32)

    B, L, C = 2, 3, 4
    args = (np.ones((B, L, C), np.float32), np.ones((B, L), bool), np.ones((B, C), np.float32), [10, 17], 14, SCHED)
    a = sample_guided(denoise, *args, "ddpm", 50, 2.0, seed=3)
    b = sample_guided(denoise, *args, "ddpm", 50, 2.0, seed=3)
    assert a.shape == (B, 28, 22, 12)                       # 17 frames -> the next multiple of 14
    np.testing.assert_array_equal(a, b)
    assert not a[0, 10:].any() and not a[1, 17:].any() and a[0, :10].any()
    assert not np.array_equal(a, sample_guided(denoise, *args, "ddpm", 50, 2.0, seed=4))


# ---- golden files ----------------------------------------------------------------------------------

def _golden_module():
    from tricmotion.goldens import samplers

    return samplers


def _assert_same(a, b, path="$"):
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{path}: keys differ"
        for k in a:
            _assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: lengths differ"
        if a and all(isinstance(v, float) for v in a):
            assert np.allclose(a, b, rtol=1e-10, atol=1e-13), f"{path}: values drifted"
        else:
            for i, (u, v) in enumerate(zip(a, b)):
                _assert_same(u, v, f"{path}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float) and math.isclose(a, b, rel_tol=1e-10, abs_tol=1e-13), f"{path}: {a} != {b}"
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"


def test_golden_files_are_current():
    mod = _golden_module()
    files = mod.golden_files()
    assert set(files) == {"schedule.json", "rng.json", "samplers.json", "inpainting.json"}
    total = 0
    for name, obj in files.items():
        path = mod.GOLDEN_DIR / name
        assert path.exists(), f"{path} missing: run python -m tricmotion.goldens samplers"
        text = path.read_text()
        total += len(text)
        _assert_same(json.loads(mod.dumps(obj)), json.loads(text), name)
    assert total < 2_000_000
