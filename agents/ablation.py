"""Observation-mode ablation: how much is the predictor's accuracy worth in return rate?

Trains one policy per (observation mode, seed) at a fixed episode budget, in parallel processes, evaluates
each on the same seeded episodes, and writes into one folder (named after what produced it)::

    manifest.json        the AblationConfig, versions, command line, start/end time
    runs/<mode>_s<seed>/ a full training run each (see agents.training), plus eval.json and eval_episodes.csv
    results.csv          one row per run
    results.md           the table: per mode mean and spread over seeds
    return_vs_error.png  return rate against the predictor's measured hit-point error
    learning_curves.png  periodic-evaluation return rate against training episodes, mean and min-max band

Interrupted ablations resume: finished runs (with eval.json) are kept, half-done runs continue from their
newest checkpoint.
"""

from __future__ import annotations

import csv
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

#: Observation modes and the env id registered for each (one YAML key per id).
MODE_ENV_IDS: dict[str, str] = {
    "adaptive": "PingPong-v0",
    "fixed": "PingPongFixed-v0",
    "poly": "PingPongPoly-v0",
    "learned": "PingPongLearned-v0",
    "oracle": "PingPongOracle-v0",
    "raw": "PingPongRaw-v0",
}
#: The re-planning envs (pingpong_env.replan), one per mode: ``pingpong ablate --replan``.
REPLAN_MODE_ENV_IDS: dict[str, str] = {
    "adaptive": "PingPongReplan-v0",
    "fixed": "PingPongReplanFixed-v0",
    "poly": "PingPongReplanPoly-v0",
    "learned": "PingPongReplanLearned-v0",
    "oracle": "PingPongReplanOracle-v0",
    "raw": "PingPongReplanRaw-v0",
}
#: Per-episode info keys that hold the predictor's hit-point error [m], first found is used.
HIT_ERROR_KEYS: tuple[str, ...] = ("prediction_error_m", "pred_hit_error_m", "hit_point_error_m", "prediction_hit_error_m",
                                   "pred_hit_pos_error_m")


@dataclass
class AblationConfig:
    """What an ablation trains and measures. ``episodes`` is the training budget per run; ``replan``: in the
    re-planning envs (:data:`REPLAN_MODE_ENV_IDS`) instead of the one-step ones (``env_ids`` follows it)."""

    modes: tuple[str, ...] = tuple(MODE_ENV_IDS)
    seeds: tuple[int, ...] = (0, 1, 2)
    algo: str = "sac"
    episodes: int = 2000
    serve: str | None = "paper"
    eval_episodes: int = 200
    eval_seed: int = 0
    curve_eval_episodes: int = 100
    curve_points: int = 10
    jobs: int = 2
    out: str | None = None
    hyperparams_file: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    env_ids: dict[str, str] = field(default_factory=lambda: dict(MODE_ENV_IDS))
    replan: bool = False

    def __post_init__(self) -> None:
        if self.replan and self.env_ids == MODE_ENV_IDS:
            self.env_ids = dict(REPLAN_MODE_ENV_IDS)

    def validate(self) -> None:
        from agents.config import algo_class

        algo_class(self.algo)
        for m in self.modes:
            if m not in self.env_ids:
                raise ValueError(f"unknown observation mode {m!r}: accepted {', '.join(self.env_ids)}")
        if not self.modes:
            raise ValueError("modes: need at least one observation mode")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct and non-empty, got {list(self.seeds)}")
        if not 1 <= self.episodes <= 10_000_000:
            raise ValueError(f"episodes must be in 1..10000000, got {self.episodes}")
        if not 1 <= self.jobs <= 64:
            raise ValueError(f"jobs must be in 1..64, got {self.jobs}")
        if not 1 <= self.eval_episodes <= 1_000_000:
            raise ValueError(f"eval_episodes must be in 1..1000000, got {self.eval_episodes}")
        if not 1 <= self.curve_points <= 1000:
            raise ValueError(f"curve_points must be in 1..1000, got {self.curve_points}")

    def folder(self) -> Path:
        """The results folder: ``results/ablation_<algo>_<episodes>ep_<n>seeds_<serve>`` unless ``out`` is set."""
        if self.out:
            return Path(self.out)
        name = f"ablation_{self.algo}_{self.episodes}ep_{len(self.seeds)}seeds_{self.serve or 'default'}"
        return Path("results") / (name + ("_replan" if self.replan else ""))


