"""The model issue's machinery: label-balanced sampling, training from a file (init and resume from a
committed checkpoint), stable bones (fit_bones, FK of the rotations), kinematic plausibility, the
per-label metrics and the action checks; and the committed training state itself."""

import numpy as np
import pytest
import torch

from tricmotion.evaluator import checks, kinematics, metrics
from tricmotion.motion import (LEGS, SWING_CLEARANCE, bone_lengths, features_to_joints, features_to_joints_fk, fit_bones,
                               foot_contacts, lock_feet, plant_feet, planted, target_bone_lengths)
from tricmotion.paths import FIXTURES
from tricmotion import checkpoint as ckpt
from tricmotion.train.sampler import batch_indices, label_shares, label_weights

from test_train import env, tiny_config  # noqa: F401  (the module's tiny dataset fixture)

HML = FIXTURES / "humanml3d"


# ---- balanced sampling ---------------------------------------------------------------------------

def test_label_weights_give_each_label_n_to_the_tau():
    labels = ["big"] * 90 + ["mid"] * 9 + ["one"]
    for tau in (0.0, 0.5, 1.0):
        share = label_shares(labels, tau)
        expect = {k: n ** tau for k, n in (("big", 90), ("mid", 9), ("one", 1))}
        total = sum(expect.values())
        for k in expect:
            assert share[k] == pytest.approx(expect[k] / total)
    w = label_weights(labels, 0.0)
    assert np.allclose(w[:90], w[0]) and w[-1] == pytest.approx(1 / 3)
    with pytest.raises(ValueError, match="group_tau"):
        label_weights(labels, 1.5)


def test_balanced_batches_are_a_pure_function_of_the_step_and_favour_small_labels():
    labels = np.array(["big"] * 900 + ["small"] * 10)
    lengths = np.random.default_rng(0).integers(20, 196, size=len(labels))
    w = label_weights(labels, 0.0)
    drawn = np.concatenate([batch_indices(len(labels), 32, k, 7, lengths=lengths, window=4, weights=w)
                            for k in range(64)])
    assert np.array_equal(drawn[:32], batch_indices(len(labels), 32, 0, 7, lengths=lengths, window=4, weights=w))
    small = (labels[drawn] == "small").mean()
    assert 0.4 < small < 0.6                     # tau 0: half the draws, from 1% of the clips
    plain = np.concatenate([batch_indices(len(labels), 32, k, 7, lengths=lengths, window=4) for k in range(64)])
    assert (labels[plain] == "small").mean() < 0.05
    # within a window the batches are still sorted by length
    window = [batch_indices(len(labels), 32, k, 7, lengths=lengths, window=4, weights=w) for k in range(4)]
    assert sorted(np.ptp(lengths[b]) for b in window)[0] < np.ptp(lengths)
    with pytest.raises(ValueError, match="weights must have shape"):
        batch_indices(len(labels), 32, 0, 7, weights=w[:-1])


def test_clip_action_is_source_and_content(env):  # noqa: F811
    from tricmotion.data.dataset import Clip
    bandai = Clip("x", np.zeros((30, 263), np.float32), ["c"], "bandai/walk/happy",
                  {"source": "bandai", "content": "walk", "style": "happy"})
    assert bandai.action == "bandai/walk"
    assert Clip("y", np.zeros((30, 263), np.float32), ["c"], "clip7", {}).action == "clip7"


def test_config_checks_group_tau_and_init():
    from tricmotion.config import TrainConfig
    assert TrainConfig(group_tau=0.5).group_tau == 0.5
    for bad in (-0.1, 1.2, True, "0.5"):
        with pytest.raises(ValueError, match="group_tau"):
            TrainConfig(group_tau=bad)
    with pytest.raises(ValueError, match="init"):
        TrainConfig(init="  ")


# ---- training from a file ------------------------------------------------------------------------

