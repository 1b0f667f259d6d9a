"""Observation-mode ablation and accuracy sweeps: how much is the predictor's accuracy worth in return rate?

A sweep is the grid of observation mode x env settings x seed. Every trial trains one policy at a fixed
episode budget (:func:`agents.training.train`) and evaluates it on the same seeded episodes
(:func:`agents.evaluation.evaluate`). The env settings are dotted paths into the env's
:class:`pingpong_env.task.TaskConfig` (``camera.noise_std``, ``camera.rate_hz``, ``camera.latency``,
``camera.dropout``, ``camera.outlier_prob``, ``decision_x``: the accuracy axes, :data:`ACCURACY_KEYS`; any other
leaf of the config too; ``randomize``, a value per trial: ``--grid randomize=null,default`` trains without and
with the randomised physics of :data:`pingpong_env.task.DEFAULT_RANDOMIZATION`, ``--grid
'randomize.world.aero.c_d=[[0.45, 0.49], [0.40, 0.50]]'`` sweeps one range), checked by building the config
before any trial starts and handed to the env as its ``config=`` keyword.

The trials run on Ray Tune (``tune.Tuner`` with one ``tune.grid_search`` per axis, one CPU per trial): on a
local Ray started for the sweep with ``jobs`` CPUs, or on an existing cluster (``address``; the results folder
must then be on a file system all its nodes share). Tune reuses a trial's worker for the next trial (torch and
the envs are imported once per worker). An interrupted sweep (Ctrl-C: Tune saves its state and stops the running
trials, giving them up to 10 s) resumes with the same command: Tune restores its experiment
(``tune.Tuner.restore``) from the results folder; a trial it restarts continues its run folder's newest
checkpoint (or, trained already, is only evaluated). A trial that crashes is recorded as failed with its error, and the
sweep goes on. One folder (named after what produced it) holds::

    manifest.json          the AblationConfig, versions, command line, start/end time, Ray address
    runs/<trial>/          a full training run each (see agents.training), plus eval.json and eval_episodes.csv
                           (<trial>: <mode>_s<seed>, then _<key>=<value> per swept setting); error.json if it failed
    tune/sweep/            Tune's experiment folder (what a restore reads)
    results.csv            one row per trial: one column per swept key, status and error at the end
    results.md             the table: per mode (and setting) mean and spread over seeds, failed trials
    return_vs_error.png    return rate against the predictor's measured hit-point error, every trial, per mode
    return_vs_setting.png  return rate against each swept setting (one panel per key, one line per mode)
    learning_curves.png    periodic-evaluation return rate against training episodes, mean and min-max band

A sweep file (``pingpong ablate --sweep FILE``, :func:`load_sweep`) is a YAML mapping of the same fields, e.g.
``{obs_mode: [adaptive, oracle], seeds: [0, 1], grid: {camera.noise_std: [0, 0.005]}, episodes: 500}``.
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
import os
import socket
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pingpong_env.observations import OBS_MODES
from pingpong_env.task import ACCURACY_KEYS, task_config_with

#: The observation modes a sweep compares by default (``obs_mode=`` of the env; any of ``OBS_MODES`` may be given).
ABLATION_MODES: tuple[str, ...] = ("adaptive", "fixed", "poly", "learned", "oracle", "raw")
#: The env a sweep trains in: the one-step env, or with ``replan`` the re-planning one (pingpong_env.replan).
ENV_ID, REPLAN_ENV_ID = "PingPong-v0", "PingPongReplan-v0"
#: Per-episode info keys that hold the predictor's hit-point error [m], first found is used.
#: (a re-planning env's first decision's before its last one's: the accuracy at the one-step env's decision)
HIT_ERROR_KEYS: tuple[str, ...] = (
    "prediction_first_error_m",
    "prediction_error_m",
    "pred_hit_error_m",
    "hit_point_error_m",
    "prediction_hit_error_m",
    "pred_hit_pos_error_m",
)
#: A re-planning env's hit-point error at its last decision, the prediction its final stroke was aimed on (the mean
#: of ``info["prediction_error_m"]`` in the trial's eval.json): ``last_hit_point_error_mean_m`` of a --replan report.
LAST_HIT_ERROR_KEY = "prediction_error_m_mean"
#: ... and its bounce-point error [m] (the env's ``info["prediction_bounce_error_m"]``).
BOUNCE_ERROR_KEYS: tuple[str, ...] = ("prediction_first_bounce_error_m", "prediction_bounce_error_m")
#: The keys a sweep file may hold (:func:`load_sweep`): AblationConfig fields, ``obs_mode`` for ``modes``, ``hp``
#: for ``overrides`` and ``config`` for ``hyperparams_file`` (as the command line names them).
SWEEP_FILE_KEYS: tuple[str, ...] = (
    "obs_mode",
    "seeds",
    "grid",
    "algo",
    "episodes",
    "serve",
    "eval_episodes",
    "eval_seed",
    "curve_eval_episodes",
    "curve_points",
    "jobs",
    "out",
    "config",
    "hp",
    "replan",
    "address",
)
#: Sweep-file keys renamed in 0.2.0 (still read, with a FutureWarning naming the new key).
RENAMED_SWEEP_KEYS: dict[str, str] = {"modes": "obs_mode"}
#: Where Tune keeps its experiment inside the results folder: ``<folder>/tune/sweep``.
TUNE_DIR, TUNE_NAME = "tune", "sweep"
#: Settings the sweep cannot vary through the env's config (another option owns them).
_NOT_SWEPT = {"serve": "--serve (serve=) sets the preset of every trial"}


@dataclass
class AblationConfig:
    """What a sweep trains and measures. ``episodes`` is the training budget per trial; ``grid`` maps dotted
    :class:`pingpong_env.task.TaskConfig` paths to the values swept (every combination, for every mode and
    seed); ``modes``: the observation modes (:data:`ABLATION_MODES`); ``replan``: in the re-planning env
    (:data:`REPLAN_ENV_ID`) instead of the one-step one (``env_id`` follows it). ``jobs``: CPUs of the local Ray
    (one trial each); ``address``: run on that existing Ray cluster instead (``host:port``, ``ray://host:port`` or
    ``auto``)."""

    modes: tuple[str, ...] = ABLATION_MODES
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
    env_id: str | None = None
    replan: bool = False
    grid: dict[str, list[Any]] = field(default_factory=dict)
    address: str | None = None

    def __post_init__(self) -> None:
        if self.env_id is None:
            self.env_id = REPLAN_ENV_ID if self.replan else ENV_ID
        self.modes, self.seeds = tuple(self.modes), tuple(self.seeds)
        if isinstance(self.grid, dict):  # lists, as YAML and JSON give them (tuples: one value per axis)
            self.grid = {
                k: [list(x) if isinstance(x, tuple) else x for x in v] if isinstance(v, (list, tuple)) else v
                for k, v in self.grid.items()
            }

    def validate(self) -> None:
        """ValueError naming the field (and the accepted values) for anything a trial would fail on; the grid is
        checked by building the env's TaskConfig of every combination."""
        from agents.config import algo_class

        algo_class(self.algo)
        if not self.modes:
            raise ValueError("modes: need at least one observation mode")
        for m in self.modes:
            if m not in OBS_MODES:
                raise ValueError(f"unknown observation mode {m!r}: accepted {', '.join(OBS_MODES)}")
        if len(set(self.modes)) != len(self.modes):
            raise ValueError(f"modes must be distinct, got {list(self.modes)}")
        if (
            not self.seeds
            or len(set(self.seeds)) != len(self.seeds)
            or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**31 for s in self.seeds)
        ):
            raise ValueError(f"seeds must be distinct and non-empty, integers in 0..2**31-1, got {list(self.seeds)}")
        if not 1 <= self.episodes <= 10_000_000:
            raise ValueError(f"episodes must be in 1..10000000, got {self.episodes}")
        if not 1 <= self.jobs <= 64:
            raise ValueError(f"jobs must be in 1..64, got {self.jobs}")
        if not 1 <= self.eval_episodes <= 1_000_000:
            raise ValueError(f"eval_episodes must be in 1..1000000, got {self.eval_episodes}")
        if not 1 <= self.curve_points <= 1000:
            raise ValueError(f"curve_points must be in 1..1000, got {self.curve_points}")
        check_grid(self.grid)

    def trials(self) -> list[dict[str, Any]]:
        """Every (mode, seed, settings) of the sweep, seeds outermost, then settings, then modes."""
        keys = list(self.grid)
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*(self.grid[k] for k in keys))]
        return [{"mode": m, "seed": s, "settings": c} for s in self.seeds for c in combos for m in self.modes]

    def folder(self) -> Path:
        """The results folder: ``results/ablation_<algo>_<episodes>ep_<n>seeds_<serve>`` (``_replan``,
        ``_sweep_<keys>`` appended) unless ``out`` is set."""
        if self.out:
            return Path(self.out)
        name = f"ablation_{self.algo}_{self.episodes}ep_{len(self.seeds)}seeds_{self.serve or 'default'}"
        if self.grid:
            name += "_sweep_" + "_".join(k.replace(".", "-") for k in self.grid)
        return Path("results") / (name + ("_replan" if self.replan else ""))


