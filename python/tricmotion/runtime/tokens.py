"""Prompt -> token ids: the tokenizer.json of a bundle (the `tokenizers` package, the library the page
uses in its JS form), truncated as the page (web/src/core/text.ts) truncates."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Tokens:
    ids: list[int]               # at most max_tokens, [CLS] first, [SEP] last
    num_tokens: int              # before truncation
    truncated: bool


def truncate(ids: list[int], max_tokens: int) -> Tokens:
    """[CLS] + the first max_tokens - 2 pieces + [SEP], as the page (core/text.ts) and the Python
    tokenizer(truncation=True, max_length=max_tokens) do."""
    if len(ids) < 2:
        raise ValueError(f"the tokenizer returned {len(ids)} ids: expected [CLS] ... [SEP]")
    if len(ids) <= max_tokens:
        return Tokens(list(ids), len(ids), False)
    return Tokens(list(ids[:max_tokens - 1]) + [ids[-1]], len(ids), True)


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