def test_init_starts_a_new_run_from_the_weights_and_resume_from_a_path_continues_exactly(env, tmp_path):  # noqa: F811
    from tricmotion.train.loop import train
    cfg = tiny_config(env["data"], steps=4, batch_size=4, checkpoint_every=2, keep_checkpoints=5, group_tau=0.5)
    train(cfg, tmp_path / "a", progress=False)
    a2 = ckpt.checkpoint_path(tmp_path / "a", 2)
    a4 = ckpt.load_checkpoint(ckpt.checkpoint_path(tmp_path / "a", 4))

    # resume from the step-2 file into another folder: the same weights at step 4 as the straight run
    train(cfg, tmp_path / "b", resume=str(a2), progress=False)
    b4 = ckpt.load_checkpoint(ckpt.latest_checkpoint(tmp_path / "b"))
    assert b4["step"] == 4
    for k, v in a4["model"].items():
        assert torch.equal(b4["model"][k], v), k

    # init: a new run (step 0 of its own schedule) from the step-4 weights
    init = cfg.with_changes("train", steps=1, init=str(ckpt.checkpoint_path(tmp_path / "a", 4)))
    summary = train(init, tmp_path / "c", progress=False)
    assert summary["steps_run"] == 1
    c1 = ckpt.load_checkpoint(ckpt.latest_checkpoint(tmp_path / "c"))
    assert c1["step"] == 1
    moved = max(float((c1["model"][k] - v).abs().max()) for k, v in a4["model"].items() if v.is_floating_point())
    assert 0 < moved < 0.05                      # one small step away from the init, not a fresh model
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        train(cfg, tmp_path / "d", resume=str(tmp_path / "missing.pt"), progress=False)


def test_until_ends_a_leg_early_and_the_schedule_keeps_its_planned_end(env, tmp_path):  # noqa: F811
    from tricmotion.train.loop import WarmupSchedule, train
    cfg = tiny_config(env["data"], steps=6, batch_size=4, checkpoint_every=4, warmup_steps=1, lr_schedule="cosine")
    leg = train(cfg, tmp_path / "run", progress=False, until=2)
    assert (leg["step"], leg["steps_run"], leg["planned_steps"]) == (2, 2, 6)
    assert [s for s, _ in ckpt.list_checkpoints(tmp_path / "run")] == [2]
    rest = train(cfg, tmp_path / "run", resume=True, progress=False)
    assert rest["step"] == 6 and rest["steps_run"] == 4
    rows = (tmp_path / "run" / "log.csv").read_text().strip().splitlines()
    lr = {int(r.split(",")[0]): float(r.split(",")[rows[0].split(",").index("lr")]) for r in rows[1:]}
    expected = WarmupSchedule(1, 6, "cosine", cfg.train.min_lr_ratio)
    assert lr[2] == pytest.approx(cfg.train.lr * expected(1), rel=1e-5)   # the 6-step cosine, not a 2-step one
    with pytest.raises(ValueError, match="--until"):
        train(cfg, tmp_path / "run2", progress=False, until=7)


# ---- stable bones --------------------------------------------------------------------------------

def _gt_joints():
    return np.load(HML / "new_joints" / "000000.npy").astype(np.float64)[:40]


def test_fit_bones_gives_the_skeletons_bone_lengths_and_keeps_directions():
    rng = np.random.default_rng(0)
    joints = _gt_joints() + rng.normal(scale=0.03, size=(40, 22, 3))      # wandering bones
    fitted = fit_bones(joints).astype(np.float64)
    assert np.allclose(bone_lengths(fitted)[:, 1:], target_bone_lengths()[1:], atol=1e-5)
    assert np.allclose(fitted[:, 0], joints[:, 0], atol=1e-6)            # the root stays
    from tricmotion.skeleton import PARENTS
    v, w = joints[:, 1:] - joints[:, PARENTS[1:]], fitted[:, 1:] - fitted[:, PARENTS[1:]]
    cos = (v * w).sum(-1) / np.linalg.norm(v, axis=-1) / np.linalg.norm(w, axis=-1)
    assert cos.min() > 1 - 1e-6                                           # every bone keeps its direction
    assert np.abs(fit_bones(_gt_joints()) - _gt_joints()).max() < 2e-4    # GT is already on the skeleton
    joints[3, 5] = joints[3, 2]                                           # a zero-length bone
    assert np.isfinite(fit_bones(joints)).all()
    with pytest.raises(ValueError, match="offsets"):
        fit_bones(joints, np.zeros((21, 3)))


def test_fk_of_the_rotation_features_reproduces_gt_joints():
    feats = np.load(HML / "new_joint_vecs" / "000000.npy")
    assert np.abs(features_to_joints_fk(feats) - features_to_joints(feats)).max() < 1e-4
    assert np.allclose(bone_lengths(features_to_joints_fk(feats).astype(np.float64))[:, 1:],
                       target_bone_lengths()[1:], atol=1e-5)


# ---- kinematics ----------------------------------------------------------------------------------

