"""configs/ablations/ (issue 35, docs/ablations.md): every arm loads, trains from scratch at the demo
config's size on the same data, seed and number of steps, and differs from the full model only in
what its row of the paper's Tables 3 and 4 removes."""
import json

from tricmotion.config import RunConfig
from tricmotion.paths import REPO_ROOT

ABLATIONS = REPO_ROOT / "configs" / "ablations"
# arm -> the fields (section.key) in which it differs from full.json
EXPECTED = {
    "tme": {"model.domains", "model.ccmd_domains"},
    "tme-stm": {"model.domains", "model.ccmd_domains"},
    "tme-hfa": {"model.domains", "model.ccmd_domains"},
    "tme-stm-hfa-concat": {"model.fusion"},
    "full": set(),
    "no-ccmd": {"model.ccmd_domains", "train.lambda_fcf"},
    "no-fft": {"model.hfa_fft"},
    "no-joint": {"model.hfa_joint_branch"},
    "no-high-band": {"model.hfa_high_band"},
    "ccmd-temp": {"model.ccmd_domains"},
    "ccmd-temp-spa": {"model.ccmd_domains"},
    "fcf-last": {"train.fcf_weights"},
    "fcf-equal": {"train.fcf_weights"},
}


def test_every_arm_differs_from_the_full_model_only_in_its_row():
    full = RunConfig.load(ABLATIONS / "full.json").to_dict()
    assert sorted(p.stem for p in ABLATIONS.glob("*.json")) == sorted(EXPECTED)
    for name, fields in EXPECTED.items():
        arm = RunConfig.load(ABLATIONS / f"{name}.json").to_dict()
        diff = {f"{s}.{k}" for s in full for k in full[s] if full[s][k] != arm[s][k]}
        assert diff == fields, name


def test_the_arms_train_from_scratch_at_the_demo_size():
    demo = json.loads((REPO_ROOT / "configs" / "demo.json").read_text())
    full = RunConfig.load(ABLATIONS / "full.json")
    assert full.train.init is None and full.train.steps == 3500
    assert full.model.to_dict() == RunConfig.from_dict(demo).model.to_dict()
    assert (full.train.seed, full.train.batch_size, full.train.lr) == (demo["train"]["seed"], demo["train"]["batch_size"], demo["train"]["lr"])
