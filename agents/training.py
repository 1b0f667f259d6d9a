"""Training runs: vectorised envs, TensorBoard, progress on stderr, periodic seeded evaluation, checkpoints, resume.

A run folder holds::

    config.yaml          the exact TrainConfig (env id, obs mode, algo, resolved hyperparameters, budget, seed)
    versions.json        python / numpy / torch / SB3 / gymnasium / pybullet versions, git commit, command line
    model.zip            the final model;  best_model.zip: the best one by periodic evaluation
    checkpoints/         ckpt_<steps>.zip (+ ckpt_<steps>_replay.pkl for off-policy algorithms)
    evaluations.csv      periodic evaluation on a fixed seed set: timesteps, episodes, return_rate, ...
    train_episodes.csv   one row per training episode: timestep, reward, outcome, landing error
    timing.json          where the wall time went: env stepping, learner updates, evaluation, checkpoints
    state.json           num_timesteps, episodes, finished / interrupted (what --resume continues from)
    tb/                  TensorBoard logs

Ctrl-C saves a checkpoint (with the replay buffer) and returns cleanly; :func:`train` with ``resume=RUN``
continues the step count, the episode count and the replay buffer from the newest checkpoint.
"""

from __future__ import annotations

import csv
import importlib
import json
import math
import platform
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.config import TrainConfig, algo_class, check_env_kwargs, read_yaml_mapping
from agents.evaluation import run_episodes
from agents.models import ModelPolicy, check_model_spaces, load_model, saved_spaces
from agents.packages import import_gym_packages

_CKPT_RE = re.compile(r"^ckpt_(\d+)\.zip$")
REPO_ROOT = Path(__file__).resolve().parent.parent


def portable_path(path: str | Path, folder: str | Path) -> str:
    """``path`` as it may be recorded in a result that travels to other machines: a relative path is kept; an
    absolute one becomes relative to ``folder`` (the run or results folder the record lives in) when it lies
    inside it, else relative to the repository root (``<repo>/...``) when it lies inside that, else just its
    file name (``<outside>/NAME``). Never an absolute path of the machine that wrote the record."""
    p = Path(path)
    if not p.is_absolute():
        return str(path)
    p = p.resolve()
    for base, prefix in ((Path(folder).resolve(), ""), (REPO_ROOT, "<repo>/")):
        try:
            rel = p.relative_to(base)
        except ValueError:
            continue
        return prefix + (str(rel) if str(rel) != "." or prefix else ".")
    return f"<outside>/{p.name}"


def portable_argv(argv: list[str], folder: str | Path) -> list[str]:
    """The command line with every absolute path made portable (:func:`portable_path`), also in ``--opt=PATH``."""
    out = []
    for a in argv:
        key, eq, val = a.partition("=") if a.startswith("--") and "=" in a else ("", "", a)
        if val.startswith("/"):
            val = portable_path(val, folder)
        out.append(f"{key}{eq}{val}" if eq else val)
    return out


def versions(folder: str | Path | None = None) -> dict[str, Any]:
    """Versions of everything that changes results, the git commit and the command line (its absolute paths
    made portable relative to ``folder``, the folder the record is written to: :func:`portable_argv`)."""
    out: dict[str, Any] = {"python": sys.version.split()[0], "platform": platform.platform()}
    for mod in ("numpy", "torch", "stable_baselines3", "gymnasium", "pybullet", "scipy", "filterpy"):
        try:
            # pybullet through the world's client module, which keeps its import banner out of the output
            m = (
                importlib.import_module("pingpong_env.world.client").pybullet
                if mod == "pybullet"
                else importlib.import_module(mod)
            )
            out[mod] = getattr(m, "__version__", None) or (f"api {m.getAPIVersion()}" if mod == "pybullet" else None)
        except Exception:  # pragma: no cover - optional
            out[mod] = None
    try:
        from importlib.metadata import version

        out["pingpong"] = version("pingpong")
    except Exception:  # pragma: no cover
        out["pingpong"] = None
    root = REPO_ROOT
    try:
        out["git_commit"] = (
            subprocess.run(
                ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5
            ).stdout.strip()
            or None
        )
        out["git_dirty"] = bool(
            subprocess.run(
                ["git", "status", "--porcelain", "--", "agents", "pingpong_env", "predictor"],
                cwd=root,
                capture_output=True,
                text=True,
                timeout=5,
            ).stdout.strip()
        )
    except Exception:  # pragma: no cover - no git
        out["git_commit"], out["git_dirty"] = None, None
    out["argv"] = portable_argv(list(sys.argv), folder if folder is not None else Path.cwd())
    out["time_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return out


# --------------------------------------------------------------------------------------------- environments


class _EnvFactory:
    """Picklable env constructor for one rank (runs inside the worker process for SubprocVecEnv)."""

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        rank: int,
        seed: int,
        monitor_file: str | None,
        ignore_sigint: bool,
        gym_packages: tuple[str, ...],
        wrapper: Any = None,
    ):
        self.env_id, self.env_kwargs, self.rank, self.seed = env_id, env_kwargs, rank, seed
        self.wrapper = wrapper
        self.monitor_file, self.ignore_sigint, self.gym_packages = monitor_file, ignore_sigint, gym_packages

    def __call__(self):
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        if self.ignore_sigint:  # a subprocess worker: Ctrl-C is handled by the parent, which saves and closes them
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            import torch

            from pingpong_env.vec import pin_worker

            torch.set_num_threads(1)
            pin_worker(self.rank)  # one core per worker (pingpong_env.vec)
        import_gym_packages(self.gym_packages)
        env = gym.make(self.env_id, **self.env_kwargs)
        env.action_space.seed(self.seed + self.rank)
        from agents.wrappers import apply_wrappers

        return apply_wrappers(Monitor(env, filename=self.monitor_file, override_existing=False), self.wrapper)