def test_kinematic_metrics_on_motions_made_to_have_them():
    still = np.repeat(fit_bones(_gt_joints())[:1], 30, axis=0).astype(np.float64)
    still[..., 1] -= still[..., 1].min()                                  # toes on the floor
    m = kinematics.clip_metrics(still)
    assert m["foot_skate"] == 0 and m["penetration"] == 0 and m["drift"] == 0 and m["bone_cv"] < 1e-6
    sliding = still + np.arange(30)[:, None, None] * np.array([0.05, 0.0, 0.0])   # 5 cm a frame, feet down
    assert kinematics.foot_skate(sliding) == 1.0
    assert kinematics.drift(sliding) == pytest.approx(29 * 0.05)
    sunk = still - np.array([0.0, 0.1, 0.0])
    assert kinematics.penetration(sunk) == pytest.approx(0.1)
    hover = still + np.array([0.0, 0.25, 0.0])
    assert kinematics.floating(hover) == pytest.approx(0.25 - kinematics.CONTACT_HEIGHT, abs=1e-6)
    stretchy = still.copy()
    stretchy[::2, 21] += 0.1                                              # a wrist that jumps every other frame
    assert kinematics.bone_cv(stretchy) > 5e-4                           # one bone of 21 varies ~2%
    out = kinematics.plausibility([still, sliding], in_place=[True, False])
    assert out["drift_in_place_median"] == 0 and out["in_place_clips"] == 1


# ---- planted feet --------------------------------------------------------------------------------

def test_plant_feet_stops_a_gliding_body_and_keeps_its_poses():
    still = np.repeat(fit_bones(_gt_joints())[:1], 30, axis=0).astype(np.float64)
    still[..., 1] -= still[..., 1].min()
    gliding = still + np.arange(30)[:, None, None] * np.array([0.05, 0.0, 0.03])   # both feet down, sliding
    planted = plant_feet(gliding, np.ones((30, 4), bool))
    assert kinematics.foot_skate(planted) == 0 and kinematics.drift(planted) < 1e-5
    assert np.allclose(planted - planted[:, :1], gliding - gliding[:, :1], atol=1e-5)   # the poses stay
    assert np.allclose(planted[0], gliding[0])                                          # frame 0 stays
    assert np.allclose(planted[..., 1], gliding[..., 1])                                # heights stay
    # no contact, or one foot only (a step): the model's path stays
    assert np.allclose(plant_feet(gliding, np.zeros((30, 4), bool)), gliding)
    one = np.zeros((30, 4), bool)
    one[:, :2] = True                                                                   # the left foot only
    assert np.allclose(plant_feet(gliding, one), gliding)
    # one joint of each foot down (left toe, right ankle): their mean slide is zero, the body follows
    two = np.zeros((30, 4), bool)
    two[:, [1, 2]] = True
    apart = gliding.copy()
    apart[:, 10, 0] += 0.02 * np.arange(30)                                            # the left toe slides more
    out = plant_feet(apart, two)
    assert np.abs(np.diff(out[:, [10, 8]][:, :, [0, 2]].mean(1), axis=0)).max() < 1e-5
    with pytest.raises(ValueError, match="contacts must be"):
        plant_feet(gliding, np.ones((30, 3), bool))


def test_foot_contacts_need_the_model_and_the_floor():
    feats = np.load(HML / "new_joint_vecs" / "000000.npy").astype(np.float64)
    joints = fit_bones(features_to_joints(feats))
    got = foot_contacts(feats, joints)
    assert got.shape == (len(feats), 4) and got.any()
    assert not (got & ~(feats[:, -4:] > 0.5)).any()                   # never where the model says no contact
    lifted = joints.copy()
    lifted[:, 10, 1] += np.where(np.arange(len(feats)) % 2 == 0, 0.3, 0.0)   # the left toe 30 cm up every other frame
    assert not foot_contacts(feats, lifted)[::2, 1].any()
    assert (foot_contacts(feats, lifted)[1::2] == got[1::2]).all()           # frame by frame
    assert (foot_contacts(feats[:50], joints[:50]) == got[:50]).all()         # a longer clip changes no frame's


def test_plant_feet_keeps_real_motion_nearly_as_it_is():
    """Real clips move little (their contacts slide little: 000000's feet do slide, its GT skating is
    0.15), and slide less; on the test split a clip keeps 95% of its distance (docs/design.md)."""
    for name in sorted((HML / "new_joint_vecs").glob("*.npy")):
        feats = np.load(name).astype(np.float64)
        joints = fit_bones(features_to_joints(feats))
        planted = plant_feet(joints, foot_contacts(feats, joints))
        path = np.linalg.norm(np.diff(joints[:, 0, [0, 2]], axis=0), axis=-1).sum()
        assert np.abs(planted - joints).max() < 0.25 * path, name.name
        assert kinematics.foot_skate(planted) <= kinematics.foot_skate(joints) + 1e-9


