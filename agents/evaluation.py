"""Seeded evaluation of a hitting policy: return rate with a Wilson interval, hit rate, landing error, outcomes.

Episode ``i`` of an evaluation with base seed ``s`` is reset with ``seed = s + i``, so the same seeds give the
same episodes whatever the policy, and the same policy gives the same results. Works on any registered
Gymnasium id; the pingpong fields (``info["outcome"]``, ``info["hit"]``, ``info["landing_error_m"]``) are used
when the environment reports them.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

#: The outcomes a pingpong episode ends with (``info["outcome"]``).
OUTCOMES: tuple[str, ...] = ("return", "net", "out", "miss", "double_bounce")
#: How a record's ``stroke_clip_reasons`` joins the executed stroke's clip reasons (sorted; "" when none).
CLIP_REASON_SEP = "+"
#: Numeric ``info`` keys copied into the per-episode records when present (besides the named fields).
_EXTRA_INFO_PREFIXES = ("pred_", "hit_point_", "prediction_")


class Policy(Protocol):
    """Maps one observation to one action (deterministically, for evaluation)."""

    def __call__(self, obs: Any) -> np.ndarray: ...


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % for the default z). ``(nan, nan)`` when n = 0."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class EvalResult:
    """Summary of a seeded evaluation plus one record per episode."""

    env_id: str
    episodes: int
    seed: int
    records: list[dict[str, Any]] = field(default_factory=list)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    policy: str = ""

    def summary(self) -> dict[str, Any]:
        """The JSON summary: ``episodes, return_rate, return_rate_ci95, hit_rate, landing_error_*, outcomes,
        failure_reasons`` (:meth:`failure_reasons`)."""
        n = len(self.records)
        rewards = np.array([r["reward"] for r in self.records], dtype=float)
        out: dict[str, Any] = {
            "env_id": self.env_id,
            "policy": self.policy,
            "episodes": n,
            "seed": self.seed,
            "env_kwargs": self.env_kwargs,
            "mean_reward": float(rewards.mean()) if n else math.nan,
            "std_reward": float(rewards.std()) if n else math.nan,
            "mean_length": float(np.mean([r["length"] for r in self.records])) if n else math.nan,
        }
        outcomes = [r.get("outcome") for r in self.records]
        if n and all(o is not None for o in outcomes):
            k = sum(o == "return" for o in outcomes)
            counts = {name: 0 for name in OUTCOMES}
            for o in outcomes:
                counts[o] = counts.get(o, 0) + 1
            out["return_rate"] = k / n
            out["returns"] = k
            out["return_rate_ci95"] = list(wilson_interval(k, n))
            out["outcomes"] = counts
            out["failure_reasons"] = self.failure_reasons()
        else:
            out.update(return_rate=None, returns=None, return_rate_ci95=None, outcomes={}, failure_reasons={})
        hits = [r.get("hit") for r in self.records]
        out["hit_rate"] = float(np.mean([bool(h) for h in hits])) if n and all(h is not None for h in hits) else None
        le = np.array([r.get("landing_error_m", math.nan) for r in self.records], dtype=float)
        le = le[np.isfinite(le)]
        out["landing_error_n"] = int(le.size)
        out["landing_error_mean_m"] = float(le.mean()) if le.size else None
        out["landing_error_median_m"] = float(np.median(le)) if le.size else None
        out["landing_error_p90_m"] = float(np.percentile(le, 90)) if le.size else None
        out["landing_error_max_m"] = float(le.max()) if le.size else None
        # Landing error of returned balls only (the figure published systems quote).
        ret = np.array(
            [r.get("landing_error_m", math.nan) for r in self.records if r.get("outcome") == "return"], dtype=float
        )
        ret = ret[np.isfinite(ret)]
        out["landing_error_returned_mean_m"] = float(ret.mean()) if ret.size else None
        # ... and the share of returned balls within 20 cm of their target (a goal-conditioned robot's figure)
        out["returned_within_20cm"] = float(np.mean(ret <= 0.20)) if ret.size else None
        flags = sorted({k for r in self.records for k, v in r.items() if isinstance(v, bool) and k != "hit"})
        for key in flags:
            out[f"{key}_rate"] = float(np.mean([bool(r.get(key, False)) for r in self.records]))
            fails = [r for r in self.records if r.get("outcome") not in (None, "return")]
            if fails:
                out[f"{key}_rate_among_failures"] = float(np.mean([bool(r.get(key, False)) for r in fails]))
        extra_keys = sorted({k for r in self.records for k in r if k.startswith(_EXTRA_INFO_PREFIXES)})
        for key in extra_keys:
            v = np.array([r.get(key, math.nan) for r in self.records], dtype=float)
            v = v[np.isfinite(v)]
            out[f"{key}_mean"] = float(v.mean()) if v.size else None
        return out

    def failure_reasons(self) -> dict[str, dict[str, int]]:
        """The failed episodes (outcome other than ``return``) counted by outcome and by the executed stroke's clip
        reasons (``record["stroke_clip_reasons"]``: ``ik`` the contact pose out of reach, ``late`` the swing could
        not arrive in time, ``speed`` slowed below the asked paddle speed, ``joint_limit``, ``time``; ``none``: the
        stroke was executed as asked, so the failure lies in the command; ``unknown``: the env gives no reasons),
        e.g. ``{"miss": {"ik+joint_limit": 9, "none": 2}, "net": {"speed": 6}}``; most frequent first."""
        out: dict[str, dict[str, int]] = {}
        for r in self.records:
            o = r.get("outcome")
            if o is None or o == "return":
                continue
            why = r.get("stroke_clip_reasons")
            key = "unknown" if why is None else (why or "none")
            out.setdefault(str(o), {})
            out[str(o)][key] = out[str(o)].get(key, 0) + 1
        return {o: dict(sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))) for o, c in sorted(out.items())}

    def write_csv(self, path: str | Path) -> Path:
        """One row per episode: ``episode, seed, reward, length, outcome, hit, landing_error_m, ...``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        keys: list[str] = []
        for r in self.records:
            keys.extend(k for k in r if k not in keys)
        with path.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
            w.writeheader()
            for r in self.records:
                w.writerow({k: r.get(k, "") for k in keys})
        return path


