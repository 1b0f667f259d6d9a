"""Reproducible evaluation for CI: fixed seeded episodes of the scripted controller and the committed small policy.

:func:`golden_records` runs them; ``tests/golden/eval_golden.json`` holds the expected records and
``tests/test_agents_golden.py`` compares outcome and hit exactly (landing error to :data:`LANDING_TOL_M`, a margin far
below any change of behaviour). Regenerate on purpose, after a deliberate change of the world, the envs or the
policy, with::

    .venv/bin/python scripts/regen_golden.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SMALL_POLICY = Path(__file__).resolve().parent / "policies" / "small_sac.zip"
GOLDEN_FILE = ROOT / "tests" / "golden" / "eval_golden.json"

#: What the golden file covers: (name, policy, env id, observation mode, serve preset, first seed, episodes).
CASES: tuple[tuple[str, str, str, str, str, int, int], ...] = (
    ("scripted_adaptive_paper", "scripted", "PingPong-v0", "adaptive", "paper", 0, 25),
    ("scripted_oracle_mixed", "scripted", "PingPong-v0", "oracle", "mixed", 100, 15),
    ("small_sac_adaptive_paper", "small_sac", "PingPong-v0", "adaptive", "paper", 0, 25),
)
#: Landing-error tolerance [m]: the torch policy's kernels differ by CPU (by tens of micrometres in a landing); a
#: change of behaviour moves landings by centimetres or flips outcomes.
LANDING_TOL_M = 1e-3


def _compact(rec: dict[str, Any]) -> dict[str, Any]:
    le = rec.get("landing_error_m", math.nan)
    return {
        "seed": rec["seed"],
        "outcome": rec["outcome"],
        "hit": rec["hit"],
        "landing_error_m": None if le is None or not math.isfinite(le) else round(float(le), 6),
    }


def golden_records(policy_path: str | Path = SMALL_POLICY) -> dict[str, Any]:
    """Run every case of :data:`CASES`; returns ``{name: {env_id, obs_mode, serve, seed, episodes, records}}``."""
    import warnings

    from agents.evaluation import evaluate

    out: dict[str, Any] = {}
    for name, policy, env_id, obs_mode, serve, seed, episodes in CASES:
        kw: dict[str, Any] = dict(env_id=env_id, obs_mode=obs_mode, serve=serve, episodes=episodes, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if policy == "scripted":
                summary, res = evaluate(policy="scripted", **kw)
            else:
                summary, res = evaluate(policy_path, **kw)
        out[name] = {
            "policy": policy,
            "env_id": env_id,
            "obs_mode": obs_mode,
            "serve": serve,
            "seed": seed,
            "episodes": episodes,
            "return_rate": summary["return_rate"],
            "records": [_compact(r) for r in res.records],
        }
    return out


def compare(expected: dict[str, Any], got: dict[str, Any]) -> list[str]:
    """Human-readable differences between two golden dicts (empty when they agree)."""
    diffs: list[str] = []
    for name in expected:
        if name not in got:
            diffs.append(f"{name}: missing")
            continue
        e, g = expected[name]["records"], got[name]["records"]
        if len(e) != len(g):
            diffs.append(f"{name}: {len(e)} episodes expected, {len(g)} run")
        for re_, rg in zip(e, g):
            for key in ("seed", "outcome", "hit"):
                if re_[key] != rg[key]:
                    diffs.append(f"{name} seed {re_['seed']}: {key} {re_[key]!r} expected, got {rg[key]!r}")
            a, b = re_["landing_error_m"], rg["landing_error_m"]
            if (a is None) != (b is None) or (a is not None and abs(a - b) > LANDING_TOL_M):
                diffs.append(f"{name} seed {re_['seed']}: landing_error_m {a} expected, got {b}")
    return diffs


def write_golden(path: str | Path = GOLDEN_FILE, policy_path: str | Path = SMALL_POLICY) -> dict[str, Any]:
    """Recompute and write the golden file; returns its content."""
    from agents.training import versions

    data = golden_records(policy_path)
    v = versions()
    doc = {
        "_comment": "expected seeded evaluation records; regenerate with .venv/bin/python scripts/regen_golden.py",
        "_versions": {
            k: v.get(k) for k in ("numpy", "torch", "stable_baselines3", "gymnasium", "pybullet", "git_commit")
        },
        **data,
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return doc


def load_golden(path: str | Path = GOLDEN_FILE) -> dict[str, Any]:
    """The cases of a golden file (its ``_comment`` and ``_versions`` left out)."""
    doc = json.loads(Path(path).read_text())
    return {k: v for k, v in doc.items() if not k.startswith("_")}