def _make_vec_env(cfg: TrainConfig, run_dir: Path, seed: int):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    mon = run_dir / "monitor"
    mon.mkdir(parents=True, exist_ok=True)
    kw = cfg.make_env_kwargs()
    fns = [
        _EnvFactory(
            cfg.env_id,
            kw,
            r,
            seed,
            str(mon / f"env{r}"),
            cfg.n_envs > 1,
            tuple(cfg.gym_packages),
            cfg.hyperparams.get("env_wrapper"),
        )
        for r in range(cfg.n_envs)
    ]
    if cfg.n_envs > 1:
        venv = SubprocVecEnv(fns, start_method="forkserver")
    else:
        venv = DummyVecEnv(fns)
    venv.seed(seed)
    return TimedVecEnv(venv)


def _timed_vec_env_class():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _TimedVecEnv(VecEnvWrapper):
        """Adds up the wall time the learner waits for the environments (reset + step)."""

        def __init__(self, venv):
            super().__init__(venv)
            self.env_time_s = 0.0
            self.env_steps = 0

        def reset(self):
            t0 = time.perf_counter()
            obs = self.venv.reset()
            self.env_time_s += time.perf_counter() - t0
            return obs

        def step_async(self, actions):
            t0 = time.perf_counter()
            self.venv.step_async(actions)
            self.env_time_s += time.perf_counter() - t0

        def step_wait(self):
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.env_time_s += time.perf_counter() - t0
            self.env_steps += self.num_envs
            return out

    return _TimedVecEnv


def TimedVecEnv(venv):  # noqa: N802 - a class made lazily so that importing this module stays cheap
    """Wrap ``venv`` so that ``env_time_s`` adds up the time spent in reset/step."""
    return _timed_vec_env_class()(venv)


# ------------------------------------------------------------------------------------------------ callbacks


def close_vec_env(venv) -> None:
    """Close a vector env, also one that Ctrl-C left in the middle of a step.

    A KeyboardInterrupt inside SubprocVecEnv.step_wait can come between its workers' replies: ``waiting`` stays
    set with some replies already read, and SB3's close() then blocks for ever on a reply that never comes. So
    the replies that are there (or come within 1 s) are read, ``waiting`` is cleared and the env is closed; a
    worker whose pipe is cut off mid-reply is terminated instead."""
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnvWrapper

    inner = venv
    while isinstance(inner, VecEnvWrapper):
        inner = inner.venv
    if isinstance(inner, SubprocVecEnv) and not inner.closed and inner.waiting:
        try:
            for remote in inner.remotes:
                if remote.poll(1.0):
                    remote.recv()
        except Exception:  # a worker gone, or a reply cut off by the interrupt: no clean close possible
            for process in inner.processes:
                process.terminate()
                process.join(5.0)
            inner.closed = True
            return
        inner.waiting = False
    venv.close()