def _job(job: dict[str, Any]) -> dict[str, Any]:
    """Train (or resume) one (mode, seed) run and evaluate it; runs in a worker process."""
    import torch

    from agents.config import TrainConfig, load_hyperparams, validate_hyperparams
    from agents.evaluation import evaluate
    from agents.training import read_state, train

    torch.set_num_threads(1)
    run_dir = Path(job["run_dir"])
    eval_path = run_dir / "eval.json"
    if eval_path.is_file():
        return json.loads(eval_path.read_text())
    t0 = time.perf_counter()
    state_path = run_dir / "state.json"
    state = read_state(run_dir)  # ValueError naming the file if it is corrupt
    if state and (run_dir / "checkpoints").is_dir():
        if not state.get("finished"):
            res = train(resume=run_dir)
            if res.interrupted:
                raise KeyboardInterrupt
    else:
        hp = load_hyperparams(job["algo"], job["env_id"], job["hyperparams_file"])
        hp.update(job["overrides"])
        hp = validate_hyperparams(job["algo"], hp, where=f"{job['algo']}[{job['env_id']}] with overrides")
        cfg = TrainConfig(env_id=job["env_id"], algo=job["algo"], serve=job["serve"], seed=job["seed"],
                          episodes=job["episodes"], out=str(run_dir), hyperparams=hp,
                          eval_every=max(1, job["episodes"] // job["curve_points"]),
                          eval_episodes=job["curve_eval_episodes"], progress=False)
        res = train(cfg, overwrite=True)
        if res.interrupted:
            raise KeyboardInterrupt
    summary, _ = evaluate(run_dir, env_id=job["env_id"], serve=job["serve"], episodes=job["eval_episodes"],
                          seed=job["eval_seed"], csv_path=run_dir / "eval_episodes.csv", which="final")
    from agents.training import portable_path

    for key in ("policy", "csv"):  # the record travels with the results: no absolute paths of this machine
        if summary.get(key):
            summary[key] = portable_path(summary[key], run_dir)
    summary.update(mode=job["mode"], seed=job["seed"], run=run_dir.name,
                   train_wall_s=json.loads(state_path.read_text()).get("wall_s"),
                   job_wall_s=time.perf_counter() - t0)
    summary["hit_point_error_mean_m"] = next(
        (summary.get(f"{k}_mean") for k in HIT_ERROR_KEYS if summary.get(f"{k}_mean") is not None), None)
    eval_path.write_text(json.dumps(summary, indent=1))
    return summary


def run_ablation(cfg: AblationConfig, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the ablation and write its table and plots; returns the per-mode summary."""
    from agents.training import portable_path, versions

    cfg.validate()
    root = cfg.folder()
    (root / "runs").mkdir(parents=True, exist_ok=True)
    # the per-run folders (models, replay buffers, TensorBoard) are big: keep them out of git
    (root / ".gitignore").write_text("runs/\n")
    manifest_path = root / "manifest.json"
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text()).get("config", {})
        mine = json.loads(json.dumps(asdict(cfg)))
        diff = [k for k in ("algo", "episodes", "serve", "eval_episodes", "eval_seed", "overrides", "env_ids")
                if old.get(k) != mine.get(k)]
        if diff:
            raise ValueError(f"{root} holds an ablation with different {', '.join(diff)}; choose another --out")
    config = asdict(cfg)
    config["out"] = portable_path(root.resolve(), root)  # "." : the manifest lives in the results folder
    if cfg.hyperparams_file:
        config["hyperparams_file"] = portable_path(Path(cfg.hyperparams_file).resolve(), root)
    manifest = {"config": config, "versions": versions(root), "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                                             time.gmtime())}
    manifest_path.write_text(json.dumps(manifest, indent=1))
    jobs = [dict(mode=m, env_id=cfg.env_ids[m], seed=s, algo=cfg.algo, episodes=cfg.episodes, serve=cfg.serve,
                 eval_episodes=cfg.eval_episodes, eval_seed=cfg.eval_seed, curve_points=cfg.curve_points,
                 curve_eval_episodes=cfg.curve_eval_episodes, hyperparams_file=cfg.hyperparams_file,
                 overrides=dict(cfg.overrides), run_dir=str(root / "runs" / f"{m}_s{s}"))
            for s in cfg.seeds for m in cfg.modes]
    results: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    todo = [j for j in jobs if not (Path(j["run_dir"]) / "eval.json").is_file()]
    for j in jobs:
        if j not in todo:
            results.append(json.loads((Path(j["run_dir"]) / "eval.json").read_text()))
    if progress and len(todo) < len(jobs):
        print(f"{len(jobs) - len(todo)} of {len(jobs)} runs already done in {root}", flush=True)
    if cfg.jobs == 1 or len(todo) <= 1:  # in this process: no pool to start
        for i, j in enumerate(todo, 1):
            results.append(_job(j))
            if progress:
                print(f"[{i}/{len(todo)}] {j['mode']} seed {j['seed']} done ({time.perf_counter() - t0:.0f} s)")
        todo = []
    if todo:
        with ProcessPoolExecutor(max_workers=max(1, min(cfg.jobs, len(todo))), mp_context=get_context("forkserver")) \
                as pool:
            futs = {pool.submit(_job, j): j for j in todo}
            try:
                for i, fut in enumerate(as_completed(futs), 1):
                    j = futs[fut]
                    r = fut.result()
                    results.append(r)
                    if progress:
                        rr = r.get("return_rate")
                        print(f"[{i}/{len(todo)}] {j['mode']} seed {j['seed']}: return rate "
                              f"{'n/a' if rr is None else f'{100 * rr:.1f} %'} ({time.perf_counter() - t0:.0f} s)",
                              flush=True)
            except KeyboardInterrupt:
                pool.shutdown(wait=True, cancel_futures=True)
                raise
    manifest["finished_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    manifest["wall_s_this_invocation"] = time.perf_counter() - t0
    manifest_path.write_text(json.dumps(manifest, indent=1))
    return write_report(root, cfg, results)


def _curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    path = run_dir / "evaluations.csv"
    eps, rr = [], []
    with path.open() as fh:
        for row in csv.DictReader(fh):
            if row["return_rate"] != "":
                eps.append(float(row["episodes"]))
                rr.append(float(row["return_rate"]))
    return np.array(eps), np.array(rr)


def _ms(values: list[float | None]) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def write_report(root: Path, cfg: AblationConfig, results: list[dict[str, Any]]) -> dict[str, Any]:
    """results.csv, results.md and the two plots from the per-run summaries."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = {m: i for i, m in enumerate(cfg.modes)}
    results = sorted(results, key=lambda r: (order.get(r["mode"], 99), r["seed"]))
    cols = ["mode", "seed", "episodes", "return_rate", "return_rate_lo", "return_rate_hi", "hit_rate",
            "landing_error_mean_m", "landing_error_returned_mean_m", "hit_point_error_mean_m", "train_wall_s"]
    with (root / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in results:
            ci = r.get("return_rate_ci95") or [None, None]
            row = {**r, "return_rate_lo": ci[0], "return_rate_hi": ci[1]}
            w.writerow(["" if row.get(c) is None else row.get(c) for c in cols])
    per_mode: dict[str, dict[str, Any]] = {}
    for m in cfg.modes:
        rs = [r for r in results if r["mode"] == m]
        if not rs:
            continue
        per_mode[m] = {
            "seeds": len(rs),
            "return_rate": _ms([r.get("return_rate") for r in rs]),
            "hit_rate": _ms([r.get("hit_rate") for r in rs]),
            "landing_error_mean_m": _ms([r.get("landing_error_mean_m") for r in rs]),
            "hit_point_error_mean_m": _ms([r.get("hit_point_error_mean_m") for r in rs]),
            "train_wall_s": _ms([r.get("train_wall_s") for r in rs]),
        }

    def pct(t: tuple[float, float]) -> str:
        return "n/a" if math.isnan(t[0]) else f"{100 * t[0]:.1f} ± {100 * t[1]:.1f}"

    def cm(t: tuple[float, float], scale: float = 100.0) -> str:
        return "n/a" if math.isnan(t[0]) else f"{scale * t[0]:.1f} ± {scale * t[1]:.1f}"

    lines = [f"# Observation-mode ablation ({cfg.algo.upper()}, {cfg.episodes} training episodes, "
             f"serve preset {cfg.serve}, {len(cfg.seeds)} seeds)", "",
             f"Each run evaluated on the same {cfg.eval_episodes} seeded episodes (seeds {cfg.eval_seed}.."
             f"{cfg.eval_seed + cfg.eval_episodes - 1}); mean ± sample sd over seeds.", "",
             "| mode | env id | seeds | return rate [%] | hit rate [%] | landing error [cm] | "
             "predictor hit-point error [mm] | train wall [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for m, d in per_mode.items():
        lines.append(f"| {m} | {cfg.env_ids[m]} | {d['seeds']} | {pct(d['return_rate'])} | {pct(d['hit_rate'])} | "
                     f"{cm(d['landing_error_mean_m'])} | {cm(d['hit_point_error_mean_m'], 1000.0)} | "
                     f"{d['train_wall_s'][0]:.0f} |")
    # the exact hyperparameters each mode was trained with (from the runs' config.yaml)
    import yaml

    used: dict[str, Any] = {}
    for m in per_mode:
        seed = next(r["seed"] for r in results if r["mode"] == m)
        cfg_path = root / "runs" / f"{m}_s{seed}" / "config.yaml"
        if cfg_path.is_file():
            used[cfg.env_ids[m]] = (yaml.safe_load(cfg_path.read_text()) or {}).get("hyperparams")
    (root / "hyperparams.yaml").write_text(yaml.safe_dump(used, sort_keys=False))
    lines += ["", f"Hyperparameters: hyperparams.yaml ({cfg.algo}); command and versions: manifest.json."]
    (root / "results.md").write_text("\n".join(lines) + "\n")

    # return rate against the predictor's hit-point error
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for m, d in per_mode.items():
        x, xe = d["hit_point_error_mean_m"]
        y, ye = d["return_rate"]
        if math.isnan(x):  # no predictor (raw frames): a level to compare with
            if not math.isnan(y):
                ax.axhline(100 * y, ls="--", color="grey", label=f"{m} (no predictor)")
            continue
        ax.errorbar(1000 * x, 100 * y, xerr=1000 * xe, yerr=100 * ye, fmt="o", capsize=3, label=m)
        for r in results:
            if r["mode"] == m and r.get("hit_point_error_mean_m") is not None:
                ax.plot(1000 * r["hit_point_error_mean_m"], 100 * r["return_rate"], ".", color="grey", alpha=0.5)
    ax.set_xlabel("predictor hit-point error, mean [mm]")
    ax.set_ylabel("return rate [%]")
    ax.set_title(f"{cfg.algo.upper()}, {cfg.episodes} training episodes, serve {cfg.serve}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(root / "return_vs_error.png", dpi=120)
    plt.close(fig)

    # learning curves with seed bands
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for m in per_mode:
        curves = [_curve(root / "runs" / f"{m}_s{r['seed']}") for r in results if r["mode"] == m]
        curves = [c for c in curves if c[0].size]
        if not curves:
            continue
        grid = np.unique(np.concatenate([c[0] for c in curves]))
        ys = np.array([np.interp(grid, c[0], c[1]) for c in curves])
        line, = ax.plot(grid, 100 * ys.mean(0), label=m)
        ax.fill_between(grid, 100 * ys.min(0), 100 * ys.max(0), color=line.get_color(), alpha=0.2)
    ax.set_xlabel("training episodes")
    ax.set_ylabel(f"return rate on {cfg.curve_eval_episodes} eval episodes [%]")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(root / "learning_curves.png", dpi=120)
    plt.close(fig)
    clean = {m: {k: (v if not isinstance(v, tuple) else [None if math.isnan(x) else x for x in v])
                 for k, v in d.items()} for m, d in per_mode.items()}
    return {"folder": str(root), "runs": len(results), "per_mode": clean,
            "table": str(root / "results.md"), "csv": str(root / "results.csv"),
            "plots": [str(root / "return_vs_error.png"), str(root / "learning_curves.png")]}
