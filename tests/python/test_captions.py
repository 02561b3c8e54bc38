"""Captions from labels (tricmotion.data.captions): coverage of the real label sets, mirroring,
groups, errors. The vocabularies below are copied from the sources' own label files
(Bandai cfg/*_label.txt, HDM05 labels.csv, CMU trials.json, dance/labels.csv); the fulldata test
at the end checks them against the archives."""
import csv
import io
import json
import re
import tarfile

import pytest

from tricmotion.data import captions as cap
from tricmotion.paths import shared_dir

BANDAI_1_CONTENTS = ["walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bow", "bye", "guide",
                     "byebye", "respond", "call", "punch", "kick", "slash", "dance-long", "dance-short"]
BANDAI_1_STYLES = ["normal", "happy", "sad", "angry", "proud", "not-confident", "masculinity", "feminine",
                   "childish", "old", "tired", "active", "musical", "giant", "chimpira"]
BANDAI_2_CONTENTS = ["walk", "walk-turn-left", "walk-turn-right", "run", "wave-both-hands", "wave-left-hand",
                     "wave-right-hand", "raise-up-both-hands", "raise-up-left-hand", "raise-up-right-hand"]
BANDAI_2_STYLES = ["active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"]
HDM05_CLASSES = ["squat1Reps", "hopBothLegs1hops", "depositFloorR", "grabHighR", "kickLFront1Reps",
                 "elbowToKnee1RepsLelbowStart", "lieDownFloor", "jogLeftCircle4StepsRstart",
                 "rotateArmsBothBackward1Reps", "sneak2StepsLStart", "throwBasketball"]
DANCE_STYLES = ["salsa", "martial", "indian"]
# (description, KIT-ML sentences): every distinct pair of trials.json
CMU_TRIALS = [
    ("walk", []), ("run/jog", []), ("jump, balance", []), ("walk on uneven terrain", []),
    ("walk", ["A person walks forward."]), ("slow walk", ["A human walks straight."]),
    ("slow walk", ["A person walks straight forward."]), ("walk", ["A human is walking"]),
    ("walk", ["A person is walking straight forward."]), ("walk", ["A person is walking forward."]),
    ("walk", ["A human walks with very large steps."]), ("brisk walk", []),
    ("walk", ["A person is slowly and casually walking forward with swinging arms."]),
    ("walk", ["person walking to the front"]), ("slow walk", ["A person is slowly walking straight forward."]),
    ("walk/stride", ["Someone is walking very quickly."]), ("walk, exaggerated stride", ["A person is walking with large steps."]),
    ("walk", ["A person walking forward."]), ("slow walk/stride", ["A human walks."]), ("run", []),
    ("walk", ["A human walks."]), ("jump up to grab, reach for, tiptoe", []), ("forward jump", []), ("jump", []),
]


def labels(**kw) -> dict:
    out = {"source": None, "content": None, "style": None, "dataset": None, "description": None, "sentences": []}
    out.update(kw)
    return out


def real_labels() -> list[dict]:
    out = [labels(source="bandai", content=c, style=s, dataset="1") for c in BANDAI_1_CONTENTS for s in BANDAI_1_STYLES]
    out += [labels(source="bandai", content=c, style=s, dataset="2") for c in BANDAI_2_CONTENTS for s in BANDAI_2_STYLES]
    out += [labels(source="hdm05", content=c, dataset="bd") for c in HDM05_CLASSES]
    out += [labels(source="cmu-dance", content=s) for s in DANCE_STYLES]
    out += [labels(source="cmu", description=d, sentences=s, dataset="07") for d, s in CMU_TRIALS]
    return out


def side_words(text: str) -> set[str]:
    return set(re.findall(r"(?<![a-z])(left|right)(?![a-z])", text))


def check_captions(texts: list[str], n: int) -> None:
    assert len(texts) == n and len(set(texts)) == n, texts
    for t in texts:
        assert t == t.lower() and t == t.strip() and "  " not in t and not t.endswith("."), repr(t)
        assert "{" not in t and "}" not in t, t
        assert re.fullmatch(r"[a-z0-9 ,'\-]+", t), f"odd character in {t!r}"


@pytest.mark.parametrize("lab", real_labels(), ids=lambda l: cap.label_group(l))
def test_every_real_label_and_its_mirror_captions(lab):
    for x in (lab, cap.mirror_labels(lab)):
        texts = cap.captions_for(x, "clip-001")
        check_captions(texts, 5)
        assert len(cap.all_captions(x)) >= 5