def check_grid(grid: Any) -> None:
    """ValueError unless ``grid`` maps known TaskConfig paths to non-empty lists of distinct values that the
    config accepts, alone and in every combination (the message names the key and the accepted keys, or the
    dataclass's own field and range)."""
    if not isinstance(grid, dict):
        raise ValueError(f"grid must be a mapping of dotted TaskConfig paths to lists of values, got {grid!r}")
    for key, values in grid.items():
        if key in _NOT_SWEPT:
            raise ValueError(f"grid key {key!r} cannot be swept: {_NOT_SWEPT[key]}")
        if not isinstance(values, list) or not values:
            raise ValueError(f"grid key {key!r}: expected a non-empty list of values, got {values!r}")
        if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
            raise ValueError(f"grid key {key!r}: values must be distinct, got {values!r}")
        for v in values:
            try:
                task_config_with({key: v})
            except ValueError as exc:
                raise ValueError(f"grid {key}={v!r}: {exc} (accuracy axes: {', '.join(ACCURACY_KEYS)})") from None
    keys = list(grid)
    for vals in itertools.product(*(grid[k] for k in keys)):
        combo = dict(zip(keys, vals))
        try:
            task_config_with(combo)
        except ValueError as exc:
            raise ValueError(f"grid combination {combo}: {exc}") from None


