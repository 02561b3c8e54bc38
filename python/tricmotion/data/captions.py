"""Captions from labels: several English paraphrases per clip, as HumanML3D has several per motion.

Every word comes from captions.json (templates, subjects, content verb phrases, style phrases,
the CMU clause tables); this module only fills templates and picks. A clip's labels are a dict:

    source       "bandai" | "hdm05" | "cmu" | "cmu-dance"
    content      Bandai content ("walk-turn-left"), HDM05 class ("kickLFront1Reps"), dance style
                 ("salsa"); None for plain CMU trials
    style        Bandai style ("elderly"); None elsewhere
    dataset      Bandai "1"/"2", HDM05 actor, CMU subject (not used for captions or groups)
    description  CMU's own trial description; None elsewhere
    sentences    human-written sentences (KIT-ML), used first and counted among the n captions

Mirrored clips (left and right swapped) get `mirror_labels(labels)`: contents swap through the
mirror_pairs of captions.json (walk-left <-> walk-right, kickLFront1Reps <-> kickRFront1Reps,
bye <-> bye-left-hand ...), texts through `mirror_caption`. A content that is only the mirror of a
known one is captioned with its partner's phrases, mirrored.

`label_group(labels)` is the "same captions" key (see its docstring for the rules).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import random
import re
import string
from functools import lru_cache
from pathlib import Path

TABLE_FILE = Path(__file__).with_name("captions.json")
SOURCES = ("bandai", "hdm05", "cmu", "cmu-dance")
MIN_CAPTIONS = 3          # labels that support fewer distinct captions are an error
MAX_JOINED = 200          # cap on clause combinations of a long CMU description


@lru_cache(maxsize=1)
def table() -> dict:
    """captions.json, parsed once."""
    return json.loads(TABLE_FILE.read_text(encoding="utf-8"))


# ---------------------------------------------------------------- mirroring words

@lru_cache(maxsize=1)
def _swap_words() -> tuple[dict[str, str], re.Pattern]:
    pairs = table()["mirror_words"]
    swap = {**pairs, **{b: a for a, b in pairs.items()}}
    words = "|".join(sorted(swap, key=len, reverse=True))
    return swap, re.compile(rf"(?<![A-Za-z])({words})(?![A-Za-z])", re.IGNORECASE)


def mirror_caption(text: str) -> str:
    """Swap the whole words left/right (leftward(s)/rightward(s)) keeping their case, as HumanML3D
    does for its mirrored clips ("left-hand" -> "right-hand", "Left" -> "Right"; "bright" stays).
    An involution: mirror_caption(mirror_caption(t)) == t."""
    swap, pattern = _swap_words()

    def repl(m: re.Match) -> str:
        word, new = m.group(0), swap[m.group(0).lower()]
        if word.isupper() and len(word) > 1:
            return new.upper()
        return new.capitalize() if word[0].isupper() else new

    return pattern.sub(repl, text)


# ---------------------------------------------------------------- label checks and names

def _source(labels: dict) -> str:
    if not isinstance(labels, dict):
        raise ValueError(f"labels must be a dict, got {type(labels).__name__}")
    source = labels.get("source")
    if source not in SOURCES:
        raise ValueError(f"unknown label source {source!r}: expected one of {', '.join(SOURCES)}")
    if source != "bandai" and labels.get("style") is not None:
        raise ValueError(f"{source} labels have no style, got style={labels['style']!r}")
    return source


def _names(source: str) -> tuple[dict, dict[str, str], dict[str, str]]:
    """(entries by canonical name, aliases, mirror partner of every paired name) of a source."""
    t = table()[source]
    if source == "bandai":
        entries, aliases = t["contents"], {}
    elif source == "hdm05":
        entries, aliases = t["classes"], t["aliases"]
    else:
        entries, aliases = t["styles"], {}
    partner = {}
    for a, b in t.get("mirror_pairs", []):
        partner[a], partner[b] = b, a
    return entries, aliases, partner


def _content(labels: dict, source: str) -> tuple[str, dict, bool]:
    """(canonical content name, its table entry, whether the entry must be mirrored)."""
    name = labels.get("content")
    if not isinstance(name, str) or not name:
        raise ValueError(f"{source} labels need a content, got {name!r}")
    entries, aliases, partner = _names(source)
    name = aliases.get(name, name)
    if name in entries:
        return name, entries[name], False
    if partner.get(name) in entries:
        return name, entries[partner[name]], True
    raise ValueError(f"unknown {source} content {name!r}: not in captions.json (nor the mirror of one)")


def _style(labels: dict) -> tuple[str, dict]:
    """Canonical Bandai style name (set 2's elderly is set 1's old, ...) and its phrases."""
    t = table()["bandai"]
    name = labels.get("style")
    if not isinstance(name, str) or not name:
        raise ValueError(f"bandai labels need a style, got {name!r}")
    name = t["style_aliases"].get(name, name)
    if name not in t["styles"]:
        raise ValueError(f"unknown bandai style {labels['style']!r}: not in captions.json")
    return name, t["styles"][name]


# ---------------------------------------------------------------- CMU descriptions

def _normalize_description(text: str) -> str:
    """CMU description -> lowercase words: camelCase split, parentheses and '_' dropped, 'a / b' -> 'a/b'."""
    text = re.sub(r"\([^)]*\)", " ", text)
    text = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", text).replace("_", " ").lower()
    text = re.sub(r"\s*/\s*", "/", text)
    return re.sub(r"\s+", " ", text).strip(" .,;")


def clean_description(text: str) -> str:
    """The description itself as a caption ("run/jog" -> "run or jog")."""
    return _normalize_description(text).replace("/", " or ")


def _clause_vps(clause: str) -> list[str]:
    """Verb phrases for one clause of a CMU description (rules in captions.json, 'cmu.notes')."""
    t = table()["cmu"]
    if clause in t["clauses"]:
        return list(t["clauses"][clause])
    tokens = clause.split()
    for i, tok in enumerate(tokens):           # "slow walk/stride": one clause per alternative
        if "/" in tok:
            out = []
            for alt in tok.split("/"):
                out += [v for v in _clause_vps(" ".join(tokens[:i] + [alt] + tokens[i + 1:])) if v not in out]
            return out
    verb_at = next((i for i, tok in enumerate(tokens) if tok in t["verbs"]), None)
    if verb_at is None:
        raise ValueError(f"cannot caption the CMU clause {clause!r}: no verb of captions.json in it")
    unknown = [m for m in tokens[:verb_at] if m not in t["modifiers"]]
    if unknown:
        raise ValueError(f"cannot caption the CMU clause {clause!r}: unknown modifier(s) {unknown}")
    core, rest = " ".join(tokens[verb_at:]), tokens[verb_at + 1:]
    if core not in t["clauses"] and rest:
        known = set(t["particles"]) | set(t["rest_words"])
        odd = [w for w in rest if w not in known and not w.isdigit()]
        if rest[0] not in t["particles"] or odd or rest[-1] in t["dangling"]:
            raise ValueError(f"cannot caption the CMU clause {clause!r}: {' '.join(rest)!r} after the verb "
                             "is not a phrase the particles, rest_words and dangling of captions.json allow")
    vps = t["clauses"].get(core) or [" ".join([t["verbs"][tokens[verb_at]]] + rest)]
    mods = [t["modifiers"][m] for m in tokens[:verb_at]]
    tail = ""
    for m in mods:                              # "casual quick walk" -> "walks casually and quickly"
        tail += (" and " if tail.endswith("ly") and m.endswith("ly") else " ") + m
    return [vp + tail for vp in vps]


def _split_clauses(text: str) -> list[str]:
    verbs = table()["cmu"]["verbs"]

    def is_verb(tok: str) -> bool:
        return all(a in verbs for a in tok.split("/"))

    clauses = []
    for part in re.split(r",|;| and then | then | and ", text):
        current: list[str] = []
        for tok in part.split():
            if is_verb(tok) and current and current[-1] != "to" and any(map(is_verb, current)):
                clauses.append(" ".join(current))   # "walk stop walk", "push turn left": a clause per verb
                current = []
            current.append(tok)
        if current:
            clauses.append(" ".join(current))
    return clauses


def _join(parts: list[str], pattern: str) -> str:
    if len(parts) == 1:
        return parts[0]
    if len(parts) == 2:
        return pattern.format(*parts)
    return pattern.format(head=", ".join(parts[:-1]), last=parts[-1])


def description_vps(description: str) -> list[str]:
    """All verb phrases a CMU description can be rewritten into (ValueError if a clause is unknown)."""
    t = table()["cmu"]
    text = _normalize_description(description)
    if text in t["descriptions"]:
        return list(t["descriptions"][text])
    context = ""
    if " - " in text:
        head, text = text.split(" - ", 1)
        if head not in t["contexts"]:
            raise ValueError(f"cannot caption the CMU description {description!r}: unknown context {head!r}")
        context = " " + t["contexts"][head]
    clauses = _split_clauses(text)
    if not clauses:
        raise ValueError(f"cannot caption the empty CMU description {description!r}")
    options = [_clause_vps(c) for c in clauses]
    joins = t["joins"]["two" if len(clauses) == 2 else "many"]
    out = []
    for combo in itertools.islice(itertools.product(*options), MAX_JOINED):
        for pattern in joins:
            vp = _join(list(combo), pattern) + context
            if vp not in out:
                out.append(vp)
    return out


# ---------------------------------------------------------------- candidates and picking

def _normalize_caption(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip().rstrip(".").strip().lower()


def _fill(template: str, slots: dict[str, list[str]]) -> list[tuple[str, frozenset]]:
    """Every filling of `template` from `slots` as (text, the (slot, phrase) pairs it used);
    [] when a slot it needs has no phrases."""
    names = [f for _, f, _, _ in string.Formatter().parse(template) if f]
    if any(not slots.get(n) for n in names):
        return []
    out = []
    for values in itertools.product(*(slots[n] for n in names)):
        filled = dict(zip(names, values))
        if not _repeats(filled):
            out.append((template.format(**filled), frozenset(filled.items())))
    return out


def _repeats(filled: dict[str, str]) -> bool:
    """Whether two style phrases of a filling share a word ("a timid person" + "timidly")."""
    rule = table()["no_repeat"]
    seen: set[str] = set()
    for slot in rule["slots"]:
        if slot in filled:
            stems = {w[:3] for w in re.findall(r"[a-z]+", filled[slot]) if len(w) >= 3 and w not in rule["ignore"]}
            if stems & seen:
                return True
            seen |= stems
    return False


def _pools(labels: dict) -> tuple[list[str], list[list[tuple[str, frozenset]]]]:
    """(human sentences, template candidates grouped by template) for one clip's labels."""
    source = _source(labels)
    sentences = labels.get("sentences") or []
    if isinstance(sentences, str) or not all(isinstance(s, str) for s in sentences):
        raise ValueError(f"sentences must be a list of strings, got {sentences!r}")
    for name in ("content", "style", "description"):
        if labels.get(name) is not None and not isinstance(labels[name], str):
            raise ValueError(f"labels[{name!r}] must be a string or None, got {labels[name]!r}")
    key = (source, labels.get("content"), labels.get("style"), labels.get("description"), tuple(sentences))
    sentences, groups = _cached_pools(*key)
    return list(sentences), [list(g) for g in groups]


