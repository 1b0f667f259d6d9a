"""Subcommands ``train``, ``evaluate`` and ``ablate`` (registered through :func:`register`, see agents.cli)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents.config import ALGOS

#: The env ``pingpong train`` trains on without ``--env``.
DEFAULT_TRAIN_ENV = "PingPong-v0"


def _train(args: argparse.Namespace):
    from agents.cli import CommandResult
    from agents.config import TrainConfig, load_hyperparams, parse_overrides, validate_hyperparams
    from agents.training import train

    if args.timesteps is not None and args.episodes is not None:
        raise ValueError("give either --timesteps or --episodes, not both")
    if args.resume:
        from agents.training import load_run_config

        run_cfg = load_run_config(args.resume)
        for option, given, own in (
            ("--env", args.env, run_cfg.env_id),
            ("--obs", args.obs, run_cfg.obs_mode),
            ("--serve", args.serve, run_cfg.serve),
        ):
            if given is not None and given != own:
                raise ValueError(
                    f"{option} {given}: train --resume {args.resume} continues the run's own "
                    f"environment ({option} {own}, see its config.yaml); drop {option} to resume, "
                    f"or start a new run with --out"
                )
        res = train(resume=args.resume, extra_episodes=args.episodes, extra_timesteps=args.timesteps)
    else:
        args.env = args.env or DEFAULT_TRAIN_ENV
        hp = load_hyperparams(args.algo, args.env, args.config)
        over = parse_overrides(args.hp)
        hp.update(over)
        hp = validate_hyperparams(args.algo, hp, where=f"{args.algo}[{args.env}] with --hp overrides")
        n_envs = args.n_envs if args.n_envs is not None else int(hp.get("n_envs", 1))
        out = args.out or f"runs/{args.algo}_{(args.obs or args.env).replace('/', '_')}_s{args.seed}"
        cfg = TrainConfig(
            env_id=args.env,
            algo=args.algo,
            obs_mode=args.obs,
            serve=args.serve,
            seed=args.seed,
            n_envs=n_envs,
            timesteps=args.timesteps,
            episodes=args.episodes,
            out=out,
            hyperparams=hp,
            eval_every=args.eval_every,
            eval_every_episodes=args.eval_every_episodes,
            eval_episodes=args.eval_episodes,
            checkpoint_every=args.checkpoint_every,
            progress=not args.no_progress,
            torch_threads=args.torch_threads,
            gym_packages=list(args.gym_packages or []),
        )
        res = train(cfg, overwrite=args.overwrite)
    d = res.to_dict()
    t = res.timing
    lines = [
        f"run {res.run_dir}: {res.num_timesteps} steps, {res.episodes} episodes, "
        + (
            "INTERRUPTED: checkpoint saved; continue with --resume " + str(res.run_dir)
            if res.interrupted
            else "finished"
        )
    ]
    if res.last_eval:
        e = res.last_eval
        if e.get("return_rate") not in (None, ""):
            lines.append(
                f"last evaluation: return rate {100 * float(e['return_rate']):.1f} % "
                f"(95 % CI {100 * float(e['return_rate_lo']):.1f}-{100 * float(e['return_rate_hi']):.1f})"
            )
        else:
            lines.append(f"last evaluation: mean reward {float(e['mean_reward']):.3f}")
    if t.get("total_s"):
        tot = t["total_s"]
        lines.append(
            "time: "
            + ", ".join(
                f"{k[:-2]} {t[k]:.1f} s ({100 * t[k] / tot:.0f} %)"
                for k in ("env_s", "learner_update_s", "eval_s", "checkpoint_s", "other_s")
                if k in t
            )
            + f" of {tot:.1f} s"
        )
    return CommandResult(data=d, text="\n".join(lines), exit_code=130 if res.interrupted else 0)


def _evaluate(args: argparse.Namespace):
    from agents.cli import CommandResult
    from agents.evaluation import evaluate, format_summary

    csv_path = args.csv
    if csv_path is None and args.policy == "model" and args.target and Path(args.target).is_dir():
        csv_path = Path(args.target) / f"eval_{args.serve or 'default'}_s{args.seed}_n{args.episodes}.csv"
    summary, _ = evaluate(
        args.target,
        policy=args.policy,
        env_id=args.env,
        obs_mode=args.obs,
        serve=args.serve,
        episodes=args.episodes,
        seed=args.seed,
        csv_path=csv_path,
        video=args.video,
        which=args.which,
        task_settings=task_settings(args.set),
        jobs=args.jobs,
    )
    return CommandResult(data=summary, text=format_summary(summary))


def task_settings(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as task settings (:func:`pingpong_env.task.parse_task_settings`)."""
    from pingpong_env.task import parse_task_settings

    return parse_task_settings(items)


