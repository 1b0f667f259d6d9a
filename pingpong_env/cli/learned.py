"""``pingpong train-learned``: collect simulated flights (or read recorded datasets) and train the ``learned``
predictor (:mod:`predictor.methods.learned`).

The shipped ``predictor/models/learned.npz`` is ``pingpong train-learned --seed 1 --out predictor/models/learned.npz``:
the default mixture of 2607 flights (the serve presets and counts the packaged adaptive model was fitted on) through
the default camera, seed 1 for every preset.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Serve presets and flight counts of the default training set (those of the packaged adaptive model's data).
MIXTURE: tuple[tuple[str, int], ...] = (
    ("paper", 1107),
    ("topspin", 300),
    ("backspin", 300),
    ("sidespin", 300),
    ("mixed", 300),
    ("rally", 300),
)
DEFAULT_FLIGHTS = sum(n for _, n in MIXTURE)


def mixture_counts(flights: int) -> list[tuple[str, int]]:
    """The default mixture scaled to ``flights`` in total (each preset at least one flight)."""
    if flights < len(MIXTURE):
        raise ValueError(f"--episodes must be >= {len(MIXTURE)} (one per serve preset of the mixture), got {flights}")
    counts = [max(1, round(flights * n / DEFAULT_FLIGHTS)) for _, n in MIXTURE]
    counts[0] += flights - sum(counts)
    return [(p, c) for (p, _), c in zip(MIXTURE, counts)]


def _train_learned(args: argparse.Namespace):
    from predictor.data import load_dataset, merge_datasets
    from predictor.interface import DEFAULT_HIT_PLANE_X
    from predictor.methods.learned import LearnedConfig, train_learned

    if args.epochs < 1:
        raise ValueError(f"--epochs must be >= 1, got {args.epochs}")
    if not 1 <= args.episodes <= 100_000:
        raise ValueError(f"--episodes must be in [1, 100000], got {args.episodes}")
    hpx = DEFAULT_HIT_PLANE_X if args.hit_plane_x is None else float(args.hit_plane_x)
    if args.data:
        ds = merge_datasets([load_dataset(p) for p in args.data])
        if args.hit_plane_x is not None and float(ds.meta.get("hit_plane_x", hpx)) != hpx:
            raise ValueError(
                f"--hit-plane-x {hpx} differs from the datasets' hit plane x = "
                f"{ds.meta.get('hit_plane_x')} m (their hit-plane states are recorded there)"
            )
        hpx = float(ds.meta.get("hit_plane_x", hpx))
        source: dict[str, Any] = {"data": [Path(p).name for p in args.data]}
    else:
        from pingpong_env.world.dataset import collect

        parts = mixture_counts(args.episodes)
        bar = None
        if not args.json:
            from tqdm import tqdm

            bar = tqdm(total=args.episodes, desc="collect", unit="flight")
        dss = [
            collect(n, preset, args.seed, hit_plane_x=hpx, progress=(lambda i: bar.update(1)) if bar else None)
            for preset, n in parts
        ]
        if bar:
            bar.close()
        ds = merge_datasets(dss)
        source = {"collected": dict(parts), "collect_seed": args.seed}
    cfg = LearnedConfig(epochs=args.epochs, seed=args.seed)
    bar = None
    if not args.json:
        from tqdm import tqdm

        bar = tqdm(total=cfg.epochs, desc="train", unit="epoch")

    def progress(ep: int, tr: float, val: float) -> None:
        if bar:
            bar.update(1)
            bar.set_postfix(train=f"{tr:.4f}", val=f"{val:.4f}")

    command = f"pingpong train-learned --episodes {args.episodes} --seed {args.seed} --epochs {args.epochs}"
    model, report = train_learned(ds, cfg, hpx, progress, meta={"command": command, **source})
    if bar:
        bar.close()
    out = model.save(args.out)
    report.update(source)
    report["out"] = str(out)
    report["file_bytes"] = out.stat().st_size
    med = report["val_median_abs"]
    text = [
        f"trained on {report['n_train_flights']} flights ({report['n_train_samples']} truncation samples), "
        f"{report['n_val_flights']} held out; best epoch {report['best_epoch']}",
        f"held-out median |error|: bounce x/y {med['bounce_x']:.1f} / {med['bounce_y']:.1f} mm, "
        f"t {med['bounce_dt']:.1f} ms; hit y/z {med['hit_y']:.1f} / {med['hit_z']:.1f} mm, t {med['hit_dt']:.1f} ms",
        f"wrote {out} ({report['n_params']} parameters, {report['file_bytes']} bytes)",
    ]
    return report, "\n".join(text)


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    from predictor.compat import renamed_flag
    from predictor.methods.learned import LearnedConfig

    p = add("train-learned", _train_learned, "train the learned predictor (a neural network) on simulated flights")
    p.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_FLIGHTS,
        help=f"flights to collect, in [1, 100000], split as {', '.join(f'{s} {n}' for s, n in MIXTURE)} "
        f"(default {DEFAULT_FLIGHTS})",
    )
    renamed_flag(p, "--flights", "--episodes")
    p.add_argument(
        "--data",
        nargs="+",
        default=None,
        help="train on these dataset files (from `pingpong collect`, merged) instead of collecting",
    )
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument(
        "--epochs", type=int, default=LearnedConfig.epochs, help=f"training epochs (default {LearnedConfig.epochs})"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the flights, the split and the weights (default 0)")
    p.add_argument(
        "--hit-plane-x",
        type=float,
        default=None,
        help="hit plane x [m] the model predicts the crossing of (default 1.5; with --data the datasets' own)",
    )