@lru_cache(maxsize=4096)
def _cached_pools(source: str, content, style, description, sentences: tuple) -> tuple[tuple, tuple]:
    """_pools for hashable labels (the build asks for the same labels thousands of times)."""
    labels = {"source": source, "content": content, "style": style, "description": description}
    t = table()
    sentences = list(dict.fromkeys(_normalize_caption(s) for s in sentences))
    slots: dict[str, list[str]] = {"person": t["subjects"]}
    templates = t["templates"]["unstyled"]
    groups: list[list[tuple[str, frozenset]]] = []
    if source == "cmu":
        description = labels.get("description")
        if not isinstance(description, str) or not description.strip():
            raise ValueError(f"cmu labels need a description, got {description!r}")
        slots["vp"] = description_vps(description)
        groups.append([(clean_description(description), frozenset())])
    else:
        _, entry, mirrored = _content(labels, source)
        slots["vp"] = [mirror_caption(v) for v in entry["vp"]] if mirrored else list(entry["vp"])
        if source == "bandai":
            _, style = _style(labels)
            slots["styled"] = style.get("styled", [])
            slots["adverb"] = style.get("adverb", [])
            slots["manner"] = style.get("manner", []) + (
                style.get("manner_locomotion", []) if entry["kind"] == "locomotion" else [])
            if slots["styled"] or slots["adverb"] or slots["manner"]:
                templates = t["templates"]["styled"]
    groups += [_fill(tpl, slots) for tpl in templates]
    return tuple(sentences), tuple(tuple((_normalize_caption(c), k) for c, k in g) for g in groups if g)