def ablation_config(args: argparse.Namespace):
    """The :class:`agents.ablation.AblationConfig` of ``pingpong ablate``'s arguments: the sweep file's settings
    (``--sweep``), then the flags given (each wins over the file; ``--grid KEY=...`` replaces the file's KEY)."""
    from agents.ablation import AblationConfig, load_sweep, parse_grid
    from agents.config import parse_overrides

    kw = load_sweep(args.sweep) if args.sweep else {}
    if args.modes is not None:
        kw["modes"] = tuple(m.strip() for m in args.modes.split(",") if m.strip())
    if args.seed_list:
        try:
            kw["seeds"] = tuple(int(s) for s in args.seed_list.split(","))
        except ValueError:
            raise ValueError(f"--seed-list must be comma-separated integers, got {args.seed_list!r}") from None
    elif args.seeds is not None:
        if not 1 <= args.seeds <= 100:
            raise ValueError(f"--seeds must be in 1..100, got {args.seeds}")
        kw["seeds"] = tuple(range(args.seeds))
    kw["grid"] = {**kw.get("grid", {}), **parse_grid(args.grid)}  # --grid KEY=... replaces the file's KEY
    if args.hp:
        kw["overrides"] = {**kw.get("overrides", {}), **parse_overrides(args.hp)}
    for name, dest in (
        ("algo", "algo"),
        ("episodes", "episodes"),
        ("serve", "serve"),
        ("eval_episodes", "eval_episodes"),
        ("seed", "eval_seed"),
        ("curve_points", "curve_points"),
        ("curve_eval_episodes", "curve_eval_episodes"),
        ("jobs", "jobs"),
        ("out", "out"),
        ("config", "hyperparams_file"),
        ("address", "address"),
    ):
        if getattr(args, name) is not None:
            kw[dest] = getattr(args, name)
    if args.replan:
        kw["replan"] = True
    modes = kw.get("modes", ())
    ids = AblationConfig(replan=kw.get("replan", False)).env_ids
    for m in modes:
        if m not in ids:
            raise ValueError(f"--modes: unknown observation mode {m!r}; accepted {', '.join(ids)}")
    return AblationConfig(**kw)


