"""References to a section of the README or of a docs/ file name a section that exists.

Code, scripts, tests, configs and docs point readers at sections by name: `README, "Retrieval"`,
`docs/design.md, "Growing by depth"`, `(docs/training-state.md, "Precision")`,
`README.md ('Data')`. Each such name must be a heading of that file (case-insensitive, the heading's
leading #'s and markup ignored; a name may be the start of a longer heading, as "Runtime facts" is of
"Runtime facts the code depends on"), or, in the docs, one of the named entries a file is built of:
a list item or a paragraph that opens with the name (docs/design.md's "- Planted feet (...").
Also: scripts/experiments/ files say on their first line which doc their figure is in, and the
README stays short.
"""
from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# where references are looked for, and in which files
SOURCES = {
    "python": (".py",),
    "web/src": (".ts", ".js"),
    "scripts": (".py", ".ts", ".mjs", ".js", ".sh"),
    "tests": (".py", ".ts"),
    "configs": (".json",),
    "docs": (".md",),
    "checkpoints": (".md",),
}
SINGLE_FILES = ("README.md", "Makefile", ".ci/run", "package.json")
SKIP_DIRS = {"node_modules", "__pycache__", ".venv", "fixtures", "golden"}

Q = r"""\\?["']"""          # a quote, as written in prose or escaped inside a string literal
NAME = r"""([^"'\\]{1,120}?)"""
# README, "X" / README "X" / README ("X" / README.md, 'X' / README's "X"
README_REF = re.compile(r"\bREADME(?:\.md)?(?:'s)?+[`,;:\s(]{0,4}" + Q + NAME + Q)
# docs/x.md, "X" / docs/x.md "X" / docs/x.md` ("X" ; then more names: , "Y", "Z"
DOC_REF = re.compile(r"\b(docs/[A-Za-z0-9_./-]+\.md)(?:'s)?+[`,;:\s(]{0,4}" + Q + NAME + Q)
MORE = re.compile(r"\s*,\s*" + Q + NAME + Q)


def _source_files() -> list[Path]:
    files = [REPO / f for f in SINGLE_FILES if (REPO / f).is_file()]
    for top, exts in SOURCES.items():
        for p in sorted((REPO / top).rglob("*")):
            if (p.is_file() and p.suffix in exts and p != Path(__file__).resolve()   # this file: patterns
                    and not SKIP_DIRS.intersection(p.relative_to(REPO).parts)):
                files.append(p)
    return files


def _norm(s: str) -> str:
    """Whitespace and the comment markers of a name broken over lines made one space, lower case."""
    s = re.sub(r"\s*\n\s*(?:#+|//+|\*)?\s*", " ", s)
    s = re.sub(r"[*_`]", "", s)
    return re.sub(r"\s+", " ", s).strip().rstrip(".:,;").casefold()


@cache
def _anchors(target: Path) -> tuple[set[str], set[str]]:
    """(headings, named entries) of a markdown file, normalised; fenced code blocks skipped."""
    headings: set[str] = set()
    entries: set[str] = set()
    fenced = False
    for line in target.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        if m := re.match(r"#{1,6}\s+(.+?)\s*#*\s*$", line):
            headings.add(_norm(m.group(1)))
        elif m := re.match(r"\s*(?:[-*]\s+)?\*\*(.+?)\*\*", line):
            entries.add(_norm(m.group(1)))
        elif m := re.match(r"-\s+([^(:.;]+)", line):
            entries.add(_norm(m.group(1)))
    return headings, entries


def _names_section(name: str, target: Path) -> bool:
    headings, entries = _anchors(target)
    n = _norm(name)

    def starts(h: str) -> bool:
        return h == n or (h.startswith(n) and not h[len(n)].isalnum())
    return any(starts(h) for h in headings) or any(starts(e) for e in entries)


def _references() -> list[tuple[str, str, str]]:
    """(where, target file, section name) for every reference found."""
    refs = []
    for path in _source_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(REPO).as_posix()
        for pattern, target_of in ((README_REF, lambda m: "README.md"), (DOC_REF, lambda m: m.group(1))):
            for m in pattern.finditer(text):
                target = target_of(m)
                where = f"{rel}:{text.count(chr(10), 0, m.start()) + 1}"
                names = [m.group(m.lastindex)]
                end = m.end()
                while (more := MORE.match(text, end)) is not None:
                    names.append(more.group(1))
                    end = more.end()
                refs.extend((where, target, name) for name in names)
    return refs


def test_references_are_found():
    refs = _references()
    targets = {t for _, t, _ in refs}
    # the scan sees the kinds of reference the repository uses (a regression in the patterns would
    # otherwise pass silently)
    assert len(refs) > 40 and {"README.md", "docs/design.md", "docs/model-card.md"} <= targets, refs


def test_every_section_reference_names_a_heading():
    broken = []
    for where, target, name in _references():
        path = REPO / target
        if not path.is_file():
            broken.append(f'{where}: {target} does not exist (for "{name}")')
        elif not _names_section(name, path):
            broken.append(f'{where}: {target} has no section "{_norm(name)}"')
    assert not broken, "references to sections that do not exist:\n" + "\n".join(broken)


@pytest.mark.parametrize("script", sorted(p.name for p in (REPO / "scripts" / "experiments").iterdir()
                                          if p.is_file() and p.suffix in (".py", ".ts", ".mjs", ".js")))
def test_experiment_script_names_its_doc(script: str):
    first = (REPO / "scripts" / "experiments" / script).read_text(encoding="utf-8").splitlines()[0]
    docs = re.findall(r"\b((?:docs/[A-Za-z0-9_./-]+|README)\.md)\b|\b(README)\b", first)
    named = [a or "README.md" for a, b in docs]
    assert named, f"scripts/experiments/{script}: the first line names no doc: {first!r}"
    assert all((REPO / d).is_file() for d in named), (script, named)


def test_readme_is_short_and_has_the_two_commands():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.encode()) <= 15 * 1024, "README.md is over 15 KB: move details to docs/"
    assert re.search(r"^make demo\s+#", readme, re.M) and re.search(r"^make test\s+#", readme, re.M)
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^demo:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


def test_markdown_links_resolve():
    """Every relative link and picture in README.md and docs/ names a file that exists."""
    broken = []
    for md in [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md")), *sorted((REPO / "checkpoints").rglob("*.md"))]:
        for m in re.finditer(r"\]\(([^)\s]+)\)", md.read_text(encoding="utf-8")):
            link = m.group(1).split("#")[0]
            if link and not re.match(r"[a-z]+:", link) and not (md.parent / link).exists():
                broken.append(f"{md.relative_to(REPO)}: {m.group(1)}")
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)
