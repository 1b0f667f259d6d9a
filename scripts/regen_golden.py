"""Regenerate tests/golden/eval_golden.json on purpose (after a deliberate change of the world, the envs or
the committed small policy):

    .venv/bin/python scripts/regen_golden.py

It runs the seeded episodes listed in agents.golden.CASES with the scripted controller and
agents/policies/small_sac.zip, prints what changed against the old file, and writes the new one.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from agents.golden import GOLDEN_FILE, compare, load_golden, write_golden  # noqa: E402


def main() -> int:
    old = load_golden(GOLDEN_FILE) if GOLDEN_FILE.is_file() else {}
    doc = write_golden(GOLDEN_FILE)
    new = {k: v for k, v in doc.items() if not k.startswith("_")}
    diffs = compare(old, new) if old else ["(no previous golden file)"]
    for name, case in new.items():
        print(f"{name}: {case['episodes']} episodes from seed {case['seed']}, return rate {case['return_rate']:.2f}")
    print(f"{len(diffs)} difference(s) against the previous file" + (":" if diffs else ""))
    for d in diffs[:50]:
        print("  " + d)
    print(f"wrote {GOLDEN_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