def _ablate(args: argparse.Namespace):
    from agents.ablation import run_ablation
    from agents.cli import CommandResult

    rep = run_ablation(ablation_config(args), progress=not args.json, retry_failed=args.retry_failed)
    text = Path(rep["table"]).read_text() + f"\nfolder: {rep['folder']}\nplots: {', '.join(rep['plots'])}"
    if rep["interrupted"]:
        text += (
            f"\nINTERRUPTED: {rep['trials_not_run']} of {rep['trials']} trials not run; the same command "
            f"resumes the sweep (Tune experiment {rep['tune_experiment']})"
        )
    return CommandResult(data=rep, text=text, exit_code=130 if rep["interrupted"] else 0)


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add ``train``, ``evaluate`` and ``ablate``."""
    p = add("train", _train, "train a hitting policy with SAC/TD3/PPO (hyperparameters from agents/configs/ALGO.yaml)")
    p.add_argument(
        "--env",
        default=None,
        help=f"registered Gymnasium id (default {DEFAULT_TRAIN_ENV}; with --resume: "
        "the run's own, which cannot change)",
    )
    p.add_argument("--obs", default=None, help="observation mode passed as obs_mode= (default: the env's own)")
    p.add_argument(
        "--serve", default=None, help="serve preset passed as serve= (paper/paper_spin/topspin/backspin/sidespin/mixed)"
    )
    p.add_argument("--algo", default="sac", choices=ALGOS, help="algorithm (default sac)")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps (default: the YAML's n_timesteps)")
    p.add_argument("--episodes", type=int, default=None, help="stop after this many training episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the model and the training envs (default 0)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs, subprocesses when > 1 (default: YAML or 1)")
    p.add_argument("--out", default=None, help="run folder (default runs/ALGO_OBS_sSEED)")
    p.add_argument("--config", default=None, help="hyperparameter YAML (default agents/configs/ALGO.yaml)")
    p.add_argument("--hp", action="append", metavar="KEY=VALUE", help="override one hyperparameter (repeatable)")
    p.add_argument("--eval-every", type=int, default=None, help="evaluate every N env steps (default budget/10)")
    p.add_argument(
        "--eval-every-episodes",
        type=int,
        default=None,
        help="evaluate every N finished training episodes instead (a re-planning env's episode is many steps)",
    )
    p.add_argument(
        "--eval-episodes", type=int, default=100, help="seeded episodes per periodic evaluation (default 100)"
    )
    p.add_argument(
        "--checkpoint-every",
        type=int,
        default=None,
        help="checkpoint every N env steps (default: every fifth of the budget, its episodes or steps)",
    )
    p.add_argument(
        "--resume",
        default=None,
        metavar="RUN",
        help="continue RUN (step count, replay buffer); --episodes/--timesteps then add to its budget",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--torch-threads", type=int, default=1, help="torch threads of the learner (default 1)")
    p.add_argument("--gym-packages", nargs="*", default=None, help="extra modules to import to register env ids")

    p = add("evaluate", _evaluate, "evaluate a trained policy (or the scripted controller) on seeded episodes")
    p.add_argument("target", nargs="?", default=None, metavar="RUN_OR_MODEL", help="run folder or model .zip")
    p.add_argument("--policy", default="model", choices=("model", "scripted"), help="what to evaluate (default model)")
    p.add_argument("--env", default=None, help="env id (default: the run's, else PingPong-v0)")
    p.add_argument("--obs", default=None, help="observation mode (default: the run's)")
    p.add_argument("--serve", default=None, help="serve preset (default: the run's / the env's)")
    p.add_argument("--episodes", type=int, default=200, help="number of episodes (default 200)")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed SEED+i (default 0)")
    p.add_argument("--csv", default=None, help="per-episode CSV (default RUN/eval_SERVE_sSEED_nEPISODES.csv for a run)")
    p.add_argument("--video", default=None, metavar="FILE", help="write the first episodes as a video (.gif/.mp4)")
    p.add_argument("--which", default="best", choices=("best", "final"), help="model of a run folder (default best)")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a task setting for the episodes (repeatable; e.g. stroke.fastest_posture=false, "
        "camera.noise_std=0.005; the keys are pingpong_env.task.task_config_keys())",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="worker processes, each a contiguous block of the seeds (default 1; the records are those of one process)",
    )

    p = add(
        "ablate",
        _ablate,
        "sweep observation modes x env settings x seeds on Ray Tune: train and evaluate each trial; table and plots",
    )
    p.epilog = (
        "A sweep file (--sweep FILE, YAML) holds the same settings: modes, seeds (a list or a count), grid "
        "(KEY: [values]), algo, episodes, serve, eval_episodes, eval_seed, curve_points, curve_eval_episodes, "
        "jobs, out, config, hp (mapping), replan, address; flags given on the command line win. "
        "An interrupted sweep (Ctrl-C) resumes with the same command (Tune's restore)."
    )
    p.add_argument(
        "--modes",
        default=None,
        help="comma-separated observation modes (default all six: adaptive,fixed,poly,learned,oracle,raw)",
    )
    p.add_argument("--seeds", type=int, default=None, help="number of seeds 0..N-1 (default 3)")
    p.add_argument("--seed-list", default=None, help="explicit comma-separated training seeds")
    p.add_argument(
        "--grid",
        action="append",
        metavar="KEY=V1,V2,...",
        help="sweep an env setting (repeatable; every combination is a trial): a dotted path into the "
        "env's TaskConfig, e.g. camera.noise_std=0,0.002,0.005 [m], camera.rate_hz=60,120 [Hz], "
        "camera.latency=0,0.01 [s], camera.dropout=0,0.1, camera.outlier_prob=0,0.05, "
        "decision_x=-0.5,-0.3,0 [m] (the decision plane); values parsed as YAML, or one YAML list",
    )
    p.add_argument("--sweep", default=None, metavar="FILE", help="YAML sweep file (see below)")
    p.add_argument("--algo", default=None, choices=ALGOS, help="algorithm (default sac)")
    p.add_argument("--episodes", type=int, default=None, help="training episodes per trial (default 2000)")
    p.add_argument("--serve", default=None, help="serve preset (default paper)")
    p.add_argument("--eval-episodes", type=int, default=None, help="final evaluation episodes per trial (default 200)")
    p.add_argument("--seed", type=int, default=None, help="first evaluation seed (default 0)")
    p.add_argument("--curve-points", type=int, default=None, help="periodic evaluations per trial (default 10)")
    p.add_argument(
        "--curve-eval-episodes", type=int, default=None, help="episodes per periodic evaluation (default 100)"
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="CPUs of the local Ray started for the sweep, one trial "
        "each (default 2; with --address the cluster's CPUs decide)",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="run the trials on this existing Ray cluster "
        "(HOST:PORT of its head, ray://HOST:PORT or auto) instead of a local Ray; the results folder "
        "must be on a file system all its nodes share",
    )
    p.add_argument("--retry-failed", action="store_true", help="on a resume, run the trials that failed again")
    p.add_argument(
        "--out",
        default=None,
        help="results folder (default results/ablation_ALGO_Nep_Kseeds_SERVE, _sweep_KEYS with --grid)",
    )
    p.add_argument("--config", default=None, help="hyperparameter YAML (default agents/configs/ALGO.yaml)")
    p.add_argument("--hp", action="append", metavar="KEY=VALUE", help="override one hyperparameter (repeatable)")
    p.add_argument(
        "--replan",
        action="store_true",
        help="train in the re-planning envs (PingPongReplan*-v0, one "
        "decision per camera frame; folder suffix _replan) instead of the one-step ones",
    )