def all_captions(labels: dict) -> list[str]:
    """Every distinct caption the labels can get (sorted): the pool `captions_for` picks from."""
    sentences, groups = _pools(labels)
    return sorted(set(sentences).union(*([c for c, _ in g] for g in groups)))


def captions_for(labels: dict, key: str, n: int = 5) -> list[str]:
    """n distinct captions for a clip, the same for the same (labels, key); key is the clip id.

    Human sentences come first (a random n of them when there are more). The rest is drawn
    round-robin over the templates, in an order seeded by the key, each time taking the caption
    that reuses the fewest phrases already used (subject, verb phrase, style phrase), so the
    captions differ in structure and wording, not in one word. Fewer than n only when the labels
    support fewer; fewer than 3 distinct captions in all is a ValueError."""
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    sentences, groups = _pools(labels)
    pool = set(sentences).union(*([c for c, _ in g] for g in groups))
    if len(pool) < MIN_CAPTIONS:
        raise ValueError(f"labels {labels!r} support only {len(pool)} distinct captions (< {MIN_CAPTIONS})")
    rng = random.Random(int.from_bytes(hashlib.sha256(str(key).encode()).digest()[:8], "big"))
    out = rng.sample(sentences, n) if len(sentences) > n else list(sentences)
    queues = [rng.sample(g, len(g)) for g in groups]
    rng.shuffle(queues)
    used: set = set()
    while len(out) < n and any(queues):
        for q in queues:
            q[:] = [c for c in q if c[0] not in out]
            if q and len(out) < n:
                best = min(range(len(q)), key=lambda i: len(q[i][1] & used))
                text, keys = q.pop(best)
                out.append(text)
                used |= keys
    return out