def _callbacks_module():
    from stable_baselines3.common.callbacks import BaseCallback

    class RunCallback(BaseCallback):
        """Episode bookkeeping, the episode budget, periodic evaluation, checkpoints, timing and progress."""

        def __init__(self, run: _Run):
            super().__init__(verbose=0)
            self.run = run
            self._t_rollout_end: float | None = None
            self._bar = None

        # -- timing: time between rollout end and the next rollout start is the learner's update
        def _on_training_start(self) -> None:
            run = self.run
            if run.cfg.progress:
                from pingpong_env.progress import Progress

                by_episodes = bool(run.cfg.episodes)
                self._bar = Progress(
                    total=run.cfg.episodes if by_episodes else run.target_steps,
                    initial=run.episodes if by_episodes else self.model.num_timesteps,
                    unit="episodes" if by_episodes else "steps",
                    desc=f"train {run.cfg.algo} {run.cfg.env_id}",
                )

        def _on_rollout_start(self) -> None:
            # The policy has just been updated (or not yet at all): the place for evaluation and checkpoints.
            if self._t_rollout_end is not None:
                self.run.timing["learner_update_s"] += time.perf_counter() - self._t_rollout_end
                self._t_rollout_end = None
            run, n = self.run, self.model.num_timesteps
            if run.cfg.eval_episodes > 0 and run.eval_due(n):
                run.evaluate(self.model)
            if run.checkpoint_due(n):
                run.checkpoint(self.model)

        def _on_rollout_end(self) -> None:
            # the learner's update follows: the actor takes part in it only after its burn-in
            burn_in = int(self.run.cfg.hyperparams.get("actor_burn_in_steps", 0))
            if burn_in > 0:
                set_actor_trainable(self.model, self.model.num_timesteps >= burn_in)
            self._t_rollout_end = time.perf_counter()

        def _on_step(self) -> bool:
            run = self.run
            infos = self.locals.get("infos", [])
            dones = self.locals.get("dones", np.zeros(len(infos), dtype=bool))
            new_eps = 0
            for done, info in zip(dones, infos):
                if not done:
                    continue
                new_eps += 1
                run.record_episode(self.model.num_timesteps, info)
            if self._bar is not None:
                self._bar.update(new_eps if run.cfg.episodes else self.training_env.num_envs)
                if new_eps and run.recent_returns:
                    self._bar.set_postfix(f"return rate {100 * np.mean(run.recent_returns):.0f} % (last 100)")
            if run.cfg.episodes is not None and run.episodes >= run.cfg.episodes:
                return False
            return True

        def _on_training_end(self) -> None:
            if self._t_rollout_end is not None:
                self.run.timing["learner_update_s"] += time.perf_counter() - self._t_rollout_end
                self._t_rollout_end = None
            if self._bar is not None:
                self._bar.close()

    return RunCallback


# ---------------------------------------------------------------------------------------------------- a run


@dataclass
class TrainResult:
    """What :func:`train` did: the run folder, steps and episodes so far, whether it finished or was stopped."""

    run_dir: Path
    num_timesteps: int
    episodes: int
    finished: bool
    interrupted: bool
    best_score: float | None
    last_eval: dict[str, Any] | None
    timing: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "run_dir": str(self.run_dir),
            "num_timesteps": self.num_timesteps,
            "episodes": self.episodes,
            "finished": self.finished,
            "interrupted": self.interrupted,
            "best_score": self.best_score,
            "last_eval": self.last_eval,
            "timing": self.timing,
        }


def _score(summary: dict[str, Any]) -> float:
    """Best-model criterion: return rate, ties broken by the returned balls' landing error (1 m = 1 point of
    return rate, far below one episode of a 100-episode evaluation); mean reward for envs without outcomes."""
    rr = summary.get("return_rate")
    if rr is None:
        return float(summary["mean_reward"])
    le = summary.get("landing_error_returned_mean_m")
    return float(rr) - 0.01 * (float(le) if le is not None else 1.0)


