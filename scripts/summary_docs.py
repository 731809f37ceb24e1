"""Render docs/summary.md (every key of the summary and compare JSON, with its type,
unit and meaning) from the JSON Schemas in yawq/schemas/.

    python scripts/summary_docs.py          # rewrite docs/summary.md
    python scripts/summary_docs.py --check  # exit 1 if it is out of date
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from yawq.schemas import docs_markdown  # noqa: E402

DOC = ROOT / "docs" / "summary.md"


def main(argv: list[str]) -> int:
    text = docs_markdown()
    if "--check" in argv:
        return 0 if DOC.read_text("utf-8") == text else 1
    DOC.write_text(text, "utf-8")
    print(f"wrote {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
