"""Count the fuzz suite's cases by verdict (docs/testing.md, "The fuzz suite"). The CLI's cases are
tests/python/test_fuzz.py CASES; the page's are the LINK_CASES, FILE_CASES and the three single
cases of the "fuzz: the page" block in tests/browser/e2e.test.ts. The tests hold every case to its
verdict, so a green CI run means these counts are what the commands do.

    python scripts/fuzz_report.py
"""
import importlib.util
import re
import sys
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def cli_cases() -> Counter:
    spec = importlib.util.spec_from_file_location("test_fuzz", REPO / "tests" / "python" / "test_fuzz.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["test_fuzz"] = module
    spec.loader.exec_module(module)
    return Counter((c.argv(_FakeEnv())[0], c.verdict) for c in module.CASES)


class _FakeEnv(dict):
    """Enough of the test's env for the command-line builders to name their command."""

    def __missing__(self, key):
        return Path("/env") / key


def page_cases() -> Counter:
    text = (REPO / "tests" / "browser" / "e2e.test.ts").read_text()
    block = text[text.index("const LINK_CASES"):text.index("function flip(")]
    links = re.search(r"const LINK_CASES.*?\n\];", block, re.S).group(0)
    files = re.search(r"const FILE_CASES.*?\n  \];", block, re.S).group(0)
    entries = re.findall(r"^\s+\['([^']+)', .*?, (null|/.*?/), \{", links, re.M)
    counts = Counter()
    for _, notice in entries:
        counts[("page link", "handled" if notice == "null" else "notice")] += 1
    counts[("page model file", "error")] += len(re.findall(r"^\s+\['[^']+', '[\w.]+',", files, re.M))
    counts[("page typed / during a run", "handled")] += len(re.findall(r"^  it\('(typed values|locks the settings|one run at a time)", block, re.M))
    return counts


def main() -> None:
    rows = cli_cases() + page_cases()
    verdicts = ["error", "usage", "failed", "notice", "handled"]
    groups = sorted({g for g, _ in rows}, key=lambda g: (g.startswith("page"), g))
    print("| where | " + " | ".join(verdicts) + " | all |")
    print("|---|" + "---|" * (len(verdicts) + 1))
    for g in groups:
        cells = [rows.get((g, v), 0) for v in verdicts]
        print(f"| {g} | " + " | ".join(str(c) for c in cells) + f" | {sum(cells)} |")
    totals = [sum(rows.get((g, v), 0) for g in groups) for v in verdicts]
    print("| **all** | " + " | ".join(str(t) for t in totals) + f" | **{sum(totals)}** |")


if __name__ == "__main__":
    main()
