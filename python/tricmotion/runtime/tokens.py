"""Prompt -> token ids: the tokenizer.json of a bundle (the `tokenizers` package, the library the page
uses in its JS form), truncated as the page (web/src/core/text.ts) truncates."""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

_SPECIAL = re.compile(r"^\[[A-Z]+\]$")      # the tokenizer's own marks: [CLS], [SEP], [UNK], ...
_LATIN = re.compile(r"[a-z]", re.IGNORECASE)


@dataclass(frozen=True)
class Tokens:
    ids: list[int]               # at most max_tokens, [CLS] first, [SEP] last
    num_tokens: int              # before truncation
    truncated: bool
    english: bool = True         # some piece the model reads is an English word (english_words)


def english_words(pieces: list[str]) -> int:
    """How many word pieces are English ones: known to the tokenizer (not [UNK]) and with a Latin
    letter in them. An emoji is [UNK]; Japanese, Cyrillic or digits are known pieces without one: the
    text encoder was trained on English, the motion model on English captions. The page's
    core/text.ts englishWords is the same rule (tests/golden/text.json ties them)."""
    return sum(1 for p in pieces if not _SPECIAL.match(p) and _LATIN.search(p))


def truncate(ids: list[int], max_tokens: int, pieces: list[str] | None = None) -> Tokens:
    """[CLS] + the first max_tokens - 2 pieces + [SEP], as the page (core/text.ts) and the Python
    tokenizer(truncation=True, max_length=max_tokens) do. pieces: the tokenizer's word pieces of
    `ids` (Encoding.tokens), for Tokens.english (of the pieces the model reads)."""
    if len(ids) < 2:
        raise ValueError(f"the tokenizer returned {len(ids)} ids: expected [CLS] ... [SEP]")
    english = True if pieces is None else english_words(pieces[:max_tokens - 1]) > 0
    if len(ids) <= max_tokens:
        return Tokens(list(ids), len(ids), False, english)
    return Tokens(list(ids[:max_tokens - 1]) + [ids[-1]], len(ids), True, english)


def load_tokenizer(path: Path):
    """tokenizer.json without the file's own padding and truncation: `truncate` does that, and reports it."""
    from tokenizers import Tokenizer

    try:
        tok = Tokenizer.from_file(str(path))
    except Exception as err:
        raise ValueError(f"{path} could not be read as a tokenizer: {err}") from None
    tok.no_padding()
    tok.no_truncation()
    return tok
