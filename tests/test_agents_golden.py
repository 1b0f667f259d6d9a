"""Reproducible evaluation: the scripted controller and the committed small policy on fixed seeded episodes
must reproduce tests/golden/eval_golden.json exactly (regenerate on purpose: scripts/regen_golden.py)."""

from __future__ import annotations

from agents.golden import GOLDEN_FILE, SMALL_POLICY, compare, golden_records, load_golden


def test_small_policy_is_committed_and_small():
    assert SMALL_POLICY.is_file(), "agents/policies/small_sac.zip missing: run scripts/train_small_policy.py"
    assert SMALL_POLICY.stat().st_size < 2 * 1024 * 1024


def test_seeded_evaluation_matches_golden_file():
    expected = load_golden(GOLDEN_FILE)
    got = golden_records(SMALL_POLICY)
    diffs = compare(expected, got)
    assert not diffs, (
        "seeded evaluation differs from the golden file (if the change is deliberate, run "
        "`.venv/bin/python scripts/regen_golden.py`):\n" + "\n".join(diffs[:30])
    )
    # the golden cases are not degenerate: the scripted controller returns some balls and misses others
    outcomes = {r["outcome"] for case in expected.values() for r in case["records"]}
    assert "return" in outcomes and len(outcomes) >= 2


def test_compare_detects_a_changed_outcome():
    expected = load_golden(GOLDEN_FILE)
    name = next(iter(expected))
    changed = {k: {**v, "records": [dict(r) for r in v["records"]]} for k, v in expected.items()}
    rec = changed[name]["records"][0]
    rec["outcome"] = "net" if rec["outcome"] != "net" else "out"
    assert compare(expected, changed) and not compare(expected, expected)
