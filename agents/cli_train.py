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
    settings = task_settings(args.set)
    if args.resume:
        from agents.training import load_run_config

        run_cfg = load_run_config(args.resume)
        if settings:
            raise ValueError(
                f"--set: train --resume {args.resume} continues the run's own task settings (see its config.yaml); "
                f"drop --set to resume, or start a new run with --out"
            )
        for option, given, own in (
            ("--env", args.env, run_cfg.env_id),
            ("--obs-mode", args.obs_mode, run_cfg.obs_mode),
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
        hp = load_hyperparams(args.algo, args.env, args.config, obs_mode=args.obs_mode)
        over = parse_overrides(args.hp)
        hp.update(over)
        hp = validate_hyperparams(args.algo, hp, where=f"{args.algo}[{args.env}] with --hp overrides")
        n_envs = args.n_envs if args.n_envs is not None else int(hp.get("n_envs", 1))
        out = args.out or f"runs/{args.algo}_{(args.obs_mode or args.env).replace('/', '_')}_s{args.seed}"
        env_kwargs: dict[str, Any] = {}
        if settings:  # over the YAML's env_kwargs config, as evaluate --set does over the run's
            base = (hp.get("env_kwargs") or {}).get("config")
            if base is not None and not isinstance(base, dict):
                raise ValueError(f"--set needs the env_kwargs config as a mapping of settings, got {base!r}")
            env_kwargs["config"] = {**(base or {}), **settings}
        cfg = TrainConfig(
            env_id=args.env,
            algo=args.algo,
            obs_mode=args.obs_mode,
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
            env_kwargs=env_kwargs,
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

    csv_path, video = evaluation_outputs(args.out)
    if csv_path is None and args.policy == "model" and args.target and Path(args.target).is_dir():
        csv_path = Path(args.target) / f"eval_{args.serve or 'default'}_s{args.seed}_n{args.episodes}.csv"
    summary, _ = evaluate(
        args.target,
        policy=args.policy,
        env_id=args.env,
        obs_mode=args.obs_mode,
        serve=args.serve,
        episodes=args.episodes,
        seed=args.seed,
        csv_path=csv_path,
        video=video,
        which=args.which,
        task_settings=task_settings(args.set),
        jobs=args.jobs,
        progress=True,
    )
    return CommandResult(data=summary, text=format_summary(summary))


#: What ``evaluate --out FILE`` writes, by the file's suffix.
CSV_SUFFIXES: tuple[str, ...] = (".csv",)
VIDEO_SUFFIXES: tuple[str, ...] = (".gif", ".mp4")


def evaluation_outputs(items: list[str] | None) -> tuple[str | None, str | None]:
    """(per-episode CSV, video) of ``evaluate --out FILE ...``: a ``.csv`` file gets the records, a ``.gif`` or
    ``.mp4`` file the first episodes' video; ValueError for another suffix or two files of one kind."""
    csv_path = video = None
    for item in items or []:
        suffix = Path(item).suffix.lower()
        if suffix in CSV_SUFFIXES:
            if csv_path is not None:
                raise ValueError(f"--out: two per-episode CSV files, {csv_path} and {item}; give one")
            csv_path = item
        elif suffix in VIDEO_SUFFIXES:
            if video is not None:
                raise ValueError(f"--out: two videos, {video} and {item}; give one")
            video = item
        else:
            raise ValueError(
                f"--out {item}: unknown output kind {suffix or '(no suffix)'!r}; accepted: "
                f"{', '.join(CSV_SUFFIXES)} (per-episode records), {', '.join(VIDEO_SUFFIXES)} (video)"
            )
    return csv_path, video


def task_settings(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as task settings (:func:`pingpong_env.task.parse_task_settings`)."""
    from pingpong_env.task import parse_task_settings

    return parse_task_settings(items)


def ablation_config(args: argparse.Namespace):
    """The :class:`agents.ablation.AblationConfig` of ``pingpong ablate``'s arguments: the sweep file's settings
    (``--sweep``), then the flags given (each wins over the file; ``--grid KEY=...`` replaces the file's KEY)."""
    from agents.ablation import AblationConfig, load_sweep, parse_grid
    from agents.config import parse_overrides
    from pingpong_env.observations import OBS_MODES

    kw = load_sweep(args.sweep) if args.sweep else {}
    if args.obs_mode is not None:  # a list, each item possibly comma-separated (the old --modes a,b)
        kw["modes"] = tuple(m.strip() for item in args.obs_mode for m in item.split(",") if m.strip())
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
    for key, value in task_settings(args.set).items():  # --set KEY=VALUE: an axis of one value
        if key in kw["grid"] and kw["grid"][key] != [value]:
            raise ValueError(f"--set {key}: the key is swept too (--grid or the sweep file); give it once")
        kw["grid"][key] = [value]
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
    for m in kw.get("modes", ()):
        if m not in OBS_MODES:
            raise ValueError(f"--obs-mode: unknown observation mode {m!r}; accepted {', '.join(OBS_MODES)}")
    return AblationConfig(**kw)


def _ablate(args: argparse.Namespace):
    from agents.ablation import run_ablation
    from agents.cli import CommandResult

    rep = run_ablation(ablation_config(args), progress=True, retry_failed=args.retry_failed)
    text = Path(rep["table"]).read_text() + f"\nfolder: {rep['folder']}\nplots: {', '.join(rep['plots'])}"
    if rep["interrupted"]:
        text += (
            f"\nINTERRUPTED: {rep['trials_not_run']} of {rep['trials']} trials not run; the same command "
            f"resumes the sweep (Tune experiment {rep['tune_experiment']})"
        )
    return CommandResult(data=rep, text=text, exit_code=130 if rep["interrupted"] else 0)


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a task setting, repeatable (e.g. camera.noise_std=0.005; keys: pingpong_env.task.task_config_keys())",
    )


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add ``train``, ``evaluate`` and ``ablate``."""
    from pingpong_env.world.serves import PRESETS
    from predictor.compat import renamed_flag

    p = add("train", _train, "train a hitting policy with SAC/TD3/PPO (hyperparameters from agents/configs/ALGO.yaml)")
    p.add_argument("--env", default=None, help=f"Gymnasium id (default {DEFAULT_TRAIN_ENV}; with --resume the run's)")
    p.add_argument("--obs-mode", default=None, help="observation mode, the env's obs_mode= (default: the env's own)")
    p.add_argument("--serve", default=None, choices=PRESETS, help="serve preset (default: the YAML's or the env's)")
    _add_set(p)
    p.add_argument("--algo", default="sac", choices=ALGOS, help="algorithm (default sac)")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps (default: the YAML's n_timesteps)")
    p.add_argument("--episodes", type=int, default=None, help="stop after this many training episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the model and the training envs (default 0)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs, subprocesses when > 1 (default: YAML or 1)")
    p.add_argument("--out", default=None, help="run folder (default runs/ALGO_OBSMODE_sSEED)")
    p.add_argument("--config", default=None, help="hyperparameter YAML (default agents/configs/ALGO.yaml)")
    p.add_argument("--hp", action="append", metavar="KEY=VALUE", help="override one hyperparameter (repeatable)")
    p.add_argument("--eval-every", type=int, default=None, help="evaluate every N env steps (default budget/10)")
    p.add_argument(
        "--eval-every-episodes", type=int, default=None, help="evaluate every N finished training episodes instead"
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
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines on stderr")
    p.add_argument("--torch-threads", type=int, default=1, help="torch threads of the learner (default 1)")
    p.add_argument("--gym-packages", nargs="*", default=None, help="extra modules to import to register env ids")
    renamed_flag(p, "--obs", "--obs-mode")

    p = add("evaluate", _evaluate, "evaluate a trained policy (or the scripted controller) on seeded episodes")
    p.add_argument("target", nargs="?", default=None, metavar="RUN_OR_MODEL", help="run folder or model .zip")
    p.add_argument("--policy", default="model", choices=("model", "scripted"), help="what to evaluate (default model)")
    p.add_argument("--env", default=None, help="env id (default: the run's, else PingPong-v0)")
    p.add_argument("--obs-mode", default=None, help="observation mode, the env's obs_mode= (default: the run's)")
    p.add_argument("--serve", default=None, choices=PRESETS, help="serve preset (default: the run's / the env's)")
    p.add_argument("--episodes", type=int, default=200, help="number of episodes (default 200)")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed SEED+i (default 0)")
    p.add_argument(
        "--out",
        action="append",
        default=None,
        metavar="FILE",
        help="output file, repeatable: .csv the per-episode records (default RUN/eval_SERVE_sSEED_nEPISODES.csv "
        "for a run folder), .gif/.mp4 a video of the first episodes",
    )
    p.add_argument("--which", default="best", choices=("best", "final"), help="model of a run folder (default best)")
    _add_set(p)
    p.add_argument(
        "--jobs", type=int, default=1, help="worker processes, each a contiguous block of the seeds (default 1)"
    )
    renamed_flag(p, "--obs", "--obs-mode")
    renamed_flag(p, "--csv", "--out")
    renamed_flag(p, "--video", "--out")

    p = add(
        "ablate",
        _ablate,
        "sweep observation modes x env settings x seeds on Ray Tune: train and evaluate each trial; table and plots",
    )
    p.epilog = (
        "A sweep file (--sweep FILE, YAML) holds the same settings: obs_mode (a list), seeds (a list or a count), "
        "grid (KEY: [values]), algo, episodes, serve, eval_episodes, eval_seed, curve_points, curve_eval_episodes, "
        "jobs, out, config, hp (mapping), replan, address; flags given on the command line win. "
        "An interrupted sweep (Ctrl-C) resumes with the same command (Tune's restore)."
    )
    p.add_argument(
        "--obs-mode",
        nargs="+",
        default=None,
        metavar="MODE",
        help="observation modes swept (default all six: adaptive fixed poly learned oracle raw)",
    )
    p.add_argument("--seeds", type=int, default=None, help="number of seeds 0..N-1 (default 3)")
    p.add_argument("--seed-list", default=None, help="explicit comma-separated training seeds")
    p.add_argument(
        "--grid",
        action="append",
        metavar="KEY=V1,V2,...",
        help="sweep a task setting, repeatable, every combination a trial (e.g. camera.noise_std=0,0.002 [m]; "
        "values parsed as YAML)",
    )
    _add_set(p)
    p.add_argument("--sweep", default=None, metavar="FILE", help="YAML sweep file (see below)")
    p.add_argument("--algo", default=None, choices=ALGOS, help="algorithm (default sac)")
    p.add_argument("--episodes", type=int, default=None, help="training episodes per trial (default 2000)")
    p.add_argument("--serve", default=None, choices=PRESETS, help="serve preset (default paper)")
    p.add_argument("--eval-episodes", type=int, default=None, help="final evaluation episodes per trial (default 200)")
    p.add_argument("--seed", type=int, default=None, help="first evaluation seed (default 0)")
    p.add_argument("--curve-points", type=int, default=None, help="periodic evaluations per trial (default 10)")
    p.add_argument(
        "--curve-eval-episodes", type=int, default=None, help="episodes per periodic evaluation (default 100)"
    )
    p.add_argument(
        "--jobs", type=int, default=None, help="CPUs of the local Ray, one trial each (default 2; not with --address)"
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="an existing Ray cluster (HOST:PORT, ray://HOST:PORT or auto; the results folder on a shared disk)",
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
        "--replan", action="store_true", help="train in the re-planning env (PingPongReplan-v0; folder suffix _replan)"
    )
    renamed_flag(p, "--modes", "--obs-mode")
