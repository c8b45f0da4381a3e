"""Print the commands of README.md's quick start, one per line.

CI runs exactly these lines (``.ci/run``), so the README's commands and CI's cannot drift
apart: the first ``bash`` code block after the heading ``## Quick start``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HEADING = "## Quick start"


def quickstart_commands(readme: Path) -> list[str]:
    """The non-empty lines of the first ```bash block after :data:`HEADING` in ``readme``."""
    lines = readme.read_text(encoding="utf-8").splitlines()
    try:
        start = lines.index(HEADING)
    except ValueError:
        raise SystemExit(f"{readme}: no line {HEADING!r}") from None
    block: list[str] | None = None
    for line in lines[start + 1 :]:
        if block is None:
            if line.startswith("## "):
                break
            if line.strip() == "```bash":
                block = []
        elif line.strip() == "```":
            return [b for b in block if b.strip()]
        else:
            block.append(line)
    raise SystemExit(f"{readme}: no ```bash block under {HEADING!r}")


if __name__ == "__main__":
    root = Path(__file__).resolve().parent.parent
    print("\n".join(quickstart_commands(root / "README.md")))
    sys.exit(0)