# ---------------------------------------------------------------- mirror labels and groups

def mirror_labels(labels: dict) -> dict:
    """Labels of the left/right mirrored clip: content through mirror_pairs (an HDM05 short name
    such as "kickLFront" gives the mirror's short name "kickRFront" where it has one, else the full
    class name, e.g. "sneak" -> "sneak2StepsRStart"), description and sentences through
    mirror_caption. Other keys are copied. Twice gives the same canonical content back."""
    source = _source(labels)
    out = dict(labels)
    if source in ("bandai", "hdm05"):
        name, _, _ = _content(labels, source)
        _, aliases, partner = _names(source)
        mirrored = partner.get(name, name)
        if labels["content"] in aliases:  # keep the reader's short name where the mirror has one
            mirrored = {full: short for short, full in aliases.items()}.get(mirrored, mirrored)
        out["content"] = mirrored
    if labels.get("description") is not None:
        out["description"] = mirror_caption(labels["description"])
    out["sentences"] = [mirror_caption(s) for s in labels.get("sentences") or []]
    return out


def label_group(labels: dict) -> str:
    """The "same captions" key: clips of one group get captions from the same pool, so they must
    not meet in one R-Precision pool or as contrastive negatives; splits are stratified by it.

      bandai     "bandai/{content}/{style}" with canonical names: the dataset (1 or 2) does not
                 count, and set 2's elderly/exhausted/masculine are set 1's old/tired/masculinity
                 (same phrases), so walk/normal of both sets is one group
      hdm05      "hdm05/{class}" (canonical class name: "hdm05/kickLFront1Reps")
      cmu-dance  "cmu-dance/{style}"
      cmu        "cmu/{cleaned description}" ("cmu/walk", "cmu/run or jog"); KIT sentences do not
                 count (two "walk" trials are one group even if one has KIT sentences)

    A mirrored clip has its own group when its content is sided (walk-left -> walk-right), the
    same group otherwise. Groups are per source: a Bandai walk/normal and a CMU walk can still
    share a caption such as "a person walks forward"."""
    source = _source(labels)
    if source == "cmu":
        description = labels.get("description")
        if not isinstance(description, str) or not description.strip():
            raise ValueError(f"cmu labels need a description, got {description!r}")
        return f"cmu/{clean_description(description)}"
    name, _, _ = _content(labels, source)
    if source == "bandai":
        return f"bandai/{name}/{_style(labels)[0]}"
    return f"{source}/{name}"