# ---- locked feet ---------------------------------------------------------------------------------

def _standing(frames: int) -> np.ndarray:
    still = np.repeat(fit_bones(_gt_joints())[:1], frames, axis=0).astype(np.float64)
    still[..., 1] -= still[..., 1].min()
    return still


def _leg_lengths(joints: np.ndarray) -> np.ndarray:
    return np.stack([np.linalg.norm(joints[:, a] - joints[:, b], axis=-1)
                     for hip, knee, ankle, toe in LEGS for a, b in ((hip, knee), (knee, ankle), (ankle, toe))], -1)


def test_lock_feet_holds_a_standing_foot_where_it_landed_and_keeps_the_bones():
    body = _standing(20)
    sliding = body.copy()
    sliding[:, [7, 10], 2] += 0.01 * np.arange(20)[:, None]       # the left foot slides 1 cm a frame, forward
    contacts = np.zeros((20, 4), bool)
    contacts[:, 1] = True                                          # the model marks the left toe down throughout
    out = lock_feet(sliding, contacts).astype(np.float64)
    assert np.abs(out[:, 10, [0, 2]] - sliding[0, 10, [0, 2]]).max() < 1e-5  # the toe stays where it landed
    assert kinematics.foot_skate(out) == 0
    assert np.allclose(_leg_lengths(out), _leg_lengths(sliding), atol=1e-5)   # thigh, shin and foot keep their lengths
    others = [j for j in range(22) if j not in (4, 7, 10)]
    assert np.allclose(out[:, others], sliding[:, others], atol=1e-6)       # hips, body, arms, the other leg stay
    # nothing to lock (a still body): unchanged
    assert np.allclose(lock_feet(body, np.ones((20, 4), bool)), body, atol=1e-5)
    # an edit's kept frames (0-7) stay exactly; the stance running on holds the toe where frame 7 has it
    keep = np.arange(20) < 8
    edited = lock_feet(sliding, contacts, keep).astype(np.float64)
    assert np.array_equal(edited[:8], sliding[:8].astype(np.float32).astype(np.float64))
    assert np.abs(edited[8:, 10, [0, 2]] - sliding[7, 10, [0, 2]]).max() < 1e-5
    with pytest.raises(ValueError, match="keep must be"):
        lock_feet(body, np.ones((20, 4), bool), np.ones(19, bool))
    with pytest.raises(ValueError, match="contacts must be"):
        lock_feet(body, np.ones((20, 3), bool))


def test_lock_feet_lifts_a_shuffling_swing_and_eases_the_foot_back_to_its_path():
    body = _standing(30)
    walk = body.copy()
    walk[10:20, [7, 10], 2] += 0.05 * np.arange(1, 11)[:, None]    # frames 10-19: the left foot shuffles forward, low (5 cm a frame: no contact by the data rule)
    walk[20:, [7, 10], 2] += 0.5
    walk[:, [7, 10], 1] -= 0.01                                    # and its toe dips 1 cm under the floor
    contacts = np.zeros((30, 4), bool)
    contacts[:10, 1] = contacts[20:, 1] = True                     # down, a 10-frame swing, down again
    out = lock_feet(walk, contacts).astype(np.float64)
    toe = out[:, 10]
    assert toe[:, 1].min() >= -1e-6                                # no toe under the floor
    assert toe[14:16, 1].min() > 0.9 * SWING_CLEARANCE              # mid-swing clears the floor
    assert np.abs(toe[20:, [0, 2]] - walk[20, 10, [0, 2]]).max() < 1e-5   # lands where the model put it, and stays
    assert np.allclose(_leg_lengths(out), _leg_lengths(walk), atol=1e-5)


def test_lock_feet_keeps_real_motion_nearly_as_it_is_and_is_local():
    """GT clips' standing feet slide little, so locking moves them little (on the test split 1.6 mm
    on average, docs/design.md); a frame's result depends
    on its own stance or swing (and the one before), so a longer clip changes none of the frames
    that lie a stance before its end."""
    for name in sorted((HML / "new_joint_vecs").glob("*.npy")):
        feats = np.load(name).astype(np.float64)
        joints = fit_bones(features_to_joints(feats))
        before = plant_feet(joints, foot_contacts(feats, joints))
        after = planted(feats, joints)
        moved = np.linalg.norm(after - before, axis=-1)        # these two clips' feet slide (GT skating 0.10, 0.15)
        assert moved.mean() < 0.02 and moved.max() < 0.15, name.name
        assert kinematics.foot_skate(after) <= kinematics.foot_skate(before) + 1e-9
        short = planted(feats[:60], joints[:60])
        assert np.allclose(short[:30], after[:30], atol=1e-5), name.name


