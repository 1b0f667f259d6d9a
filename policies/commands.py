"""Subcommands that run a policy (see :mod:`agents.cli` for the protocol): ``pingpong render`` writes a GIF or an
MP4 of hitting episodes, with the predictor's answer drawn over each frame (:mod:`pingpong_env.render`);
``pingpong returnable`` counts the seeded episodes some stroke of the action space returns
(:mod:`policies.returnable`), the ceiling of every policy's return rate on those seeds.

The policy is ``scripted`` (:class:`policies.scripted.ScriptedController`) or the path of a stable-baselines3 model
zip (loaded here lazily, so that nothing below the training harness imports it).
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pingpong_env.observations import OBS_MODES
from pingpong_env.registration import ENTRY_POINTS, resolve_id
from pingpong_env.world.serves import PRESETS


def env_kwargs(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """(id, keyword arguments) of the environment that ``--env``, ``--obs-mode``, ``--serve`` and ``--set`` ask for;
    a deprecated id is its new one with its mode (FutureWarning); ValueError listing the accepted ids, serve presets
    or task settings for an unknown one (before anything is built)."""
    from pingpong_env.task import parse_task_settings

    env_id, obs_mode = resolve_id(args.env, args.obs_mode)
    if args.serve not in PRESETS:
        raise ValueError(f"unknown serve preset {args.serve!r}; accepted: {', '.join(PRESETS)}")
    if obs_mode is not None and obs_mode not in OBS_MODES:
        raise ValueError(f"unknown obs_mode {obs_mode!r}; accepted: {', '.join(OBS_MODES)}")
    settings = parse_task_settings(args.set)
    kw: dict[str, Any] = {"serve": args.serve}
    if obs_mode is not None:
        kw["obs_mode"] = obs_mode
    if settings:
        kw["config"] = settings
    return env_id, kw


def _load_sb3(path: Path):
    import stable_baselines3 as sb3

    errors = []
    for name in ("PPO", "SAC", "TD3", "A2C", "DDPG"):
        try:
            return getattr(sb3, name).load(str(path), device="cpu")
        except Exception as exc:  # wrong algorithm class for this zip: try the next one
            errors.append(f"{name}: {exc}")
    raise ValueError(f"could not load {path} as a stable-baselines3 model (PPO/SAC/TD3/A2C/DDPG): {errors[-1]}")


def _render(args: argparse.Namespace):
    import gymnasium as gym

    import pingpong_env  # noqa: F401  (registers the ids)
    from pingpong_env.render import write_video
    from policies.scripted import ScriptedController

    env_id, kw = env_kwargs(args)
    if env_id == "PingPongGoal-v0" and args.policy == "scripted":
        raise ValueError("the scripted policy plays PingPong-v0 and PingPongReplan-v0; PingPongGoal-v0 needs a model")
    if not (1 <= args.episodes <= 100):
        raise ValueError(f"--episodes must be in [1, 100], got {args.episodes}")
    if not (1 <= args.fps <= 120):
        raise ValueError(f"--fps must be in [1, 120], got {args.fps}")
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {out.name!r}")
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096):
        raise ValueError(f"--width and --height must be in [16, 4096] px, got {args.width} x {args.height}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make(
            env_id,
            render_mode="rgb_array",
            render_size=(args.width, args.height),
            render_markers=not args.no_markers,
            **kw,
        )
    try:
        if args.policy == "scripted":
            ctl = ScriptedController(env)
            act: Callable[[np.ndarray], np.ndarray] = ctl.act
        else:
            path = Path(args.policy)
            if not path.exists():
                raise FileNotFoundError(path)
            model = _load_sb3(path)
            act = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
        frames: list[np.ndarray] = []
        outcomes = []
        for i in range(args.episodes):
            obs, _ = env.reset(seed=args.seed + i)
            done = False
            while not done:  # one step, or one per decision of a re-planning env
                obs, reward, done, _, info = env.step(act(obs))
            frames.extend(env.unwrapped.frames)
            outcomes.append({"outcome": info["outcome"], "reward": float(reward)})
    finally:
        env.close()
    write_video(out, frames, args.fps)
    data = {"path": str(out), "frames": len(frames), "episodes": outcomes}
    text = f"wrote {out} ({len(frames)} frames): " + ", ".join(o["outcome"] for o in outcomes)
    return data, text


MAX_JOBS = 16


def _returnable(args: argparse.Namespace):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from policies.returnable import ReturnableConfig, returnable_block

    env_id, kw = env_kwargs(args)
    if not (1 <= args.episodes <= 100_000):
        raise ValueError(f"--episodes must be in [1, 100000], got {args.episodes}")
    if not (0 <= args.seed < 2**31):
        raise ValueError(f"--seed must be in [0, 2**31), got {args.seed}")
    if not (1 <= args.jobs <= MAX_JOBS):
        raise ValueError(f"--jobs must be in [1, {MAX_JOBS}], got {args.jobs}")
    cfg = ReturnableConfig(faces=args.faces, speeds=args.speeds)
    settings = kw.get("config", {})
    seeds = list(range(args.seed, args.seed + args.episodes))
    jobs = min(args.jobs, len(seeds))
    if jobs == 1:
        rows = returnable_block(env_id, seeds, kw, cfg)
    else:  # contiguous blocks of the seeds, in spawned processes (PyBullet is not fork-safe)
        k, r = divmod(len(seeds), jobs)
        blocks, start = [], 0
        for j in range(jobs):
            blocks.append(seeds[start : start + k + (j < r)])
            start += k + (j < r)
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            rows = [
                row
                for part in pool.map(returnable_block, [env_id] * jobs, blocks, [kw] * jobs, [cfg] * jobs)
                for row in part
            ]
    n_ok = sum(r["returnable"] for r in rows)
    n_time = sum(r["in_time"] for r in rows)
    reasons = {why: sum(r["reason"] == why for r in rows) for why in ("reach", "landing", "no_crossing")}
    data = {
        "env_id": env_id,
        "obs_mode": kw.get("obs_mode", "adaptive"),
        "serve": args.serve,
        "settings": settings,
        "episodes": len(rows),
        "seed": args.seed,
        "faces": cfg.faces,
        "speeds": cfg.speeds,
        "returnable": n_ok,
        "ceiling": n_ok / len(rows),
        "in_time": n_time,
        "unreturnable_by_reason": reasons,
        "unreturnable": [
            {k: r[k] for k in ("seed", "reason", "hit_pos", "reachable_faces")} for r in rows if not r["returnable"]
        ],
        "returnable_not_in_time": [r["seed"] for r in rows if r["returnable"] and not r["in_time"]],
    }
    where = f"{env_id} ({data['obs_mode']}) on {args.serve!r} serves{' ' + str(settings) if settings else ''}"
    text = (
        f"{where}, seeds {args.seed}-"
        f"{args.seed + len(rows) - 1}: {n_ok} of {len(rows)} episodes returnable by some stroke the action space "
        f"commands ({100 * n_ok / len(rows):.1f} %, the ceiling of any policy's return rate on these seeds; "
        f"{n_time} by a stroke the planner swings in time from the first decision); unreturnable: "
        + ", ".join(f"{k} {v}" for k, v in reasons.items())
    )
    for r in data["unreturnable"]:
        hp = r["hit_pos"]
        where = "" if hp is None else f" (crossing y = {hp[1]:+.2f} m, z = {hp[2]:+.2f} m)"
        text += f"\n  seed {r['seed']}: {r['reason']}{where}"
    return data, text


def _env_flags(p: argparse.ArgumentParser, default_env: str, default_serve: str) -> None:
    """``--env``, ``--obs-mode``, ``--serve`` and ``--set``: the environment a command builds."""
    p.add_argument(
        "--env", default=default_env, help=f"environment id: {', '.join(ENTRY_POINTS)} (default {default_env})"
    )
    p.add_argument(
        "--obs-mode", default=None, help=f"observation mode: {', '.join(OBS_MODES)} (default: the id's, adaptive)"
    )
    p.add_argument(
        "--serve", default=default_serve, help=f"serve preset: {', '.join(PRESETS)} (default {default_serve})"
    )
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="task setting, repeatable, e.g. arm.rail_limit=1.2 (keys: pingpong_env.task.task_config_keys())",
    )


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add ``render`` and ``returnable``."""
    p = add("render", _render, "render hitting episodes to a GIF or MP4 with the scripted or a trained policy")
    _env_flags(p, "PingPong-v0", "paper")
    p.add_argument("--policy", default="scripted", help="'scripted' or the path of a stable-baselines3 model zip")
    p.add_argument("--episodes", type=int, default=3, help="number of episodes, 1-100 (default 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode, then seed+1, ... (default 0)")
    p.add_argument("--fps", type=int, default=30, help="frames per second of the video, 1-120 (default 30)")
    p.add_argument("--width", type=int, default=640, help="image width [px], 16-4096 (default 640)")
    p.add_argument("--height", type=int, default=480, help="image height [px], 16-4096 (default 480)")
    p.add_argument("--no-markers", action="store_true", help="plain frames: no ball trail, predictions or target")
    p.add_argument("--out", default="episodes.gif", help="output video: .gif or .mp4 (default episodes.gif)")

    p = add(
        "returnable",
        _returnable,
        "count the seeded episodes some stroke of the action space returns: every policy's ceiling on those seeds",
    )
    _env_flags(p, "PingPongReplan-v0", "mixed")
    p.add_argument("--episodes", type=int, default=500, help="number of seeded episodes, 1-100000 (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode, then seed+1, ... (default 0)")
    p.add_argument(
        "--faces", type=int, default=13, help="grid points per face angle over +-60 deg, odd, >= 3 (default 13)"
    )
    p.add_argument(
        "--speeds", type=int, default=17, help="grid points of the paddle speed over 0-4 m/s, >= 2 (default 17)"
    )
    p.add_argument("--jobs", type=int, default=1, help=f"worker processes, 1-{MAX_JOBS} (default 1)")