def parse_grid(items: list[str] | None) -> dict[str, list[Any]]:
    """``["camera.noise_std=0,0.002,0.005", "decision_x=[-0.3, 0.0]"]`` from the command line: comma-separated
    values (each parsed as YAML), or one YAML list (``[[0.001, 0.001, 0.004], 0.002]`` for per-axis values)."""
    import yaml

    from agents.config import parse_overrides

    out: dict[str, list[Any]] = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--grid {item!r}: expected KEY=V1,V2,... (e.g. camera.noise_std=0,0.002,0.005)")
        key, text = (s.strip() for s in item.split("=", 1))
        if not key or not text:
            raise ValueError(f"--grid {item!r}: expected KEY=V1,V2,... with a key and at least one value")
        if text.startswith("["):
            try:
                values = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise ValueError(f"--grid {item!r}: not a YAML list ({exc})") from None
            values = [float(v) if isinstance(v, str) and _is_float(v) else v for v in values]
        else:
            parts = [p.strip() for p in text.split(",")]
            if any(not p for p in parts):
                raise ValueError(f"--grid {item!r}: empty value in {text!r}")
            values = [parse_overrides([f"v={p}"])["v"] for p in parts]
        out[key] = values
    return out


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def load_sweep(path: str | Path) -> dict[str, Any]:
    """The AblationConfig keyword arguments in the sweep file ``path`` (a YAML mapping of :data:`SWEEP_FILE_KEYS`;
    ``obs_mode`` a list or comma-separated string, ``seeds`` a list or a count; the old ``modes`` with a
    FutureWarning); ValueError naming the file and the
    key otherwise."""
    from agents.config import read_yaml_mapping

    path = Path(path)
    doc = read_yaml_mapping(path, "sweep file")
    from predictor.compat import warn_renamed

    for old, new in RENAMED_SWEEP_KEYS.items():
        if old in doc:
            if new in doc:
                raise ValueError(f"sweep file {path}: both {old!r} and {new!r}; keep {new!r}")
            warn_renamed(f"sweep file {path} key", old, new)
            doc[new] = doc.pop(old)
    unknown = sorted(set(map(str, doc)) - set(SWEEP_FILE_KEYS))
    if unknown:
        raise ValueError(
            f"sweep file {path}: unknown key(s) {', '.join(map(repr, unknown))}; accepted: {', '.join(SWEEP_FILE_KEYS)}"
        )
    out: dict[str, Any] = {}
    for key, value in doc.items():
        where = f"sweep file {path}: key {key!r}"
        if key == "obs_mode":
            if isinstance(value, str):
                value = [m.strip() for m in value.split(",") if m.strip()]
            if not isinstance(value, list) or not all(isinstance(m, str) for m in value):
                raise ValueError(f"{where} must be a list of observation modes, got {value!r}")
            out["modes"] = tuple(value)
        elif key == "seeds":
            if isinstance(value, int) and not isinstance(value, bool):
                if not 1 <= value <= 100:
                    raise ValueError(f"{where}: a count of seeds must be in 1..100, got {value}")
                value = list(range(value))
            if not isinstance(value, list) or not all(isinstance(s, int) and not isinstance(s, bool) for s in value):
                raise ValueError(f"{where} must be a list of integer seeds or a count, got {value!r}")
            out["seeds"] = tuple(value)
        elif key == "grid":
            if not isinstance(value, dict):
                raise ValueError(f"{where} must map dotted TaskConfig paths to lists of values, got {value!r}")
            out["grid"] = {str(k): v if isinstance(v, list) else [v] for k, v in value.items()}
        elif key == "hp":
            if not isinstance(value, dict):
                raise ValueError(f"{where} must be a mapping of hyperparameter overrides, got {value!r}")
            out["overrides"] = dict(value)
        elif key == "config":
            out["hyperparams_file"] = str(
                (path.parent / str(value))
                if not Path(str(value)).is_absolute() and not Path(str(value)).exists()
                else value
            )
        else:
            expected = {
                "algo": str,
                "serve": (str, type(None)),
                "out": str,
                "address": (str, type(None)),
                "replan": bool,
            }.get(key, int)
            if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
                raise ValueError(f"{where}: wrong type, got {value!r}")
            out[key] = value
    return out


# ------------------------------------------------------------------------------------------------- trials