# ---- per-label metrics ---------------------------------------------------------------------------

def test_per_label_top1_and_macro_mean():
    from tricmotion.evaluator.protocol import score_set
    rng = np.random.default_rng(0)
    n = 320
    text = rng.normal(size=(n, 8))
    motion = text + rng.normal(scale=0.01, size=(n, 8))                  # every motion finds its text
    actions = ["big"] * 300 + ["small"] * 20
    motion[300:] = rng.normal(size=(20, 8)) * 5                          # ... but the small label's
    groups = [f"g{i}" for i in range(n)]
    stats = metrics.activation_statistics(rng.normal(size=(200, 8)))
    s = score_set(motion, text, groups, [f"c{i}" for i in range(n)], stats, np.random.default_rng(1),
                  actions=actions, reference=(rng.normal(size=(n, 8)), actions))
    assert s["label_top1:big"] == 1.0 and s["label_top1:small"] < 0.5
    assert s["macro_top1"] == pytest.approx((s["label_top1:big"] + s["label_top1:small"]) / 2)
    assert s["macro_top1"] < s["top1"]                                    # the big label no longer hides it
    assert s["fid_balanced"] > 0


# ---- action checks -------------------------------------------------------------------------------

def _walker(speed: float, frames: int = 60) -> np.ndarray:
    j = fit_bones(_gt_joints())[:1].astype(np.float64).repeat(frames, axis=0)
    j[..., 1] -= j[..., 1].min()
    return j + (np.arange(frames) / 20 * speed)[:, None, None] * np.array([0.0, 0.0, 1.0])


def test_describe_reads_what_a_person_would():
    d = checks.describe(_walker(1.2))
    assert d["forward_speed"] == pytest.approx(1.2, abs=1e-6) and abs(d["side_speed"]) < 1e-6
    assert abs(d["turn"]) < 1e-6 and d["pelvis_drop"] == pytest.approx(0, abs=1e-9)
    back = checks.describe(_walker(-0.8))
    assert back["forward_speed"] == pytest.approx(-0.8, abs=1e-6)


def test_calibrated_checks_pass_their_labels_gt_and_reject_the_others():
    rng = np.random.default_rng(0)
    walkers = [_walker(s) for s in rng.uniform(1.0, 1.5, 20)]
    standers = [_walker(s) for s in rng.uniform(-0.05, 0.05, 20)]
    found = checks.calibrate(walkers + standers, ["walk"] * 20 + ["stand"] * 20, [i % 2 == 0 for i in range(40)])
    assert found["walk"].gt_pass >= checks.MIN_GT_PASS and found["stand"].gt_pass >= checks.MIN_GT_PASS
    assert found["walk"].reject == 1.0 and found["stand"].reject == 1.0
    assert found["stand"].in_place and not found["walk"].in_place
    assert found["walk"].passes(checks.describe(_walker(1.25)))
    assert not found["walk"].passes(checks.describe(_walker(0.0)))
    assert found["walk"].failures(checks.describe(_walker(0.0)))


def test_committed_checks_and_prompts_cover_the_same_labels():
    table, version = checks.load_checks()
    prompts = checks.load_prompts()
    assert set(table) == set(prompts)
    assert all(len(p) >= 3 and len(set(p)) == len(p) for p in prompts.values())
    assert all(c.gt_pass >= checks.MIN_GT_PASS for c in table.values())
    assert version.startswith("tricmotion-data-")


@pytest.mark.fulldata
def test_check_prompts_are_not_training_captions(full_dataset):
    from tricmotion.data.dataset import load_split
    root = full_dataset
    captions = {c.lower().strip() for s in ("train", "val", "test") for clip in load_split(root, s).clips
                for c in clip.captions}
    prompts = [p for ps in checks.load_prompts().values() for p in ps]
    assert not [p for p in prompts if p.lower().strip() in captions]