class _Run:
    """Mutable state of one run, shared by the callback and :func:`train`."""

    EVAL_FIELDS = (
        "timesteps",
        "episodes",
        "wall_s",
        "return_rate",
        "return_rate_lo",
        "return_rate_hi",
        "hit_rate",
        "landing_error_mean_m",
        "mean_reward",
    )

    def __init__(self, cfg: TrainConfig, run_dir: Path, state: dict[str, Any]):
        self.cfg = cfg
        self.dir = run_dir
        self.episodes = int(state.get("episodes", 0))
        self.returns = int(state.get("train_returns", 0))
        self.best_score: float | None = state.get("best_score")
        self.best_episode: int | None = state.get("best_episode")  # training episodes behind best_model.zip
        self.last_eval: dict[str, Any] | None = state.get("last_eval")
        self.last_eval_step = int(state.get("last_eval_step", -(10**12)))
        self.last_eval_episode = int(state.get("last_eval_episode", -(10**12)))
        self.last_ckpt_step = int(state.get("num_timesteps", 0))
        self.last_ckpt_episode = self.episodes
        self.target_steps = cfg.budget_steps()
        self.eval_every = cfg.eval_every or max(cfg.n_envs, self.target_steps // 10)
        self.checkpoint_every = cfg.checkpoint_every or max(cfg.n_envs, self.target_steps // 5)
        # an episode budget without checkpoint_every: a checkpoint every fifth of it (its step bound, n_timesteps,
        # can be several times what the episodes take, so a run killed before its end would have none)
        self.checkpoint_every_episodes = (
            max(1, cfg.episodes // 5) if cfg.episodes and not cfg.checkpoint_every else None
        )
        self.recent_returns: list[float] = []
        self.timing: dict[str, float] = {k: float(v) for k, v in state.get("timing", {}).items()}
        for k in ("total_s", "env_s", "learner_update_s", "eval_s", "checkpoint_s"):
            self.timing.setdefault(k, 0.0)
        self.t_start = time.perf_counter()
        self.wall_before = float(state.get("wall_s", 0.0))
        self._eval_env = None
        self._ep_fh = None
        self._ep_writer = None

    # -- per-episode training log
    def record_episode(self, step: int, info: dict[str, Any]) -> None:
        """Count a finished training episode (at env step ``step``) and write its row of train_episodes.csv."""
        self.episodes += 1
        ep = info.get("episode", {})
        outcome = info.get("outcome")
        if outcome is not None:
            self.returns += outcome == "return"
            self.recent_returns.append(float(outcome == "return"))
            del self.recent_returns[:-100]
        if self._ep_writer is None:
            path = self.dir / "train_episodes.csv"
            new = not path.exists()
            self._ep_fh = path.open("a", newline="")
            self._ep_writer = csv.writer(self._ep_fh)
            if new:
                self._ep_writer.writerow(["episode", "timesteps", "reward", "length", "outcome", "landing_error_m"])
        le = info.get("landing_error_m")
        self._ep_writer.writerow(
            [
                self.episodes,
                step,
                ep.get("r", ""),
                ep.get("l", ""),
                outcome or "",
                "" if le is None or (isinstance(le, float) and math.isnan(le)) else f"{le:.6f}",
            ]
        )

    # -- periodic evaluation on a fixed seed set, best model kept
    def eval_due(self, num_timesteps: int) -> bool:
        """True when the periodic evaluation is due: ``eval_every_episodes`` finished episodes, else
        ``eval_every`` steps, since the last one."""
        if self.cfg.eval_every_episodes:
            return self.episodes - self.last_eval_episode >= self.cfg.eval_every_episodes
        return num_timesteps - self.last_eval_step >= self.eval_every

    def checkpoint_due(self, num_timesteps: int) -> bool:
        """True when a checkpoint is due: a fifth of an episode budget (with no ``checkpoint_every``) finished
        since the last one, else ``checkpoint_every`` steps."""
        if self.checkpoint_every_episodes:
            return self.episodes - self.last_ckpt_episode >= self.checkpoint_every_episodes
        return num_timesteps - self.last_ckpt_step >= self.checkpoint_every

    def flush(self) -> None:
        """Put the training log on disk (at each evaluation and checkpoint: a killed run keeps its rows)."""
        if self._ep_fh is not None:
            self._ep_fh.flush()

    def evaluate(self, model) -> dict[str, Any]:
        """The periodic evaluation: ``eval_episodes`` seeded episodes, a row of evaluations.csv, best_model.zip
        kept when the score beats the best so far; returns the row."""
        t0 = time.perf_counter()
        self.flush()
        res = run_episodes(
            ModelPolicy(model),
            self.cfg.env_id,
            self.cfg.eval_episodes,
            seed=self.cfg.eval_seed,
            env_kwargs=self.cfg.make_env_kwargs(),
            env=self.eval_env(),
        )
        s = res.summary()
        n = model.num_timesteps
        self.last_eval_step, self.last_eval_episode = n, self.episodes
        row = {
            "timesteps": n,
            "episodes": self.episodes,
            "wall_s": round(self.wall_s(), 3),
            "return_rate": s["return_rate"],
            "return_rate_lo": s["return_rate_ci95"][0] if s["return_rate_ci95"] else None,
            "return_rate_hi": s["return_rate_ci95"][1] if s["return_rate_ci95"] else None,
            "hit_rate": s["hit_rate"],
            "landing_error_mean_m": s["landing_error_mean_m"],
            "mean_reward": s["mean_reward"],
        }
        path = self.dir / "evaluations.csv"
        new = not path.exists()
        with path.open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=self.EVAL_FIELDS)
            if new:
                w.writeheader()
            w.writerow({k: ("" if v is None else v) for k, v in row.items()})
        for key in ("return_rate", "hit_rate", "landing_error_mean_m", "mean_reward"):
            if row[key] is not None:
                model.logger.record(f"eval/{key}", row[key])
        score = _score(s)
        if self.best_score is None or score > self.best_score:
            self.best_score = score
            self.best_episode = self.episodes
            model.save(self.dir / "best_model.zip")
        self.last_eval = row
        self.timing["eval_s"] += time.perf_counter() - t0
        return row

    def eval_env(self):
        """The (lazily made) evaluation environment, wrapped like the training envs."""
        if self._eval_env is None:
            import gymnasium as gym

            from agents.wrappers import apply_wrappers

            import_gym_packages(self.cfg.gym_packages)
            env = gym.make(self.cfg.env_id, **self.cfg.make_env_kwargs())
            self._eval_env = apply_wrappers(env, self.cfg.hyperparams.get("env_wrapper"))
        return self._eval_env

    def checkpoint(self, model) -> Path:
        """Save ckpt_<steps>.zip (and the replay buffer), keep the newest three, write state.json."""
        t0 = time.perf_counter()
        ck = self.dir / "checkpoints"
        ck.mkdir(exist_ok=True)
        n = model.num_timesteps
        path = ck / f"ckpt_{n}.zip"
        model.save(path)
        if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
            model.save_replay_buffer(ck / f"ckpt_{n}_replay.pkl")
        self.last_ckpt_step, self.last_ckpt_episode = n, self.episodes
        # keep the three newest checkpoints, and the replay buffer of the newest only (all --resume needs)
        kept = sorted(_checkpoints(self.dir))
        for _old_step, old_path in kept[:-3]:
            old_path.unlink(missing_ok=True)
        for old_step, _ in kept[:-1]:
            (ck / f"ckpt_{old_step}_replay.pkl").unlink(missing_ok=True)
        self.flush()
        self.timing["checkpoint_s"] += time.perf_counter() - t0
        self.write_state(model, finished=False, interrupted=False)
        return path

    def wall_s(self) -> float:
        """Wall time of the run [s], summed over its invocations (a resumed run's included)."""
        return self.wall_before + time.perf_counter() - self.t_start

    def write_state(self, model, finished: bool, interrupted: bool) -> None:
        """Write state.json atomically (what ``--resume`` continues from)."""
        state = {
            "num_timesteps": int(model.num_timesteps),
            "episodes": self.episodes,
            "train_returns": self.returns,
            "best_score": self.best_score,
            "last_eval": self.last_eval,
            "last_eval_step": self.last_eval_step,
            "last_eval_episode": self.last_eval_episode,
            "finished": finished,
            "interrupted": interrupted,
            "wall_s": self.wall_s(),
            "timing": self.timing,
        }
        if self.best_episode is not None:
            state["best_episode"] = self.best_episode
        tmp = self.dir / "state.json.tmp"
        tmp.write_text(json.dumps(state, indent=1))
        tmp.replace(self.dir / "state.json")

    def close(self) -> None:
        """Close the training log and the evaluation env."""
        if self._ep_fh is not None:
            self._ep_fh.close()
            self._ep_fh, self._ep_writer = None, None
        if self._eval_env is not None:
            self._eval_env.close()
            self._eval_env = None


def _trim_logs(run_dir: Path, episodes: int) -> None:
    """Drop the rows of train_episodes.csv and evaluations.csv past ``episodes``: a run killed (not stopped with
    Ctrl-C) logged episodes after its newest checkpoint, and the resumed run plays them again."""
    for name, key in (("train_episodes.csv", "episode"), ("evaluations.csv", "episodes")):
        path = run_dir / name
        if not path.is_file():
            continue
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows or key not in rows[0]:
            continue
        col = rows[0].index(key)
        kept = [rows[0]] + [r for r in rows[1:] if len(r) > col and r[col].isdigit() and int(r[col]) <= episodes]
        if len(kept) < len(rows):
            tmp = path.with_suffix(".csv.tmp")
            with tmp.open("w", newline="") as fh:
                csv.writer(fh).writerows(kept)
            tmp.replace(path)


def _checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    ck = run_dir / "checkpoints"
    if not ck.is_dir():
        return []
    out = []
    for p in ck.iterdir():
        m = _CKPT_RE.match(p.name)
        if m:
            out.append((int(m.group(1)), p))
    return sorted(out)


def _lr_schedule(value: Any):
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return _Linear(start)
    return value


class _Linear:
    """Linear schedule from ``start`` (progress 1) to 0 (progress 0); picklable."""

    def __init__(self, start: float):
        self.start = start

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.start


def _algo_kwargs(cfg: TrainConfig, venv) -> dict[str, Any]:
    hp = dict(cfg.hyperparams)
    for key in (
        "n_timesteps",
        "n_envs",
        "policy",
        "noise_type",
        "noise_std",
        "env_wrapper",
        "env_kwargs",
        "zero_init_actor",
        "actor_burn_in_steps",
    ):
        hp.pop(key, None)
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in hp:
            hp[key] = _lr_schedule(hp[key])
    if "train_freq" in hp and isinstance(hp["train_freq"], list):
        hp["train_freq"] = tuple(hp["train_freq"])
    if "policy_kwargs" in hp and hp["policy_kwargs"] is not None:
        pk = dict(hp["policy_kwargs"])
        if "activation_fn" in pk and isinstance(pk["activation_fn"], str):
            import torch.nn as nn

            name = pk["activation_fn"]
            if not hasattr(nn, name):
                raise ValueError(f"policy_kwargs.activation_fn: unknown torch.nn activation {name!r}")
            pk["activation_fn"] = getattr(nn, name)
        hp["policy_kwargs"] = pk
    # gradient_steps counts updates per collected transition's worth of env step: with K envs one vec step
    # brings K transitions, so K times the updates keep the update-to-data ratio (and the learning curve per
    # episode) independent of --n-envs.
    if (
        cfg.n_envs > 1
        and isinstance(hp.get("gradient_steps"), int)
        and hp["gradient_steps"] > 0
        and hp.get("train_freq", 1) == 1
    ):
        hp["gradient_steps"] = hp["gradient_steps"] * cfg.n_envs
    noise = cfg.hyperparams.get("noise_type")
    if noise is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        n = int(np.prod(venv.action_space.shape))
        sigma = float(cfg.hyperparams.get("noise_std", 0.1)) * np.ones(n)
        cls = NormalActionNoise if noise == "normal" else OrnsteinUhlenbeckActionNoise
        hp["action_noise"] = cls(mean=np.zeros(n), sigma=sigma)
    return hp


def zero_action_head(model: Any) -> None:
    """Zero the weights and bias of the actor's output layer (SAC, TD3 and its target, PPO), so that the untrained
    policy's deterministic action is 0 for every observation: a residual policy (:class:`agents.wrappers.
    ResidualScripted`) then starts at exactly its base controller, as residual policy learning initialises it
    (Silver et al. 2018). The action space must be centred on 0 (the envs' [-1, 1] boxes)."""
    import torch.nn as nn

    heads = [model.policy.action_net] if hasattr(model.policy, "action_net") else [model.actor.mu]
    if getattr(model, "actor_target", None) is not None:
        heads.append(model.actor_target.mu)
    for head in heads:
        linear = [m for m in head.modules() if isinstance(m, nn.Linear)][-1]
        nn.init.zeros_(linear.weight)
        nn.init.zeros_(linear.bias)


def set_actor_trainable(model: Any, trainable: bool) -> None:
    """Let the actor of an off-policy model (SAC, TD3) learn or hold it fixed while its critic learns: a critic
    burn-in, as residual policy learning trains it before the residual moves off its base (Silver et al. 2018).
    The actor's loss still back-propagates into the critic's graph, whose optimizer zeroes those gradients before
    its own step; a frozen parameter gets no gradient, so Adam leaves it unchanged."""
    for p in model.actor.parameters():
        p.requires_grad_(trainable)


def prepare_run_dir(cfg: TrainConfig, overwrite: bool = False) -> Path:
    """Create the run folder and write ``config.yaml`` and ``versions.json``; refuses to clobber a run."""
    run_dir = Path(cfg.out)
    if (run_dir / "state.json").exists() and not overwrite:
        raise ValueError(
            f"run folder {run_dir} already holds a run; use --resume {run_dir} to continue it or "
            f"--overwrite to start again"
        )
    if overwrite and run_dir.exists():
        import shutil

        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    (run_dir / "versions.json").write_text(json.dumps(versions(run_dir), indent=1))
    return run_dir


def load_run_config(run_dir: str | Path) -> TrainConfig:
    """The TrainConfig stored in a run folder."""
    run_dir = Path(run_dir)
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise ValueError(f"{run_dir} is not a run folder (no config.yaml)")
    return TrainConfig.from_dict(read_yaml_mapping(path, "run config"))


#: The keys of ``state.json``: (accepted types, required, must be >= 0, the accepted values in words). The
#: required ones are written by every version of the harness.
_STATE_KEYS: dict[str, tuple[tuple[type, ...], bool, bool, str]] = {
    "num_timesteps": ((int,), True, True, "an int >= 0"),
    "episodes": ((int,), True, True, "an int >= 0"),
    "finished": ((bool,), True, False, "true or false"),
    "interrupted": ((bool,), True, False, "true or false"),
    "train_returns": ((int,), False, True, "an int >= 0"),
    "best_score": ((int, float, type(None)), False, False, "a number or null"),
    "best_episode": ((int,), False, True, "an int >= 0"),
    "last_eval": ((dict, type(None)), False, False, "a mapping or null"),
    "last_eval_step": ((int,), False, False, "an int"),
    "last_eval_episode": ((int,), False, False, "an int"),
    "wall_s": ((int, float), False, True, "a number >= 0"),
    "timing": ((dict,), False, False, "a mapping of names to seconds"),
}


def read_state(run_dir: str | Path) -> dict[str, Any]:
    """The validated ``state.json`` of a run folder ({} when there is none).

    ValueError naming the file for text that is not JSON (e.g. truncated), a document that is not a mapping, a
    missing required key (num_timesteps, episodes, finished, interrupted) or a value of the wrong type."""
    path = Path(run_dir) / "state.json"
    if not path.is_file():
        return {}
    try:
        state = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(
            f"run state {path} is corrupt: not valid JSON ({exc}); fix or restore the file, "
            f"or start the run again with --overwrite"
        ) from None
    if not isinstance(state, dict):
        raise ValueError(
            f"run state {path} is corrupt: expected a JSON mapping of "
            f"{', '.join(_STATE_KEYS)}, got {type(state).__name__}"
        )
    for key, (types, required, nonneg, accepted) in _STATE_KEYS.items():
        if key not in state:
            if required:
                raise ValueError(
                    f"run state {path} is corrupt: missing key {key!r} (required keys: "
                    f"{', '.join(k for k, v in _STATE_KEYS.items() if v[1])})"
                )
            continue
        v = state[key]
        # bool is an int in Python: a flag must be a bool, a count must not be one
        ok = isinstance(v, types) and (bool in types) == isinstance(v, bool)
        if ok and nonneg:
            ok = v >= 0 and math.isfinite(v)
        if ok and key == "timing":
            ok = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v.values())
        if not ok:
            raise ValueError(f"run state {path} is corrupt: key {key!r} must be {accepted}, got {v!r}")
    return state


def train(
    cfg: TrainConfig | None = None,
    resume: str | Path | None = None,
    overwrite: bool = False,
    extra_episodes: int | None = None,
    extra_timesteps: int | None = None,
) -> TrainResult:
    """Train (or, with ``resume=RUN``, continue) one run; see the module docstring for what it writes.

    On resume the budget is the run's own unless ``extra_episodes``/``extra_timesteps`` extend it.
    """
    import torch

    if (cfg is None) == (resume is None):
        raise ValueError("give either a TrainConfig or resume=RUN, not both")
    state: dict[str, Any] = {}
    ckpt: tuple[int, Path] | None = None
    if resume is not None:
        run_dir = Path(resume)
        cfg = load_run_config(run_dir)
        cfg.out = str(run_dir)
        state = read_state(run_dir)
        cks = _checkpoints(run_dir)
        if cks:
            # the checkpoint state.json describes (a run killed while writing a newer one left that one behind it)
            ckpt = next((c for c in cks if c[0] == state.get("num_timesteps")), cks[-1])
            _trim_logs(run_dir, int(state.get("episodes", 0)))
        if extra_episodes:
            cfg.episodes = int(state.get("episodes", 0)) + int(extra_episodes)
        if extra_timesteps:
            cfg.timesteps = int(state.get("num_timesteps", 0)) + int(extra_timesteps)
        (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    else:
        cfg.validate()
        import_gym_packages(cfg.gym_packages)
        check_env_kwargs(cfg.env_id, cfg.make_env_kwargs(), where=f"the env kwargs of {cfg.env_id} (env_kwargs, --set)")
        run_dir = prepare_run_dir(cfg, overwrite=overwrite)
    cfg.validate()
    torch.set_num_threads(max(1, cfg.torch_threads))
    import_gym_packages(cfg.gym_packages)
    import gymnasium as gym

    if cfg.env_id not in gym.registry and ":" not in cfg.env_id:
        raise ValueError(
            f"unknown environment id {cfg.env_id!r}; registered pingpong ids: "
            f"{', '.join(sorted(k for k in gym.registry if k.startswith('PingPong'))) or 'none'}"
        )

    run = _Run(cfg, run_dir, state if ckpt else {})
    # Make the evaluation env here first: bad env kwargs (obs mode, serve preset) fail with the env's own
    # ValueError in this process instead of as a dead worker process.
    try:
        eval_env = run.eval_env()
        if ckpt is not None:  # the env as configured now must be the one the checkpoint was trained on
            obs_space, act_space = saved_spaces(ckpt[1])
            check_model_spaces(
                ckpt[1],
                obs_space,
                act_space,
                "the env of this run",
                cfg.env_id,
                cfg.make_env_kwargs(),
                eval_env,
                hint=f"cannot resume: {run_dir / 'config.yaml'} no longer describes the env the run was trained on",
            )
    except Exception:
        run.close()
        raise
    start_steps = ckpt[0] if ckpt else 0
    venv = _make_vec_env(cfg, run_dir, seed=cfg.seed + start_steps)
    cls = algo_class(cfg.algo)
    if ckpt is not None:
        model = load_model(ckpt[1], algo=cfg.algo, env=venv)
        model.set_random_seed(cfg.seed + start_steps)
        replay = ckpt[1].with_name(f"ckpt_{ckpt[0]}_replay.pkl")
        if hasattr(model, "load_replay_buffer") and replay.is_file():
            try:
                model.load_replay_buffer(replay)
            except Exception as exc:
                raise ValueError(
                    f"replay buffer {replay} is corrupt or unreadable ({type(exc).__name__}: {exc})"
                ) from None
        run.last_ckpt_step = model.num_timesteps
    else:
        model = cls(
            cfg.hyperparams["policy"],
            venv,
            seed=cfg.seed,
            device=cfg.device,
            tensorboard_log=str(run_dir / "tb"),
            verbose=0,
            **_algo_kwargs(cfg, venv),
        )
        if cfg.hyperparams.get("zero_init_actor", False):
            zero_action_head(model)
    model.tensorboard_log = str(run_dir / "tb")
    callback = _callbacks_module()(run)
    remaining = run.target_steps - model.num_timesteps
    if cfg.episodes is not None:
        remaining = max(remaining, 1)
        # an episode budget: steps are only a safety bound
        remaining = max(remaining, (cfg.episodes - run.episodes) * _max_episode_steps(cfg) + cfg.n_envs)
    interrupted = False
    t0 = time.perf_counter()
    try:
        if remaining > 0 and not (cfg.episodes is not None and run.episodes >= cfg.episodes):
            model.learn(
                total_timesteps=int(remaining),
                callback=callback,
                reset_num_timesteps=ckpt is None,
                tb_log_name=cfg.algo,
                progress_bar=False,
            )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        run.timing["env_s"] += venv.env_time_s
        run.timing["env_steps"] = run.timing.get("env_steps", 0) + venv.env_steps
    try:
        if interrupted:
            run.checkpoint(model)
        else:
            if cfg.eval_episodes > 0 and run.last_eval_step != model.num_timesteps:
                run.evaluate(model)
            model.save(run_dir / "model.zip")
            run.checkpoint(model)
        run.timing["total_s"] += time.perf_counter() - t0
        t = run.timing
        t["other_s"] = max(0.0, t["total_s"] - t["env_s"] - t["learner_update_s"] - t["eval_s"] - t["checkpoint_s"])
        (run_dir / "timing.json").write_text(json.dumps(t, indent=1))
        run.write_state(model, finished=not interrupted, interrupted=interrupted)
    finally:
        run.close()
        try:
            close_vec_env(venv)
        except Exception:  # workers already gone after Ctrl-C
            pass
    return TrainResult(
        run_dir=run_dir,
        num_timesteps=int(model.num_timesteps),
        episodes=run.episodes,
        finished=not interrupted,
        interrupted=interrupted,
        best_score=run.best_score,
        last_eval=run.last_eval,
        timing=dict(run.timing),
    )


def _max_episode_steps(cfg: TrainConfig) -> int:
    import gymnasium as gym

    spec = gym.spec(cfg.env_id) if ":" not in cfg.env_id else None
    return int(spec.max_episode_steps) if spec is not None and spec.max_episode_steps else 1000