def test_deterministic_given_key_and_varies_with_key():
    lab = labels(source="bandai", content="walk-turn-left", style="elderly", dataset="2")
    assert cap.captions_for(lab, "a") == cap.captions_for(dict(lab), "a")
    picks = {tuple(cap.captions_for(lab, f"clip{i}")) for i in range(20)}
    assert len(picks) > 10


def test_style_is_in_every_styled_caption():
    """Every caption of a styled Bandai clip carries one of its style's phrases; normal has none."""
    style = cap.table()["bandai"]["styles"]["old"]
    phrases = style["styled"] + style["adverb"] + style["manner"] + style["manner_locomotion"]
    for key in range(10):
        for t in cap.captions_for(labels(source="bandai", content="walk", style="elderly"), str(key)):
            assert any(p in t for p in phrases), t
    normal = cap.all_captions(labels(source="bandai", content="walk", style="normal"))
    assert normal and all(t.split(" ", 1)[0] in ("a", "someone", "the") for t in normal)
    assert "a person walks forward" in normal


def test_captions_read_as_the_labels_say():
    def pool(**kw):
        return " | ".join(cap.all_captions(labels(**kw)))
    assert "an elderly person slowly walks forward and turns left" in pool(source="bandai", content="walk-turn-left", style="elderly")
    assert "puts something down on the ground with the right hand" in pool(source="hdm05", content="depositFloorR")
    assert "kicks forward with the left leg" in pool(source="hdm05", content="kickLFront1Reps")
    assert "kicks forward with the right leg" in pool(source="hdm05", content="kickRFront1Reps")
    assert "jogs in a circle to the left" in pool(source="hdm05", content="jogLeftCircle")
    assert "a person dances salsa" in pool(source="cmu-dance", content="salsa")
    assert "a person walks slowly" in pool(source="cmu", description="slow walk")
    assert "someone runs or jog" not in pool(source="cmu", description="run/jog")
    assert {"run or jog", "a person runs", "a person jogs"} <= set(cap.all_captions(labels(source="cmu", description="run/jog")))
    chimpira = pool(source="bandai", content="walk", style="chimpira")
    assert "thug" in chimpira and "swagger" in chimpira
    assert "a timid person timidly" not in pool(source="bandai", content="bow", style="not-confident")  # no_repeat


def test_kitml_sentences_are_used_and_counted():
    lab = labels(source="cmu", description="walk", sentences=["A person walks forward.", "A human is walking  "])
    texts = cap.captions_for(lab, "07_03")
    assert texts[:2] == ["a person walks forward", "a human is walking"] and len(texts) == 5
    many = labels(source="cmu", description="walk", sentences=[f"a person walks {w}" for w in "abcdefg"])
    assert set(cap.captions_for(many, "x")) <= {f"a person walks {w}" for w in "abcdefg"}


def test_cmu_descriptions_rewritten():
    vps = cap.description_vps("walk, stop, turn around")
    assert "walks, stops and turns around" in vps
    assert "walks slowly" in cap.description_vps("slow walk")
    assert "walks, stops and walks" in cap.description_vps("walk stop walk")
    assert "turns 90 degrees to the right" in cap.description_vps("90-degree right turn")
    assert cap.clean_description(" Walk / Stride. ") == "walk or stride"
    assert "climbs at a playground" in cap.description_vps("playground - climb")


def test_mirror_caption_swaps_whole_words_and_is_an_involution():
    assert cap.mirror_caption("a person waves the left hand, then the Right one") == \
        "a person waves the right hand, then the Left one"
    assert cap.mirror_caption("raise-up-left-hand LEFT leftwards") == "raise-up-right-hand RIGHT rightwards"
    assert cap.mirror_caption("bright leftover righteous") == "bright leftover righteous"
    texts = [t for lab in real_labels() for t in cap.all_captions(lab)]
    texts += ["Left_Front_Kicking001", "left-right-left", "right.", "(left)"]
    for t in texts:
        assert cap.mirror_caption(cap.mirror_caption(t)) == t


def test_mirrored_clip_gets_mirrored_captions():
    """The caption pool of a mirrored clip is exactly the mirror of the original's pool: this checks
    the hand-written pairs (walk-left/walk-right, wave-left-hand/...) against each other too."""
    for lab in real_labels():
        mirrored = cap.mirror_labels(lab)
        assert set(cap.all_captions(mirrored)) == {cap.mirror_caption(t) for t in cap.all_captions(lab)}, lab
        for t in cap.captions_for(lab, "k"):
            if side_words(t):
                assert side_words(cap.mirror_caption(t)) == {"left", "right"} - side_words(t) or \
                    side_words(t) == {"left", "right"}


