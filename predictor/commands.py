"""Subcommands contributed by ``predictor`` (predict, fit-predictor); see :mod:`agents.cli` for the protocol."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: The columns ``predict --csv`` reads, by these names in a header (any order) or as the first four columns.
CSV_COLUMNS: tuple[str, ...] = ("t", "x", "y", "z")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _header_name(cell: str) -> str:
    """A header cell as a column name: lower case, a trailing unit such as ``[s]`` or ``(m)`` dropped."""
    name = cell.strip().lower()
    for opening, closing in (("[", "]"), ("(", ")")):
        if name.endswith(closing) and opening in name:
            name = name[: name.rindex(opening)].strip()
    return name


def read_frames_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read the frames of a ball from a ``t,x,y,z`` csv -> t (n,), pos (n, 3) (see :func:`read_frames_csv_lines`)."""
    t, pos, _ = read_frames_csv_lines(path)
    return t, pos


def read_frames_csv_lines(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read the frames of a ball from a ``t,x,y,z`` csv -> t (n,), pos (n, 3), line number of each row (n,).

    One optional header line names the columns: ``t``, ``x``, ``y``, ``z`` in any order (case-insensitive, a
    unit suffix such as ``t [s]`` allowed), extra columns ignored; without a header the first four columns are
    t, x, y, z. ``#`` starts a comment; ``;`` separates like ``,``. A NaN or infinite position is kept: the
    predictor drops that frame (counted in ``n_dropped``). FileNotFoundError for a missing file; ValueError
    naming the file and line for: a header without one of the four columns, a row with too few columns, a
    cell that is not a number, a time that is not finite, timestamps that do not strictly increase, or no
    rows at all.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "csv not found", str(path))
    if not path.is_file():
        raise ValueError(f"{path}: not a csv file (a directory or a special file)")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text csv file (expected rows t,x,y,z)") from None
    cols: tuple[int, ...] = (0, 1, 2, 3)
    seen_line = False
    ts: list[float] = []
    rows: list[list[float]] = []
    lines: list[int] = []
    for ln, line in enumerate(text.splitlines(), 1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        cells = [c.strip() for c in s.replace(";", ",").split(",")]
        if not seen_line:
            seen_line = True
            if not any(_is_number(c) for c in cells):  # a header: the columns by name
                header = [_header_name(c) for c in cells]
                missing = [c for c in CSV_COLUMNS if c not in header]
                if missing:
                    raise ValueError(
                        f"{path}:{ln}: header {s!r} has no column {', '.join(map(repr, missing))}; "
                        f"needed columns t, x, y, z (any order, extra columns ignored), "
                        f"or no header and t, x, y, z as the first four columns"
                    )
                cols = tuple(header.index(c) for c in CSV_COLUMNS)
                continue
        if len(cells) <= max(cols):
            raise ValueError(
                f"{path}:{ln}: expected {max(cols) + 1} columns ({', '.join(CSV_COLUMNS)} at columns "
                f"{', '.join(str(c + 1) for c in cols)}), got {len(cells)}: {s!r}"
            )
        vals: list[float] = []
        for name, c in zip(CSV_COLUMNS, cols):
            try:
                vals.append(float(cells[c]))
            except ValueError:
                raise ValueError(
                    f"{path}:{ln}: column {name!r} is not a number: {cells[c]!r} "
                    f"(rows hold numbers t [s], x, y, z [m]; nan for a missed position)"
                ) from None
        t = vals[0]
        if not math.isfinite(t):
            raise ValueError(
                f"{path}:{ln}: time t={t} is not finite (a missed frame keeps its time and has nan x, y, z)"
            )
        if ts and not t > ts[-1]:
            raise ValueError(
                f"{path}:{ln}: timestamps must strictly increase: t={t!r} s after t={ts[-1]!r} s (line {lines[-1]})"
            )
        ts.append(t)
        rows.append(vals[1:])
        lines.append(ln)
    if not rows:
        raise ValueError(f"{path}: no t,x,y,z rows (the file is empty or holds only a header and comments)")
    return np.array(ts), np.array(rows, dtype=float).reshape(-1, 3), np.array(lines, dtype=int)


def _vec(v: Any) -> list[float]:
    return [float(x) for x in v]


def prediction_to_dict(pr, method: str) -> dict[str, Any]:
    """The `predict --json` contract."""
    return {
        "ready": pr.ready,
        "method": method,
        "bounce": None
        if pr.bounce is None
        else {
            "t": pr.bounce.t,
            "pos": _vec(pr.bounce.pos),
            "vel_in": _vec(pr.bounce.vel_in),
            "vel_out": _vec(pr.bounce.vel_out),
        },
        "hit": None if pr.hit is None else {"t": pr.hit.t, "pos": _vec(pr.hit.pos), "vel": _vec(pr.hit.vel)},
        "params": {k: float(v) for k, v in pr.params.items()},
        "reason": pr.reason,
        # rad/s, world frame; a NaN sd (a component the frames do not reveal) is null; None without a spin model
        "spin": None if pr.spin is None else _vec(pr.spin),
        "spin_sd": None if pr.spin_sd is None else [None if not math.isfinite(v) else float(v) for v in pr.spin_sd],
    }


def parse_settings(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as a dict: a VALUE that parses as JSON (a number, true/false, a list or an
    object) is that value, anything else the string itself. ValueError for an item without ``=``."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set takes KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


class _DeprecatedFilter(argparse.Action):
    """``--filter PRESET`` (hidden): ``--obs-mode paper --set filter=PRESET``, with a FutureWarning."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option=None):
        from .compat import warn_renamed

        warn_renamed("flag", str(option), "--obs-mode paper --set filter=PRESET", stacklevel=2)
        setattr(namespace, self.dest, values)


def _predict(args: argparse.Namespace):

    from . import METHODS, make_predictor

    if args.obs_mode not in METHODS:
        raise ValueError(f"--obs-mode must be one of {', '.join(METHODS)}, got {args.obs_mode!r}")
    settings = parse_settings(args.set)
    if args.filter is not None and args.filter != "default":  # the deprecated --filter: the paper's filter
        settings.setdefault("filter", args.filter)
        if args.obs_mode == "adaptive":
            args.obs_mode = "paper"
    if args.until is not None and not math.isfinite(args.until):
        raise ValueError(f"--until must be a finite time [s] (frames with t <= UNTIL are used), got {args.until}")
    t, pos, line_no = read_frames_csv_lines(args.csv)
    if args.until is not None and args.until < t[0]:
        t0, t1 = float(t[0]), float(t[-1])
        raise ValueError(
            f"--until {args.until} is before the first frame of {args.csv} (t={t0!r} s, line "
            f"{line_no[0]}): no frames to predict from; give a time in [{t0!r}, {t1!r}] s"
        )
    pred = make_predictor(args.obs_mode, hit_plane_x=args.hit_plane_x, model=args.model, **settings)
    use = t <= args.until if args.until is not None else np.ones(len(t), dtype=bool)
    n = int(use.sum())
    n_finite = int(np.all(np.isfinite(pos[use]), axis=1).sum())
    need = int(getattr(pred, "min_frames", 1))
    if n_finite < need:
        until = f" with t <= {args.until}" if args.until is not None else ""
        raise ValueError(
            f"too few frames in {args.csv}: {n_finite} with a finite position{until} "
            f"({n - n_finite} frames with a NaN/inf position dropped); the {args.obs_mode} predictor "
            f"needs at least {need}"
        )
    for tt, pp in zip(t[use], pos[use]):
        pred.update(float(tt), pp)
    pr = pred.predict()
    data = prediction_to_dict(pr, args.obs_mode)
    data["frames_used"] = n
    data["n_dropped"] = int(getattr(pred, "n_dropped", 0))
    data["n_outliers"] = int(getattr(pred, "n_outliers", 0))
    lines = [f"method {args.obs_mode}, {n} frames (dropped {data['n_dropped']}, outliers {data['n_outliers']})"]
    if not pr.ready:
        lines.append(pr.reason)
    else:
        b, h = pr.bounce, pr.hit
        lines.append(
            "bounce: none"
            if b is None
            else f"bounce: t={b.t:.4f} s pos=({b.pos[0]:.4f}, {b.pos[1]:.4f}, {b.pos[2]:.4f}) m "
            f"v_in=({b.vel_in[0]:.3f}, {b.vel_in[1]:.3f}, {b.vel_in[2]:.3f}) v_out=({b.vel_out[0]:.3f}, "
            f"{b.vel_out[1]:.3f}, {b.vel_out[2]:.3f}) m/s"
        )
        lines.append(
            "hit: none"
            if h is None
            else f"hit:    t={h.t:.4f} s pos=({h.pos[0]:.4f}, {h.pos[1]:.4f}, {h.pos[2]:.4f}) m "
            f"vel=({h.vel[0]:.3f}, {h.vel[1]:.3f}, {h.vel[2]:.3f}) m/s"
        )
        if pr.reason:
            lines.append(pr.reason)
    return data, "\n".join(lines)


def trajectories_from_dataset(ds) -> list[tuple[np.ndarray, np.ndarray]]:
    """(t, pos) camera recordings of a :class:`pingpong_env.world.dataset.Dataset`-like object (duck-typed)."""
    return [(ds[i].frame_t, ds[i].frame_pos) for i in range(len(ds))]


def _table_events(ds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The dataset's first table bounce of each trajectory: velocity and spin before, velocity after (N, 3)."""
    from .data import EVENT_KINDS

    a = ds.arrays
    table = EVENT_KINDS.index("table")
    rows = []
    for i in range(len(ds)):
        e0, e1 = a["event_off"][i], a["event_off"][i + 1]
        k = np.nonzero(a["event_kind"][e0:e1] == table)[0]
        if len(k):
            j = e0 + k[0]
            rows.append((a["event_vel_in"][j], a["event_spin_in"][j], a["event_vel_out"][j]))
    arr = np.array(rows, dtype=float).reshape(-1, 3, 3)
    return arr[:, 0], arr[:, 1], arr[:, 2]


def _fit(args: argparse.Namespace):

    from . import DEFAULT_HIT_PLANE_X, VIRTUAL_PLANE_X
    from .data import load_dataset, merge_datasets
    from .spin import K_MAGNUS, fit_table_rebound
    from .train import TrainConfig, fit_identified, fit_model, identify_dataset_true

    if args.epochs < 1:
        raise ValueError(f"--epochs must be >= 1, got {args.epochs}")
    if args.targets not in ("smoother", "true"):
        raise ValueError(f"--targets must be 'smoother' or 'true', got {args.targets!r}")
    data = args.data if isinstance(args.data, list) else [args.data]
    ds = merge_datasets([load_dataset(p) for p in data])
    vpx = ds.meta.get("virtual_plane_x", VIRTUAL_PLANE_X)
    hpx = ds.meta.get("hit_plane_x", DEFAULT_HIT_PLANE_X)
    cfg = TrainConfig(max_epochs=args.epochs, seed=args.seed)
    # the model file travels: record the data files' names, not paths of this machine
    meta = {"data": [Path(p).name for p in data], "data_meta": ds.meta, "targets": args.targets}
    spinning = "true_spin" in ds.arrays and bool(np.any(ds.arrays["true_spin"] != 0.0))
    if args.targets == "true":
        # the spin-aware predictor adds the Magnus force of the spin it estimates: with the true spin known, it is
        # taken out of the identified flight parameters
        ids = identify_dataset_true(ds, progress=not args.json, k_magnus=K_MAGNUS if spinning else None)
        base = None
        free = np.flatnonzero(np.linalg.norm(ds.arrays["serve_spin"], axis=1) == 0.0)
        if spinning and len(free) >= 20:
            # the fixed parameters and [14]'s constants: the spin-free serves with their effective flight
            base = identify_dataset_true(ds.subset(free), progress=not args.json, k_magnus=None)
        model, report = fit_identified(
            ids,
            vpx,
            cfg,
            progress=not args.json,
            meta=meta,
            inlier_columns=[0, 1, 2, 3, 4, 5, 7] if spinning else None,
            baseline=base,
        )
    else:
        model, report = fit_model(trajectories_from_dataset(ds), vpx, hpx, cfg, progress=not args.json, meta=meta)
    # the table as the spin-aware rebound sees it: mu and e_t fitted to the dataset's bounces with their spin
    vin, win, vout = _table_events(ds)
    mu, e_t, rms = fit_table_rebound(vin, win, vout, model.fixed.eta_z)
    model.meta["spin"] = {
        "k_magnus": K_MAGNUS,
        "friction": mu,
        "tangential_restitution": e_t,
        "magnus_free_targets": bool(args.targets == "true" and spinning),
        "rebound_rms_mps": rms,
    }
    report["spin"] = model.meta["spin"]
    model.save(args.out)
    report["out"] = str(args.out)
    fp = report["fixed_params"]
    text = [
        f"identified {report['n_identified']}/{report['n_trajectories']} trajectories, used {report['n_used']}",
        "fixed (median) params: " + ", ".join(f"{k}={v:.4f}" for k, v in fp.items()),
        f"identification residual before bounce: median {report['resid_before_mm']['median']:.2f} mm, "
        f"after: {report['resid_after_mm']['median']:.2f} mm",
    ]
    for name, s in report["maps"].items():
        text.append(
            f"map {name}: val rmse {np.round(s['val_rmse'], 4).tolist()} (target std "
            f"{np.round(s['target_std'], 4).tolist()}), best epoch {s['best_epoch']}"
        )
    text.append(f"wrote {args.out}")
    return report, "\n".join(text)


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add this layer's subcommands."""
    from . import DEFAULT_HIT_PLANE_X, METHODS
    from .compat import renamed_flag

    p = add("predict", _predict, "predict the bounce and hit-plane state of a ball from a t,x,y,z csv (world frame)")
    p.add_argument(
        "--csv",
        required=True,
        help="input: rows t,x,y,z [s, m], t increasing, optional header, nan x,y,z = a missed frame",
    )
    p.add_argument(
        "--until",
        type=float,
        default=None,
        help="use only frames with t <= UNTIL [s] (finite, not before the first frame)",
    )
    p.add_argument(
        "--model",
        default=None,
        help="model file (default: the packaged model; for --obs-mode learned one from `pingpong train-learned`)",
    )
    p.add_argument("--obs-mode", default="adaptive", help=f"predictor method: {', '.join(METHODS)} (default adaptive)")
    renamed_flag(p, "--method", "--obs-mode")
    p.add_argument(
        "--hit-plane-x",
        type=float,
        default=DEFAULT_HIT_PLANE_X,
        help=f"hit plane x [m], in (0, 4] (default {DEFAULT_HIT_PLANE_X})",
    )
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="a predictor setting of the method (repeatable), e.g. filter=spin for --obs-mode paper",
    )
    p.add_argument(
        "--filter", default=None, choices=["default", "spin"], action=_DeprecatedFilter, help=argparse.SUPPRESS
    )
    f = add("fit-predictor", _fit, "identify a recorded dataset (section 4) and train the predictor's neural maps")
    f.add_argument(
        "--data", required=True, nargs="+", help="dataset file(s) from `pingpong collect` (several are merged)"
    )
    f.add_argument("--out", required=True, help="model file to write (.npz)")
    f.add_argument("--epochs", type=int, default=1500, help="max training epochs per map, >= 1 (default 1500)")
    f.add_argument("--seed", type=int, default=0, help="seed of the split and the initial weights (default 0)")
    f.add_argument(
        "--targets",
        default="smoother",
        help="smoother (the paper's Kalman smoother on the frames; default) or true (a simulated dataset's states)",
    )
