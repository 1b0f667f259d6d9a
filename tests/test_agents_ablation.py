"""Ablation: trains and evaluates each mode over seeds in parallel, writes table + plots, resumes what is done."""

from __future__ import annotations

import csv
import json
import warnings

import pytest

from agents.ablation import AblationConfig, run_ablation


@pytest.mark.slow
def test_tiny_ablation_writes_results_and_resumes(tmp_path):
    cfg = AblationConfig(modes=("oracle", "raw"), seeds=(0,), episodes=12, eval_episodes=6, curve_points=2,
                         curve_eval_episodes=3, jobs=2, out=str(tmp_path / "abl"),
                         overrides={"learning_starts": 4, "policy_kwargs": {"net_arch": [16, 16]}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rep = run_ablation(cfg, progress=False)
    root = tmp_path / "abl"
    for name in ("manifest.json", "results.csv", "results.md", "return_vs_error.png", "learning_curves.png"):
        assert (root / name).is_file(), name
    rows = list(csv.DictReader((root / "results.csv").open()))
    assert sorted((r["mode"], r["seed"]) for r in rows) == [("oracle", "0"), ("raw", "0")]
    # the oracle observation is the truth: its measured hit-point error is zero; raw has no predictor
    assert rep["per_mode"]["oracle"]["hit_point_error_mean_m"][0] == pytest.approx(0.0, abs=1e-9)
    assert rep["per_mode"]["raw"]["hit_point_error_mean_m"][0] is None
    for r in rows:
        ev = json.loads((root / "runs" / f"{r['mode']}_s{r['seed']}" / "eval.json").read_text())
        assert ev["episodes"] == 6 and sum(ev["outcomes"].values()) == 6
        assert float(r["return_rate"]) == ev["return_rate"]
    # the records travel: no absolute path of this machine in the manifest or a run's records
    def strings(x):
        if isinstance(x, dict):
            return [s for v in x.values() for s in strings(v)]
        if isinstance(x, list):
            return [s for v in x for s in strings(v)]
        return [x] if isinstance(x, str) else []

    records = [root / "manifest.json"] + sorted(root.glob("runs/*/eval.json")) + sorted(root.glob("runs/*/versions.json"))
    for path in records:
        found = [s for s in strings(json.loads(path.read_text())) if s.startswith("/") or str(tmp_path) in s]
        assert not found, (path.name, found)
    assert json.loads((root / "manifest.json").read_text())["config"]["out"] == "."
    # interrupted / repeated: finished runs are kept, a run without its evaluation is evaluated again only
    mtimes = {p: p.stat().st_mtime_ns for p in root.glob("runs/*/state.json")}
    (root / "runs" / "raw_s0" / "eval.json").unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        run_ablation(AblationConfig(**{**cfg.__dict__, "jobs": 1}), progress=False)
    assert {p: p.stat().st_mtime_ns for p in root.glob("runs/*/state.json")} == mtimes
    assert (root / "runs" / "raw_s0" / "eval.json").is_file()
    # a different budget in the same folder is refused
    with pytest.raises(ValueError, match="different episodes"):
        run_ablation(AblationConfig(**{**cfg.__dict__, "episodes": 13}), progress=False)


def test_bad_ablation_config_names_the_field():
    with pytest.raises(ValueError, match=r"unknown observation mode 'kalman'"):
        AblationConfig(modes=("kalman",)).validate()
    with pytest.raises(ValueError, match=r"seeds must be distinct"):
        AblationConfig(seeds=(1, 1)).validate()
    with pytest.raises(ValueError, match=r"jobs must be in 1..64"):
        AblationConfig(jobs=0).validate()


def test_replan_ablation_trains_the_replanning_ids():
    cfg = AblationConfig(modes=("adaptive", "raw"), replan=True, serve="mixed")
    assert cfg.env_ids["adaptive"] == "PingPongReplan-v0" and cfg.env_ids["raw"] == "PingPongReplanRaw-v0"
    assert cfg.folder().name == "ablation_sac_2000ep_3seeds_mixed_replan"