def test_sided_contents_say_only_their_side():
    for content, side in [("walk-left", "left"), ("walk-turn-right", "right"), ("wave-left-hand", "left"),
                          ("raise-up-right-hand", "right"), ("bye", "right"), ("kick", "right"), ("respond", "left")]:
        lab = labels(source="bandai", content=content, style="happy")
        other = "right" if side == "left" else "left"
        for t in cap.all_captions(lab):
            assert side_words(t) == {side}, t
        for t in cap.all_captions(cap.mirror_labels(lab)):
            assert side_words(t) == {other}, t
    for t in cap.all_captions(labels(source="hdm05", content="grabHighL")):
        assert side_words(t) == {"left"}, t


def test_mirror_labels():
    lab = labels(source="bandai", content="walk-turn-left", style="elderly", dataset="2", extra=1)
    m = cap.mirror_labels(lab)
    assert m["content"] == "walk-turn-right" and m["style"] == "elderly" and m["extra"] == 1
    assert cap.mirror_labels(m) == lab
    pairs = {"kickLFront1Reps": "kickRFront1Reps", "depositFloorR": "depositFloorL", "grabHighR": "grabHighL",
             "jogLeftCircle4StepsRstart": "jogRightCircle4StepsLstart", "squat1Reps": "squat1Reps"}
    for a, b in pairs.items():
        assert cap.mirror_labels(labels(source="hdm05", content=a))["content"] == b
    # the readers' short names stay short where the mirror has a short name
    assert cap.mirror_labels(labels(source="hdm05", content="kickLFront"))["content"] == "kickRFront"
    assert cap.mirror_labels(labels(source="hdm05", content="squat"))["content"] == "squat"
    assert cap.mirror_labels(labels(source="hdm05", content="sneak"))["content"] == "sneak2StepsRStart"
    short = labels(source="hdm05", content="jogLeftCircle")
    assert cap.mirror_labels(cap.mirror_labels(short)) == short
    assert cap.mirror_labels(labels(source="bandai", content="bye", style="sad"))["content"] == "bye-left-hand"
    cmu = labels(source="cmu", description="run, 90-degree right turn", sentences=["A person turns right."])
    m = cap.mirror_labels(cmu)
    assert m["description"] == "run, 90-degree left turn" and m["sentences"] == ["A person turns left."]
    assert cap.mirror_labels(m) == cmu
    for lab in real_labels():
        assert cap.mirror_labels(cap.mirror_labels(lab)) == lab


def test_label_groups():
    g = cap.label_group
    assert g(labels(source="bandai", content="walk-turn-left", style="elderly", dataset="2")) == "bandai/walk-turn-left/old"
    assert g(labels(source="bandai", content="walk", style="normal", dataset="1")) == \
        g(labels(source="bandai", content="walk", style="normal", dataset="2")) == "bandai/walk/normal"
    assert g(labels(source="bandai", content="walk", style="old")) == g(labels(source="bandai", content="walk", style="elderly"))
    assert g(labels(source="hdm05", content="kickLFront")) == g(labels(source="hdm05", content="kickLFront1Reps")) == "hdm05/kickLFront1Reps"
    assert g(labels(source="cmu-dance", content="salsa")) == "cmu-dance/salsa"
    assert g(labels(source="cmu", description="run/jog")) == "cmu/run or jog"
    assert g(labels(source="cmu", description="walk", sentences=["a person walks"])) == g(labels(source="cmu", description="walk"))
    sided = labels(source="bandai", content="walk-left", style="sad")
    assert g(cap.mirror_labels(sided)) == "bandai/walk-right/sad" != g(sided)
    symmetric = labels(source="bandai", content="bow", style="sad")
    assert g(cap.mirror_labels(symmetric)) == g(symmetric)
    # one group, one caption pool: labels of the same group get the same captions
    by_group = {}
    for lab in real_labels():
        if lab["source"] != "cmu":
            by_group.setdefault(g(lab), set()).add(tuple(cap.all_captions(lab)))
    assert all(len(v) == 1 for v in by_group.values())