def _record_from_info(info: dict[str, Any]) -> dict[str, Any]:
    rec: dict[str, Any] = {}
    if "outcome" in info:
        rec["outcome"] = str(info["outcome"])
    if "hit" in info:
        rec["hit"] = bool(info["hit"])
    if "landing_error_m" in info:
        v = info["landing_error_m"]
        rec["landing_error_m"] = float(v) if v is not None else math.nan
    for k, v in info.items():
        if (
            k.startswith(_EXTRA_INFO_PREFIXES)
            and isinstance(v, (int, float, np.floating, np.integer))
            and not isinstance(v, bool)
        ):
            rec[k] = float(v)
        elif k not in rec and isinstance(v, (bool, np.bool_)):  # flags such as stroke_clipped
            rec[k] = bool(v)
    if isinstance(info.get("stroke_clip_reasons"), (list, tuple)):  # why the executed stroke was clipped
        rec["stroke_clip_reasons"] = CLIP_REASON_SEP.join(sorted({str(r) for r in info["stroke_clip_reasons"]}))
    return rec


def check_episodes(episodes: int) -> int:
    """The episode count of an evaluation, ValueError unless in 1..1000000."""
    if episodes < 1 or episodes > 1_000_000:
        raise ValueError(f"episodes must be in 1..1000000, got {episodes}")
    return int(episodes)