@pytest.mark.fulldata
def test_caption_prompts_are_each_labels_own_training_captions(full_dataset):
    """`checks run --prompts captions` (the diagnostic): 3 captions per label, each one of that label's."""
    from tricmotion.commands.checks import caption_prompts, gt_clips
    table, _ = checks.load_checks(checks.CHECKS_FILE)
    got = caption_prompts(full_dataset, set(table))
    own: dict[str, set] = {}
    for clip, _split in gt_clips(full_dataset):
        own.setdefault(clip.action, set()).update(clip.captions)
    assert set(got) == set(table)
    assert all(len(set(ps)) == 3 and set(ps) <= own[label] for label, ps in got.items())


def test_bone_length_loss_is_zero_on_the_skeleton_and_grows_with_wandering_bones():
    from tricmotion.motion import features_to_2d
    from tricmotion.train.losses import bone_length_loss
    feats = np.load(HML / "new_joint_vecs" / "000000.npy")[:40]
    mean, std = (torch.from_numpy(np.load(HML / n).astype(np.float32)) for n in ("Mean.npy", "Std.npy"))
    x0 = torch.from_numpy(features_to_2d((feats - mean.numpy()) / std.numpy()))[None].float()   # (1,40,22,12)
    mask = torch.ones(1, 40, dtype=torch.bool)
    assert float(bone_length_loss(x0, mask, mean, std)) < 1e-6
    noisy = (x0 + 0.3 * torch.randn(x0.shape, generator=torch.Generator().manual_seed(0))).requires_grad_()
    loss = bone_length_loss(noisy, mask, mean, std)
    loss.backward()
    assert float(loss) > 1e-3 and noisy.grad.abs().sum() > 0
    mask[:, 20:] = False                                          # padded frames do not count
    assert float(bone_length_loss(torch.cat([x0[:, :20], noisy[:, 20:].detach()], 1), mask, mean, std)) < 1e-6


def test_foot_contact_loss_sees_planted_feet_that_slide():
    from tricmotion.motion import features_to_2d, joints_to_features
    from tricmotion.train.losses import foot_contact_loss
    mean, std = (torch.from_numpy(np.load(HML / n).astype(np.float32)) for n in ("Mean.npy", "Std.npy"))
    still = np.repeat(_gt_joints()[:1], 41, axis=0)                    # standing: every foot planted
    feats = joints_to_features(still)
    x0 = torch.from_numpy(features_to_2d((feats - mean.numpy()) / std.numpy()))[None].float()
    mask = torch.ones(1, 40, dtype=torch.bool)
    assert float(foot_contact_loss(x0, x0, mask, mean, std)) < 1e-6
    slide = feats.copy()
    slide[:, 1] = 0.02                                                  # the root (and the planted feet) glide 2 cm a frame
    x_slide = torch.from_numpy(features_to_2d((slide - mean.numpy()) / std.numpy()))[None].float().requires_grad_()
    loss = foot_contact_loss(x_slide, x0, mask, mean, std)              # x0's labels: planted
    assert float(loss) == pytest.approx(4.0, rel=1e-3)                  # (2 cm)^2
    loss.backward()
    assert x_slide.grad.abs().sum() > 0


def test_joint_velocity_loss_is_zero_on_x0_and_sees_a_seam_jump():
    from tricmotion.motion import features_to_2d, joints_to_features
    from tricmotion.train.losses import joint_velocity_loss
    mean, std = (torch.from_numpy(np.load(HML / n).astype(np.float32)) for n in ("Mean.npy", "Std.npy"))
    joints = _gt_joints()[:29]
    norm = lambda j: torch.from_numpy(features_to_2d((joints_to_features(j) - mean.numpy()) / std.numpy()))[None].float()  # noqa: E731
    x0 = norm(joints)
    mask = torch.ones(1, x0.shape[1], dtype=torch.bool)
    assert float(joint_velocity_loss(x0, x0, mask, mean, std)) < 1e-6
    jumped = joints.copy()
    jumped[14:, 20] += np.array([0.0, 0.05, 0.0])                     # the right wrist jumps 5 cm at frame 14
    x_hat = norm(jumped).requires_grad_()
    loss = joint_velocity_loss(x_hat, x0, mask, mean, std)
    # one frame pair of one of 22 joints moves 5 cm: 25 cm^2 / 22 joints / (frames - 1) pairs, about
    assert float(loss) == pytest.approx(25 / 22 / (x0.shape[1] - 1), rel=0.25)
    loss.backward()
    assert x_hat.grad.abs().sum() > 0
    mask[:, 14:] = False                                               # the jump past the clip's end is not counted
    assert float(joint_velocity_loss(x_hat, x0, mask, mean, std)) < 1e-3
