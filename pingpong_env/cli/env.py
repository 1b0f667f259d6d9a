"""``pingpong render``: write a GIF or an MP4 (imageio-ffmpeg's own ffmpeg) of hitting episodes, with the predictor's
answer drawn over each frame (:mod:`pingpong_env.render`; ``--no-markers`` turns it off). ``pingpong returnable``:
which seeded episodes any policy could return (:mod:`pingpong_env.returnable`), the ceiling of every return rate on
those seeds.

The policy is ``scripted`` (:class:`pingpong_env.scripted.ScriptedController`) or the path of a
stable-baselines3 model zip (loaded lazily here, so pingpong_env itself never imports the training harness).
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pingpong_env.registration import ENV_IDS, REPLAN_ENV_IDS

RENDER_IDS = (*ENV_IDS, *REPLAN_ENV_IDS)  # one-step and re-planning ids (the arm drawn along every re-plan)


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
    from pingpong_env.scripted import ScriptedController
    from pingpong_env.task import parse_task_settings

    if args.env not in RENDER_IDS:
        raise ValueError(f"unknown env {args.env!r}; accepted: {', '.join(RENDER_IDS)}")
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
    settings = parse_task_settings(args.set)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make(
            args.env,
            serve=args.serve,
            render_mode="rgb_array",
            render_size=(args.width, args.height),
            render_markers=not args.no_markers,
            **({"config": settings} if settings else {}),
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

    from pingpong_env.returnable import ReturnableConfig, returnable_block
    from pingpong_env.task import parse_task_settings

    if args.env not in RENDER_IDS:
        raise ValueError(f"unknown env {args.env!r}; accepted: {', '.join(RENDER_IDS)}")
    if not (1 <= args.episodes <= 100_000):
        raise ValueError(f"--episodes must be in [1, 100000], got {args.episodes}")
    if not (0 <= args.seed < 2**31):
        raise ValueError(f"--seed must be in [0, 2**31), got {args.seed}")
    if not (1 <= args.jobs <= MAX_JOBS):
        raise ValueError(f"--jobs must be in [1, {MAX_JOBS}], got {args.jobs}")
    cfg = ReturnableConfig(faces=args.faces, speeds=args.speeds)
    settings = parse_task_settings(args.set)
    kw: dict = {"serve": args.serve, **({"config": settings} if settings else {})}
    seeds = list(range(args.seed, args.seed + args.episodes))
    jobs = min(args.jobs, len(seeds))
    if jobs == 1:
        rows = returnable_block(args.env, seeds, kw, cfg)
    else:  # contiguous blocks of the seeds, in spawned processes (PyBullet is not fork-safe)
        k, r = divmod(len(seeds), jobs)
        blocks, start = [], 0
        for j in range(jobs):
            blocks.append(seeds[start : start + k + (j < r)])
            start += k + (j < r)
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            rows = [
                row
                for part in pool.map(returnable_block, [args.env] * jobs, blocks, [kw] * jobs, [cfg] * jobs)
                for row in part
            ]
    n_ok = sum(r["returnable"] for r in rows)
    n_time = sum(r["in_time"] for r in rows)
    reasons = {why: sum(r["reason"] == why for r in rows) for why in ("reach", "landing", "no_crossing")}
    data = {
        "env_id": args.env,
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
    text = (
        f"{args.env} on {args.serve!r} serves{' ' + str(settings) if settings else ''}, seeds {args.seed}-"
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


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    p = add("render", _render, "render hitting episodes to a GIF/MP4 with the scripted or a trained policy")
    p.add_argument("--env", default="PingPong-v0", help=f"environment id ({', '.join(RENDER_IDS)})")
    p.add_argument(
        "--serve", default="paper", help="serve preset (paper, paper_spin, topspin, backspin, sidespin, mixed, rally)"
    )
    p.add_argument("--policy", default="scripted", help="'scripted' or the path of a stable-baselines3 model zip")
    p.add_argument("--episodes", type=int, default=3, help="number of episodes, 1-100")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    p.add_argument("--fps", type=int, default=30, help="frames per second of the output, 1-120")
    p.add_argument("--width", type=int, default=640, help="image width [px] (default 640)")
    p.add_argument("--height", type=int, default=480, help="image height [px] (default 480)")
    p.add_argument(
        "--no-markers",
        action="store_true",
        help="plain frames: no ball trail, predicted bounce / hit markers or landing target",
    )
    p.add_argument("--out", default="episodes.gif", help="output file: .gif or .mp4")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a task setting for the episodes, as for pingpong evaluate (repeatable; e.g. "
        "arm.rail_limit=1.2; the keys are pingpong_env.task.task_config_keys())",
    )

    p = add(
        "returnable",
        _returnable,
        "which seeded episodes some stroke of the action space can return (the "
        "ball's true crossing of the hit plane met on the blade, every reachable face and paddle speed on a grid, "
        "the world's rubber and flight): the ceiling of any policy's return rate on those seeds",
    )
    p.add_argument(
        "--env",
        default="PingPongReplan-v0",
        help="environment id (its first decision, hit plane and arm; default PingPongReplan-v0)",
    )
    p.add_argument("--serve", default="mixed", help="serve preset (default mixed)")
    p.add_argument("--episodes", type=int, default=500, help="number of seeded episodes, 1-100000 (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...; default 0)")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a task setting, as for pingpong evaluate (repeatable; e.g. arm.rail_limit=1.2)",
    )
    p.add_argument(
        "--faces", type=int, default=13, help="grid points per face angle over +-60 deg (odd, >= 3; default 13)"
    )
    p.add_argument(
        "--speeds", type=int, default=17, help="grid points of the paddle speed over 0-4 m/s (>= 2; default 17)"
    )
    p.add_argument("--jobs", type=int, default=1, help=f"worker processes, 1-{MAX_JOBS} (default 1)")