def run_episodes(
    policy: Policy,
    env_id: str,
    episodes: int,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    env: Any | None = None,
    video: str | Path | None = None,
    video_episodes: int = 5,
    policy_name: str = "",
    on_reset: Callable[[Any], None] | None = None,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> EvalResult:
    """Run ``episodes`` seeded episodes (episode i reset with ``seed + i``) and collect one record each.

    ``env`` may be passed to reuse an environment (it must have been made from ``env_id``/``env_kwargs``);
    otherwise one is made and closed here. ``video`` writes the first ``video_episodes`` episodes with
    ``render_mode="rgb_array"`` (``.gif`` or, with imageio-ffmpeg, ``.mp4``). ``on_reset(env)`` is called after
    every reset (a scripted controller that reads the environment uses it); ``on_episode(record)`` after every
    episode (progress).
    """
    import gymnasium as gym

    check_episodes(episodes)
    if not 0 <= seed < 2**31:
        raise ValueError(f"seed must be in 0..2**31-1, got {seed}")
    env_kwargs = dict(env_kwargs or {})
    own = env is None
    frames: list[np.ndarray] = []
    if own:
        kw = dict(env_kwargs)
        if video is not None:
            kw["render_mode"] = "rgb_array"
        env = gym.make(env_id, **kw)
    result = EvalResult(env_id=env_id, episodes=episodes, seed=seed, env_kwargs=env_kwargs, policy=policy_name)
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            if on_reset is not None:
                on_reset(env)
            total, length, done = 0.0, 0, False
            last_info: dict[str, Any] = dict(info)
            while not done:
                action = policy(obs)
                obs, reward, terminated, truncated, last_info = env.step(action)
                total += float(reward)
                length += 1
                done = bool(terminated or truncated)
                if video is not None and i < video_episodes:
                    # pingpong envs replay the whole episode into ``frames``; others give one frame per step
                    replay = getattr(env.unwrapped, "frames", None)
                    if done and isinstance(replay, list) and replay:
                        frames.extend(np.asarray(f) for f in replay)
                    elif not isinstance(replay, list):
                        frame = env.render()
                        if isinstance(frame, (list, tuple)):
                            frames.extend(np.asarray(f) for f in frame)
                        elif frame is not None:
                            frames.append(np.asarray(frame))
            rec = {"episode": i, "seed": seed + i, "reward": total, "length": length}
            rec.update(_record_from_info(last_info))
            result.records.append(rec)
            if on_episode is not None:
                on_episode(rec)
    finally:
        if own:
            env.close()
    if video is not None:
        from pingpong_env.render import write_video

        write_video(video, frames, fps=30)
    return result


# ------------------------------------------------------------------------------------- high-level evaluation

#: Default env id when neither a run nor ``--env`` names one.
DEFAULT_ENV_ID = "PingPong-v0"


def scripted_policy(env: Any) -> Policy:
    """The hand-written controller of :mod:`pingpong_env.scripted` as a :class:`Policy` for ``env``."""
    try:
        from policies import scripted
    except ModuleNotFoundError as exc:
        raise ValueError(f"the scripted controller needs pingpong_env.scripted, which is missing ({exc})") from None
    return scripted.ScriptedController(env).act


def evaluate(
    run_or_model: str | Path | None = None,
    policy: str = "model",
    env_id: str | None = None,
    obs_mode: str | None = None,
    serve: str | None = None,
    episodes: int = 200,
    seed: int = 0,
    csv_path: str | Path | None = None,
    video: str | Path | None = None,
    which: str = "best",
    env_kwargs: dict[str, Any] | None = None,
    task_settings: dict[str, Any] | None = None,
    jobs: int = 1,
    progress: bool = False,
) -> tuple[dict[str, Any], EvalResult]:
    """Evaluate a run folder / model zip (``policy="model"``) or the scripted controller on seeded episodes.

    Env id, obs mode and serve preset default to the run's own (for a model) or :data:`DEFAULT_ENV_ID`.
    ``task_settings``: flat task settings (``{"stroke.fastest_posture": False}``) over the env's (and the run's)
    ``config``. ``jobs`` > 1: that many worker processes, each running a contiguous block of the seeds; every
    episode is reset with its own seed and the policy is deterministic, so the records are a single process's.
    ``progress``: show the episodes done on stderr (:mod:`pingpong_env.progress`). Returns the JSON summary (with
    ``csv`` = the per-episode file when written) and the full result.
    """
    if not (isinstance(jobs, int) and not isinstance(jobs, bool) and 1 <= jobs <= MAX_JOBS):
        raise ValueError(f"jobs must be an integer in 1..{MAX_JOBS}, got {jobs!r}")
    if jobs > 1:
        if video is not None:
            raise ValueError("a video needs jobs=1 (its episodes are rendered in one process)")
        return _evaluate_in_parallel(
            jobs,
            csv_path,
            progress,
            dict(
                run_or_model=run_or_model,
                policy=policy,
                env_id=env_id,
                obs_mode=obs_mode,
                serve=serve,
                episodes=episodes,
                seed=seed,
                which=which,
                env_kwargs=env_kwargs,
                task_settings=task_settings,
            ),
        )
    import gymnasium as gym

    from agents.models import ModelPolicy, check_model_spaces, describe_env, load_model, resolve_model
    from agents.packages import import_gym_packages

    if policy not in ("model", "scripted"):
        raise ValueError(f"policy must be 'model' or 'scripted', got {policy!r}")
    kw: dict[str, Any] = {}
    name = policy
    model = None
    if policy == "model":
        if run_or_model is None:
            raise ValueError("evaluate needs RUN_OR_MODEL (a run folder or a model .zip) unless --policy scripted")
        res = resolve_model(run_or_model, which=which)
        env_id = env_id or res.env_id or DEFAULT_ENV_ID
        kw.update(res.env_kwargs)
        obs_mode = obs_mode if obs_mode is not None else res.obs_mode
        serve = serve if serve is not None else res.serve
        name = str(res.model_path)
    else:
        env_id = env_id or DEFAULT_ENV_ID
    kw.update(env_kwargs or {})
    if task_settings:
        base = kw.get("config")
        if base is not None and not isinstance(base, dict):
            raise ValueError(
                f"task_settings need the env's config as a mapping of settings, got a {type(base).__name__}"
            )
        kw["config"] = {**(base or {}), **task_settings}
    if obs_mode is not None:
        kw["obs_mode"] = obs_mode
    if serve is not None:
        kw["serve"] = serve
    import_gym_packages()
    if env_id not in gym.registry and ":" not in env_id:
        raise ValueError(
            f"unknown environment id {env_id!r}; registered pingpong ids: "
            f"{', '.join(sorted(k for k in gym.registry if k.startswith('PingPong'))) or 'none'}"
        )
    from agents.config import check_env_kwargs

    check_env_kwargs(env_id, kw, where=f"the env kwargs of {env_id}")
    make_kw = dict(kw)
    if video is not None:
        make_kw["render_mode"] = "rgb_array"
    env = gym.make(env_id, **make_kw)
    if policy == "model":
        from agents.wrappers import apply_wrappers

        env = apply_wrappers(env, res.env_wrapper)  # e.g. a residual policy acts through its wrapper
    try:
        if policy == "model":
            model = load_model(res.model_path, algo=res.algo)
            trained_kw = dict(res.env_kwargs)
            for key, value in (("obs_mode", res.obs_mode), ("serve", res.serve)):
                if value is not None:
                    trained_kw[key] = value
            check_model_spaces(
                res.model_path,
                model.observation_space,
                model.action_space,
                describe_env(res.env_id, trained_kw),
                env_id,
                kw,
                env,
                hint="evaluate it on an env with the same spaces (without --env/--obs-mode it runs on its own)",
            )
            pol: Policy = ModelPolicy(model)
        else:
            pol = scripted_policy(env)
        with _episode_progress(progress, episodes) as bar:
            result = run_episodes(
                pol,
                env_id,
                episodes,
                seed=seed,
                env_kwargs=kw,
                env=env,
                video=video,
                policy_name=name,
                on_episode=lambda rec: bar.update(1) if _COUNTER is None else _count_episode(),
            )
    finally:
        env.close()
    summary = result.summary()
    if csv_path is not None:
        summary["csv"] = str(result.write_csv(csv_path))
    if video is not None:
        summary["video"] = str(video)
    return summary, result


#: The most worker processes ``evaluate(jobs=...)`` starts.
MAX_JOBS = 64


#: A worker process's shared count of finished episodes (set by :func:`_init_worker`; None in the parent).
_COUNTER: Any = None


def _init_worker(counter: Any) -> None:
    global _COUNTER
    _COUNTER = counter


def _count_episode() -> None:
    with _COUNTER.get_lock():
        _COUNTER.value += 1


def _episode_progress(on: bool, episodes: int):
    from pingpong_env.progress import Progress

    return Progress(total=episodes, desc="evaluate", unit="episodes", disable=not on or _COUNTER is not None)


def _evaluate_block(kwargs: dict[str, Any]) -> EvalResult:
    """One worker's block of seeds (a single-threaded torch: the workers share the machine's cores)."""
    try:
        import torch

        torch.set_num_threads(1)
    except ModuleNotFoundError:  # the scripted controller needs no torch
        pass
    return evaluate(**kwargs)[1]


def _evaluate_in_parallel(
    jobs: int, csv_path: str | Path | None, show_progress: bool, kwargs: dict[str, Any]
) -> tuple[dict[str, Any], EvalResult]:
    """:func:`evaluate` over ``jobs`` processes (spawned: PyBullet and torch are not fork-safe), episode blocks
    of sizes differing by at most one, merged in seed order; the workers count their finished episodes in a
    shared counter that the progress shows."""
    import multiprocessing
    from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

    episodes, seed = check_episodes(kwargs["episodes"]), int(kwargs["seed"])
    jobs = min(jobs, episodes)
    sizes = [episodes // jobs + (k < episodes % jobs) for k in range(jobs)]
    starts = [sum(sizes[:k]) for k in range(jobs)]
    blocks = [dict(kwargs, episodes=n, seed=seed + a) for n, a in zip(sizes, starts)]
    ctx = multiprocessing.get_context("spawn")
    counter = ctx.Value("i", 0)
    with (
        ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker, initargs=(counter,)) as pool,
        _episode_progress(show_progress, episodes) as bar,
    ):
        futures = [pool.submit(_evaluate_block, b) for b in blocks]
        pending = set(futures)
        while pending:
            _, pending = wait(pending, timeout=0.5, return_when=FIRST_EXCEPTION)
            bar.update(counter.value - bar.n)
            if any(f.done() and f.exception() is not None for f in futures):
                break
        parts = [f.result() for f in futures]
    records = []
    for a, part in zip(starts, parts):
        for rec in part.records:
            records.append({**rec, "episode": rec["episode"] + a})
    first = parts[0]
    result = EvalResult(
        env_id=first.env_id,
        episodes=episodes,
        seed=seed,
        records=records,
        env_kwargs=first.env_kwargs,
        policy=first.policy,
    )
    summary = result.summary()
    if csv_path is not None:
        summary["csv"] = str(result.write_csv(csv_path))
    return summary, result


def format_summary(s: dict[str, Any]) -> str:
    """A few human-readable lines for an evaluation summary."""
    lines = [
        f"policy {s.get('policy')} on {s['env_id']} {s.get('env_kwargs') or ''}: "
        f"{s['episodes']} episodes from seed {s['seed']}"
    ]
    if s.get("return_rate") is not None:
        lo, hi = s["return_rate_ci95"]
        lines.append(f"  return rate   {100 * s['return_rate']:.1f} %  (95 % CI {100 * lo:.1f}-{100 * hi:.1f} %)")
    if s.get("hit_rate") is not None:
        lines.append(f"  hit rate      {100 * s['hit_rate']:.1f} %")
    if s.get("landing_error_mean_m") is not None:
        lines.append(
            f"  landing error mean {100 * s['landing_error_mean_m']:.1f} cm, median "
            f"{100 * s['landing_error_median_m']:.1f} cm, p90 {100 * s['landing_error_p90_m']:.1f} cm "
            f"(n={s['landing_error_n']})"
        )
    if s.get("landing_error_returned_mean_m") is not None:
        lines.append(
            f"  returned balls: landing error mean {100 * s['landing_error_returned_mean_m']:.1f} cm, "
            f"{100 * s['returned_within_20cm']:.1f} % within 20 cm of the target"
        )
    if s.get("outcomes"):
        lines.append("  outcomes      " + ", ".join(f"{k} {v}" for k, v in s["outcomes"].items()))
    if s.get("failure_reasons"):
        lines.append(
            "  failures by the stroke's clip reasons  "
            + "; ".join(f"{o}: " + ", ".join(f"{k} {v}" for k, v in c.items()) for o, c in s["failure_reasons"].items())
        )
    lines.append(f"  mean reward   {s['mean_reward']:.4f}")
    if s.get("csv"):
        lines.append(f"  per-episode CSV: {s['csv']}")
    return "\n".join(lines)