def _value_text(value: Any) -> str:
    """A swept value as text for run names and plot ticks: a list as ``a,b``, a mapping (a ``randomize`` axis's
    ranges) as ``key:a,b+key:a,b``."""
    if isinstance(value, dict):
        return "+".join(f"{k}:{_value_text(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ",".join(_value_text(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def run_name(mode: str, seed: int, settings: dict[str, Any] | None = None) -> str:
    """The run folder's name: ``<mode>_s<seed>`` then ``_<key>=<value>`` per swept setting."""
    return f"{mode}_s{seed}" + "".join(f"_{k}={_value_text(v)}" for k, v in (settings or {}).items())


def trial_summary(job: dict[str, Any], mode: str, seed: int, settings: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """Train (or continue) one trial's run and evaluate it; the summary written as eval.json."""
    from agents.config import TrainConfig, load_hyperparams, validate_hyperparams
    from agents.evaluation import evaluate
    from agents.training import portable_path, read_state, train

    eval_path = run_dir / "eval.json"
    if eval_path.is_file():  # finished before Tune recorded it (or by a runner before Tune): keep it
        return json.loads(eval_path.read_text())
    t0 = time.perf_counter()
    from agents.config import split_env_id

    env_id = job["env_id"] if "env_id" in job else split_env_id(job["env_ids"][mode])[0]  # or a sweep of 0.1
    try:
        state = read_state(run_dir)  # ValueError naming the file if it is corrupt
    except ValueError as exc:  # the hint for `pingpong train` (--overwrite) is not ablate's way to redo a trial
        msg = str(exc).replace(
            "or start the run again with --overwrite",
            f"or delete {run_dir} and run the same ablate command with --retry-failed",
        )
        raise ValueError(msg) from None
    if state and (run_dir / "checkpoints").is_dir():  # a trial Tune restarts continues its newest checkpoint
        if not state.get("finished"):
            res = train(resume=run_dir)
            if res.interrupted:
                raise KeyboardInterrupt
    else:
        hp = load_hyperparams(job["algo"], env_id, job["hyperparams_file"], obs_mode=mode)
        hp.update(job["overrides"])
        hp = validate_hyperparams(job["algo"], hp, where=f"{job['algo']}[{env_id} obs_mode={mode}] with overrides")
        cfg = TrainConfig(
            env_id=env_id,
            obs_mode=mode,
            algo=job["algo"],
            serve=job["serve"],
            seed=seed,
            episodes=job["episodes"],
            out=str(run_dir),
            hyperparams=hp,
            eval_every_episodes=max(1, job["episodes"] // job["curve_points"]),
            eval_episodes=job["curve_eval_episodes"],
            progress=False,
            torch_threads=1,
            env_kwargs={"config": dict(settings)} if settings else {},
        )
        res = train(cfg, overwrite=True)
        if res.interrupted:
            raise KeyboardInterrupt
    summary, _ = evaluate(
        run_dir,
        env_id=env_id,
        serve=job["serve"],
        episodes=job["eval_episodes"],
        seed=job["eval_seed"],
        csv_path=run_dir / "eval_episodes.csv",
        which="final",
    )
    for key in ("policy", "csv"):  # the record travels with the results: no absolute paths of this machine
        if summary.get(key):
            summary[key] = portable_path(summary[key], run_dir)
    summary.update(
        mode=mode,
        seed=seed,
        settings=dict(settings),
        run=run_dir.name,
        train_wall_s=json.loads((run_dir / "state.json").read_text()).get("wall_s"),
        job_wall_s=time.perf_counter() - t0,
    )
    for name, keys in (("hit_point_error_mean_m", HIT_ERROR_KEYS), ("bounce_error_mean_m", BOUNCE_ERROR_KEYS)):
        summary[name] = next((summary.get(f"{k}_mean") for k in keys if summary.get(f"{k}_mean") is not None), None)
    eval_path.write_text(json.dumps(summary, indent=1))
    return summary


def ablation_trial(config: dict[str, Any]) -> None:
    """One Tune trial: ``config`` holds ``mode``, ``seed``, ``settings`` (the swept TaskConfig paths) and ``job``
    (the sweep's constants, ``root``: the results folder as an absolute path, so Ray's working directory does
    not matter). Trains with torch threads 1, writes ``eval.json`` (or ``error.json``) into its run folder and
    reports return rate and hit-point error to Tune."""
    import torch
    from ray import tune

    torch.set_num_threads(1)
    job, mode, seed = config["job"], config["mode"], int(config["seed"])
    settings = dict(config.get("settings") or {})
    run_dir = Path(job["root"]) / "runs" / run_name(mode, seed, settings)
    run_dir.mkdir(parents=True, exist_ok=True)
    err_path = run_dir / "error.json"
    err_path.unlink(missing_ok=True)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # means of empty slices in short evaluations
            summary = trial_summary(job, mode, seed, settings, run_dir)
    except Exception as exc:
        err_path.write_text(
            json.dumps(
                {"mode": mode, "seed": seed, "settings": settings, "error": f"{type(exc).__name__}: {exc}"}, indent=1
            )
        )
        raise
    tune.report(
        {
            k: (math.nan if summary.get(k) is None else float(summary[k]))
            for k in ("return_rate", "hit_rate", "hit_point_error_mean_m", "bounce_error_mean_m")
        }
    )


# ----------------------------------------------------------------------------------------------- Ray / Tune


def _quiet_ray() -> None:
    """Keep Ray's and Tune's own reporting out of the human output (the sweep prints one line per trial)."""
    os.environ.setdefault("RAY_CHDIR_TO_TRIAL_DIR", "0")  # trials write by absolute path; keep the cwd anyway
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # with verbose=0: no progress tables
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    os.environ.setdefault("TUNE_DISABLE_AUTO_CALLBACK_LOGGERS", "1")  # no CSV/JSON/TensorBoard loggers per trial


def _check_address(address: str) -> None:
    """ValueError unless something answers at ``address`` (``host:port`` or ``ray://host:port``; ``auto`` is left
    to Ray), so that a typo fails at once instead of after Ray's connection retries."""
    if address == "auto":
        return
    text = address.split("://", 1)[1] if "://" in address else address
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(
            f"--address {address!r}: expected HOST:PORT of a Ray cluster's head (e.g. 127.0.0.1:6379), "
            f"ray://HOST:PORT or auto"
        )
    try:
        with socket.create_connection((host, int(port)), timeout=5.0):
            pass
    except OSError as exc:
        raise ValueError(
            f"--address {address}: no Ray cluster reachable there ({exc.strerror or exc}); start one "
            f"with `ray start --head --port {port}`, or leave --address out for a local Ray"
        ) from None


def _connect(cfg: AblationConfig) -> bool:
    """Connect to (``address``) or start (``jobs`` CPUs) Ray; True when this call did and must shut it down."""
    _quiet_ray()
    import ray

    if ray.is_initialized():  # a caller's own Ray session: use it as it is
        return False
    kw: dict[str, Any] = dict(
        log_to_driver=False, logging_level=logging.ERROR, runtime_env={"env_vars": {"RAY_CHDIR_TO_TRIAL_DIR": "0"}}
    )
    if cfg.address:
        _check_address(cfg.address)
        try:
            ray.init(address=cfg.address, **kw)
        except (ConnectionError, RuntimeError, TimeoutError) as exc:
            raise ValueError(
                f"--address {cfg.address}: could not join the Ray cluster there ({type(exc).__name__}: {exc})"
            ) from None
    else:
        ray.init(address="local", num_cpus=cfg.jobs, include_dashboard=False, object_store_memory=100 * 2**20, **kw)
    for name in ("ray", "ray.tune", "ray.train", "ray.air", "ray.data"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return True


def _param_space(cfg: AblationConfig, root: Path) -> dict[str, Any]:
    from ray import tune

    job = dict(
        root=str(root.resolve()),
        env_id=cfg.env_id,
        algo=cfg.algo,
        episodes=cfg.episodes,
        serve=cfg.serve,
        eval_episodes=cfg.eval_episodes,
        eval_seed=cfg.eval_seed,
        curve_points=cfg.curve_points,
        curve_eval_episodes=cfg.curve_eval_episodes,
        hyperparams_file=None if cfg.hyperparams_file is None else str(Path(cfg.hyperparams_file).resolve()),
        overrides=dict(cfg.overrides),
    )
    return {
        "mode": tune.grid_search(list(cfg.modes)),
        "seed": tune.grid_search(list(cfg.seeds)),
        "settings": {k: tune.grid_search(list(v)) for k, v in cfg.grid.items()},
        "job": job,
    }


def _trial_record(root: Path, trial: dict[str, Any], errors: dict[str, str]) -> dict[str, Any]:
    """The trial's eval.json summary (status ok), or a failed / not-run row with its error."""
    name = run_name(trial["mode"], trial["seed"], trial["settings"])
    run_dir = root / "runs" / name
    base = {"mode": trial["mode"], "seed": trial["seed"], "settings": dict(trial["settings"]), "run": name}
    if (run_dir / "eval.json").is_file():
        return {**json.loads((run_dir / "eval.json").read_text()), **base, "status": "ok"}
    if (run_dir / "error.json").is_file():
        return {**base, "status": "failed", "error": json.loads((run_dir / "error.json").read_text()).get("error")}
    if name in errors:
        return {**base, "status": "failed", "error": errors[name]}
    return {**base, "status": "not run"}


def run_ablation(cfg: AblationConfig, progress: bool = True, retry_failed: bool = False) -> dict[str, Any]:
    """Run (or, from its Tune experiment in the results folder, resume) the sweep on Ray Tune and write its table
    and plots; returns the per-mode summary (``interrupted`` True when trials are left to run). Bad input
    (config, grid, an unreachable ``address``) raises ValueError before any trial starts. ``retry_failed``: on a
    resume, run the trials that failed again."""
    from agents.training import portable_path, versions

    cfg.validate()
    root = cfg.folder()
    manifest_path = root / "manifest.json"
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text()).get("config", {})
        mine = json.loads(json.dumps(asdict(cfg)))
        keys = ["algo", "episodes", "serve", "eval_episodes", "eval_seed", "overrides"]
        keys += ["env_id"] if "env_id" in old else []  # a sweep of 0.1 named one id per mode
        if (root / TUNE_DIR / TUNE_NAME).is_dir():  # Tune restores its own grid: it cannot change
            keys += ["modes", "seeds", "grid"]
        diff = [k for k in keys if old.get(k, {} if k == "grid" else None) != mine.get(k)]
        if diff:
            raise ValueError(f"{root} holds an ablation with different {', '.join(diff)}; choose another --out")
    own_ray = _connect(cfg)  # ValueError for an unreachable cluster, before anything is written
    try:
        import ray
        from ray import tune

        (root / "runs").mkdir(parents=True, exist_ok=True)
        # the per-run folders (models, replay buffers, TensorBoard) and Tune's state are big: keep them out of git
        (root / ".gitignore").write_text("runs/\ntune/\n")
        config = asdict(cfg)
        config["out"] = portable_path(root.resolve(), root)  # "." : the manifest lives in the results folder
        if cfg.hyperparams_file:
            config["hyperparams_file"] = portable_path(Path(cfg.hyperparams_file).resolve(), root)
        manifest = {
            "config": config,
            "versions": {**versions(root), "ray": ray.__version__},
            "tune_experiment": f"{TUNE_DIR}/{TUNE_NAME}",
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        manifest_path.write_text(json.dumps(manifest, indent=1))
        trials = cfg.trials()
        done = sum(
            (root / "runs" / run_name(t["mode"], t["seed"], t["settings"]) / "eval.json").is_file() for t in trials
        )
        trainable = tune.with_resources(ablation_trial, {"cpu": 1})
        exp = (root / TUNE_DIR / TUNE_NAME).resolve()
        from agents import tune_progress

        tune_progress.start(progress, len(trials), done, lambda c: run_name(c["mode"], c["seed"], c.get("settings")))
        t0 = time.perf_counter()
        if tune.Tuner.can_restore(str(exp)):
            if progress:
                print(f"resuming the sweep in {root} ({done} of {len(trials)} trials done)", file=sys.stderr)
            tuner = tune.Tuner.restore(
                str(exp),
                trainable=trainable,
                resume_unfinished=True,
                resume_errored=False,
                restart_errored=retry_failed,
            )
        else:
            tuner = tune.Tuner(
                trainable,
                param_space=_param_space(cfg, root),
                # reuse_actors: a worker trains trial after trial, importing torch & co. once
                tune_config=tune.TuneConfig(max_concurrent_trials=None if cfg.address else cfg.jobs, reuse_actors=True),
                run_config=tune.RunConfig(
                    storage_path=str(exp.parent),
                    name=TUNE_NAME,
                    verbose=0,
                    callbacks=[tune_progress.TrialProgress()],
                    log_to_file=True,
                    failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
                ),
            )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            grid = tuner.fit()
        errors: dict[str, str] = {}
        for r in grid:
            if r.error is not None and r.config:
                c = r.config
                errors[run_name(c["mode"], c["seed"], c.get("settings"))] = f"{type(r.error).__name__}: {r.error}"
        gcs = ray.get_runtime_context().gcs_address
    finally:
        if own_ray:
            import ray

            ray.shutdown()
    results = [_trial_record(root, t, errors) for t in trials]
    manifest["finished_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    manifest["wall_s_this_invocation"] = time.perf_counter() - t0
    manifest["ray"] = {
        "address": cfg.address or ("local" if own_ray else "the caller's Ray session"),
        "started_here": own_ray,
    }
    manifest_path.write_text(json.dumps(manifest, indent=1))
    rep = write_report(root, cfg, results)
    not_run = sum(r["status"] == "not run" for r in results)
    rep.update(
        interrupted=not_run > 0,
        trials=len(results),
        trials_not_run=not_run,
        trials_failed=sum(r["status"] == "failed" for r in results),
        ray_address=gcs,
        tune_experiment=str(root / TUNE_DIR / TUNE_NAME),
    )
    return rep


# ------------------------------------------------------------------------------------------------- report


def _curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    path = run_dir / "evaluations.csv"
    eps, rr = [], []
    if not path.is_file():
        return np.array(eps), np.array(rr)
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


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    return json.dumps(value) if isinstance(value, (list, tuple, dict)) else value


def _key(settings: dict[str, Any]) -> str:
    return json.dumps(settings, sort_keys=True, default=str)


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def write_report(root: Path, cfg: AblationConfig, results: list[dict[str, Any]]) -> dict[str, Any]:
    """results.csv, results.md and the plots from the per-trial records (status ``ok``, ``failed`` with its
    ``error``, or ``not run``). A re-planning sweep (``cfg.replan``) has the hit-point error at the last decision
    too (:data:`LAST_HIT_ERROR_KEY`) and plots the return rate against it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = {m: i for i, m in enumerate(cfg.modes)}
    swept = list(cfg.grid)
    settings_order = {_key(dict(zip(swept, v))): i for i, v in enumerate(itertools.product(*cfg.grid.values()))}
    results = sorted(
        results,
        key=lambda r: (order.get(r["mode"], 99), settings_order.get(_key(r.get("settings") or {}), 0), r["seed"]),
    )
    # a re-planning env decides many times: its first decision's error is the one-step env's (hit_point_error_mean_m),
    # its last decision's the one its stroke met the ball with
    last = "last_hit_point_error_mean_m"
    if cfg.replan:
        results = [{**r, last: r.get(LAST_HIT_ERROR_KEY)} for r in results]
    shown = [last] if cfg.replan else []  # the columns only a re-planning report has
    xkey = last if cfg.replan else "hit_point_error_mean_m"  # the return-vs-error plot's abscissa
    ok = [r for r in results if r.get("status", "ok") == "ok"]
    cols = [
        "mode",
        "seed",
        "episodes",
        "return_rate",
        "return_rate_lo",
        "return_rate_hi",
        "hit_rate",
        "landing_error_mean_m",
        "landing_error_returned_mean_m",
        "hit_point_error_mean_m",
        "train_wall_s",
    ]
    extra = [*swept, "bounce_error_mean_m", *shown, "status", "error"]
    with (root / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols + extra)
        for r in results:
            ci = r.get("return_rate_ci95") or [None, None]
            row = {**r, "return_rate_lo": ci[0], "return_rate_hi": ci[1], **(r.get("settings") or {})}
            row.setdefault("status", "ok")
            w.writerow([_cell(row.get(c)) for c in cols + extra])

    def stats(rs: list[dict[str, Any]]) -> dict[str, Any]:
        return {
            "seeds": len(rs),
            **{
                k: _ms([r.get(k) for r in rs])
                for k in (
                    "return_rate",
                    "hit_rate",
                    "landing_error_mean_m",
                    "hit_point_error_mean_m",
                    "bounce_error_mean_m",
                    *shown,
                    "train_wall_s",
                )
            },
        }

    per_mode = {m: stats([r for r in ok if r["mode"] == m]) for m in cfg.modes if any(r["mode"] == m for r in ok)}
    groups: list[dict[str, Any]] = []  # one per (mode, settings)
    for m in cfg.modes:
        for sk in sorted({_key(r.get("settings") or {}) for r in ok if r["mode"] == m}, key=settings_order.get):
            rs = [r for r in ok if r["mode"] == m and _key(r.get("settings") or {}) == sk]
            groups.append({"mode": m, "settings": json.loads(sk), **stats(rs), "runs": rs})

    def pct(t: tuple[float, float]) -> str:
        return "n/a" if math.isnan(t[0]) else f"{100 * t[0]:.1f} ± {100 * t[1]:.1f}"

    def cm(t: tuple[float, float], scale: float = 100.0) -> str:
        return "n/a" if math.isnan(t[0]) else f"{scale * t[0]:.1f} ± {scale * t[1]:.1f}"

    title = "Observation-mode ablation" if not swept else f"Sweep of {', '.join(swept)} by observation mode"
    lines = [
        f"# {title} ({cfg.algo.upper()}, {cfg.episodes} training episodes, "
        f"serve preset {cfg.serve}, {len(cfg.seeds)} seeds)",
        "",
        f"Each run evaluated on the same {cfg.eval_episodes} seeded episodes (seeds {cfg.eval_seed}.."
        f"{cfg.eval_seed + cfg.eval_episodes - 1}); mean ± sample sd over seeds.",
        "",
        "| mode | " + "".join(f"{k} | " for k in swept) + "env id | seeds | return rate [%] | hit rate [%] | "
        "landing error [cm] | predictor hit-point error [mm] | train wall [s] | predictor bounce error [mm] |"
        + " predictor hit-point error at the last decision [mm] |"
        * len(shown),
        "|---|" + "---|" * (len(swept) + 8 + len(shown)),
    ]
    if cfg.replan:
        lines[4:4] = [
            "In the re-planning envs the predictor's hit-point and bounce errors are at the first decision "
            "(the one-step env's), the last column at the last decision (the prediction the stroke was aimed "
            "on).",
            "",
        ]
    for g in groups:
        lines.append(
            f"| {g['mode']} | "
            + "".join(f"{_value_text(g['settings'][k])} | " for k in swept)
            + f"{cfg.env_id} | {g['seeds']} | {pct(g['return_rate'])} | {pct(g['hit_rate'])} | "
            f"{cm(g['landing_error_mean_m'])} | {cm(g['hit_point_error_mean_m'], 1000.0)} | "
            f"{g['train_wall_s'][0]:.0f} | {cm(g['bounce_error_mean_m'], 1000.0)} |"
            + "".join(f" {cm(g[k], 1000.0)} |" for k in shown)
        )
    failed = [r for r in results if r.get("status") == "failed"]
    not_run = [r for r in results if r.get("status") == "not run"]
    if failed:
        lines += ["", f"Failed trials ({len(failed)}):", ""]
        lines += [f"- {r['run']}: {r.get('error')}" for r in failed]
    if not_run:
        lines += [
            "",
            f"Not run yet ({len(not_run)}; the sweep was interrupted: the same command resumes it): "
            + ", ".join(r["run"] for r in not_run),
        ]
    # the exact hyperparameters each mode was trained with (from the runs' config.yaml)
    import yaml

    from agents.config import hyperparam_key

    used: dict[str, Any] = {}
    for m in per_mode:
        r0 = next(r for r in ok if r["mode"] == m)
        cfg_path = root / "runs" / r0["run"] / "config.yaml"
        if cfg_path.is_file():
            used[hyperparam_key(cfg.env_id, m)] = (yaml.safe_load(cfg_path.read_text()) or {}).get("hyperparams")
    (root / "hyperparams.yaml").write_text(yaml.safe_dump(used, sort_keys=False))
    lines += ["", f"Hyperparameters: hyperparams.yaml ({cfg.algo}); command and versions: manifest.json."]
    (root / "results.md").write_text("\n".join(lines) + "\n")
    colours = {m: f"C{i}" for i, m in enumerate(cfg.modes)}
    plots = [root / "return_vs_error.png"]

    # return rate against the predictor's measured hit-point error: every trial, a point per (mode, setting) with
    # its min-max over seeds, the seed band of each mode along its settings
    fig, ax = plt.subplots(figsize=(6.5, 4.4))
    for m in per_mode:
        gs = [g for g in groups if g["mode"] == m]
        if all(math.isnan(g[xkey][0]) for g in gs):  # no predictor (raw frames): a level
            y = per_mode[m]["return_rate"][0]
            if not math.isnan(y):
                ax.axhline(100 * y, ls="--", color=colours[m], label=f"{m} (no predictor)")
            continue
        pts = []
        for g in gs:
            xs = [r[xkey] for r in g["runs"] if r.get(xkey) is not None]
            ys = [r["return_rate"] for r in g["runs"] if r.get(xkey) is not None]
            if xs:
                pts.append((np.mean(xs), min(xs), max(xs), np.mean(ys), min(ys), max(ys)))
                ax.plot(1000 * np.array(xs), 100 * np.array(ys), ".", color=colours[m], alpha=0.45)
        pts.sort()
        p = np.array(pts)
        ax.errorbar(
            1000 * p[:, 0],
            100 * p[:, 3],
            xerr=1000 * np.abs(p[:, [1, 2]].T - p[:, 0]),
            yerr=100 * np.abs(p[:, [4, 5]].T - p[:, 3]),
            fmt="o-",
            capsize=3,
            color=colours[m],
            label=m,
        )
        if len(p) > 1:
            ax.fill_between(1000 * p[:, 0], 100 * p[:, 4], 100 * p[:, 5], color=colours[m], alpha=0.15)
    errs = [r[xkey] for r in ok if r.get(xkey)]
    if errs and max(errs) > 30 * min(errs):  # errors over decades (a noise sweep): linear near 0, log beyond 1 mm
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlim(left=-0.1)
    ax.set_xlabel(f"predictor hit-point error at the {'last ' if cfg.replan else ''}decision, mean [mm]")
    ax.set_ylabel("return rate [%]")
    ax.set_title(f"{cfg.algo.upper()}, {cfg.episodes} training episodes, serve {cfg.serve}")
    ax.grid(alpha=0.3)
    if per_mode:
        ax.legend()
    fig.tight_layout()
    fig.savefig(plots[0], dpi=120)
    plt.close(fig)

    # return rate against each swept setting: one panel per key, one line per mode (mean over seeds and the other
    # swept settings, min-max band)
    if swept:
        plots.append(root / "return_vs_setting.png")
        fig, axes = plt.subplots(1, len(swept), figsize=(max(6.5, 4.6 * len(swept)), 4.2), squeeze=False)
        for ax, k in zip(axes[0], swept):
            values = cfg.grid[k]
            num = _numeric(values)
            xs = np.array(values, float) if num else np.arange(len(values), dtype=float)
            for m in per_mode:
                ys = [
                    [
                        r["return_rate"]
                        for r in ok
                        if r["mode"] == m
                        and _key({0: (r.get("settings") or {}).get(k)}) == _key({0: v})
                        and r.get("return_rate") is not None
                    ]
                    for v in values
                ]
                keep = [i for i, y in enumerate(ys) if y]
                if not keep:
                    continue
                x = xs[keep]
                mean = np.array([np.mean(ys[i]) for i in keep])
                (line,) = ax.plot(x, 100 * mean, "o-", color=colours[m], label=m)
                ax.fill_between(
                    x, [100 * min(ys[i]) for i in keep], [100 * max(ys[i]) for i in keep], color=colours[m], alpha=0.2
                )
            if not num:
                ax.set_xticks(xs, [_value_text(v) for v in values])
            ax.set_xlabel(k)
            ax.set_ylabel("return rate [%]")
            ax.set_ylim(-2, 102)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(
            f"{cfg.algo.upper()}, {cfg.episodes} training episodes: mean over {len(cfg.seeds)} seeds"
            + (" and the other swept settings" if len(swept) > 1 else "")
            + ", min-max band",
            fontsize=10,
        )
        fig.tight_layout()
        fig.savefig(plots[-1], dpi=120)
        plt.close(fig)

    # learning curves with seed bands
    plots.append(root / "learning_curves.png")
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for m in per_mode:
        curves = [_curve(root / "runs" / r["run"]) for r in ok if r["mode"] == m]
        curves = [c for c in curves if c[0].size]
        if not curves:
            continue
        grid = np.unique(np.concatenate([c[0] for c in curves]))
        ys = np.array([np.interp(grid, c[0], c[1]) for c in curves])
        (line,) = ax.plot(grid, 100 * ys.mean(0), label=m, color=colours[m])
        ax.fill_between(grid, 100 * ys.min(0), 100 * ys.max(0), color=line.get_color(), alpha=0.2)
    ax.set_xlabel("training episodes")
    ax.set_ylabel(f"return rate on {cfg.curve_eval_episodes} eval episodes [%]")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # none without a run's periodic evaluations
        ax.legend()
    fig.tight_layout()
    fig.savefig(plots[-1], dpi=120)
    plt.close(fig)

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        return {
            k: (v if not isinstance(v, tuple) else [None if math.isnan(x) else x for x in v])
            for k, v in d.items()
            if k != "runs"
        }

    return {
        "folder": str(root),
        "runs": len(ok),
        "per_mode": {m: clean(d) for m, d in per_mode.items()},
        "groups": [clean(g) for g in groups],
        "failed": [{"run": r["run"], "error": r.get("error")} for r in failed],
        "table": str(root / "results.md"),
        "csv": str(root / "results.csv"),
        "plots": [str(p) for p in plots],
    }
