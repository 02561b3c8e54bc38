"""Write tests/golden/bundle-spec.json: the names of the model bundle (tricmotion.bundle.spec()),
which tests/web/meta.test.ts checks web/src/core/meta.ts against.

    python -m tricmotion.goldens bundle
"""
import json
import sys

from tricmotion import bundle
from tricmotion.paths import REPO_ROOT

OUT = REPO_ROOT / "tests" / "golden" / "bundle-spec.json"


def main(argv: list[str]) -> None:
    OUT.write_text(json.dumps(bundle.spec(), indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv[1:])