@pytest.mark.parametrize("lab, match", [
    (labels(source="bandai", content="moonwalk", style="happy"), "moonwalk"),
    (labels(source="bandai", content="walk", style="sleepy"), "sleepy"),
    (labels(source="bandai", content="walk"), "style"),
    (labels(source="hdm05", content="cartwheelLeft"), "cartwheelLeft"),
    (labels(source="hdm05", content="squat1Reps", style="old"), "style"),
    (labels(source="cmu-dance", content="tango"), "tango"),
    (labels(source="cmu"), "description"),
    (labels(source="cmu", description="Unknown"), "unknown"),
    (labels(source="cmu", description="calibration"), "calibration"),
    (labels(source="cmu", description="zoo - walk"), "zoo"),
    (labels(source="cmu", description="KickFlipStumble"), "flip"),
    (labels(source="cmu", description="jump with kick"), "with"),
    (labels(source="kit"), "source"),
    ({"content": "walk"}, "source"),
])
def test_uncaptionable_labels_raise(lab, match):
    with pytest.raises(ValueError, match=match):
        cap.captions_for(lab, "k")


def test_bad_n_raises():
    lab = labels(source="cmu-dance", content="salsa")
    with pytest.raises(ValueError, match="n must"):
        cap.captions_for(lab, "k", n=0)
    assert len(cap.captions_for(lab, "k", n=3)) == 3
    assert len(cap.captions_for(lab, "k", n=100)) == len(cap.all_captions(lab))


def test_table_hygiene():
    """Every phrase in captions.json is lowercase, trimmed, without a final period, and uses no
    direction word that mirroring would not swap."""
    def strings(x):
        if isinstance(x, str):
            yield x
        elif isinstance(x, dict):
            for k, v in x.items():
                if k not in ("about", "notes"):
                    yield from strings(v)
        elif isinstance(x, list):
            for v in x:
                yield from strings(v)
    t = cap.table()
    for s in strings({k: v for k, v in t.items() if k != "hdm05"}):
        assert s == s.strip() and not s.endswith("."), repr(s)
        assert not re.search(r"clockwise|\bcw\b|\bccw\b", s), s
    for s in strings(t):
        assert not re.search(r"clockwise", s), s
    for style in t["bandai"]["styles"].values():
        for p in [p for ps in style.values() for p in ps]:
            assert p == p.lower() and not side_words(p), p


def _archive_labels() -> list[dict]:
    data = shared_dir() / "data"
    out = []
    cfg = {}
    with tarfile.open(data / "bandai-namco-research-motion.tar.xz") as t:
        for member in t:   # one pass: an .xz archive decompresses again from the start on every seek back
            m = re.match(r".*/dataset-(\d)_(.+)_(.+)_\d+\.bvh$", member.name)
            if m:
                out.append(labels(source="bandai", content=m[2], style=m[3], dataset=m[1]))
            m = re.match(r".*-(\d)/cfg/(content|style)_label.txt$", member.name)
            if m:
                cfg[m[1], m[2]] = [x.split("_", 1)[1] for x in t.extractfile(member).read().decode().split()]
    assert cfg == {("1", "content"): BANDAI_1_CONTENTS, ("1", "style"): BANDAI_1_STYLES,
                   ("2", "content"): BANDAI_2_CONTENTS, ("2", "style"): BANDAI_2_STYLES}
    with tarfile.open(data / "hdm05-cuts.tar.xz") as t:
        rows = list(csv.DictReader(io.StringIO(t.extractfile("hdm05-cuts/labels.csv").read().decode())))
        assert {r["hdm05_class"] for r in rows} == set(HDM05_CLASSES)
        out += [labels(source="hdm05", content=r["hdm05_class"], dataset=r["actor"]) for r in rows]
    with tarfile.open(data / "cmu-mocap-subset.tar.xz") as t:
        files = {m.name: t.extractfile(m).read() for m in t if m.name in ("cmu/trials.json", "cmu/dance/labels.csv")}
    trials = json.loads(files["cmu/trials.json"])
    assert {(x["cmu_description"], tuple(x["kitml_texts"])) for x in trials} == {(d, tuple(s)) for d, s in CMU_TRIALS}
    out += [labels(source="cmu", description=x["cmu_description"], sentences=x["kitml_texts"]) for x in trials]
    rows = list(csv.DictReader(io.StringIO(files["cmu/dance/labels.csv"].decode())))
    assert {r["label_folder"] for r in rows} == set(DANCE_STYLES)
    out += [labels(source="cmu-dance", content=r["label_folder"]) for r in rows]
    return out


@pytest.mark.fulldata
@pytest.mark.slow
def test_real_archives_caption():
    """The vocabularies above are the archives' own, and every real clip (and its mirror) captions."""
    all_labels = _archive_labels()
    assert len(all_labels) == 3076 + 288 + 58 + 43
    for i, lab in enumerate(all_labels):
        for x in (lab, cap.mirror_labels(lab)):
            check_captions(cap.captions_for(x, f"clip{i}"), 5)
