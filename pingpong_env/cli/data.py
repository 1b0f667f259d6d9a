"""``pingpong collect`` (record serves from the world) and ``pingpong eval-predictor`` (the paper's Tables 2 and 4,
Figs 5-7; the spin presets at the virtual plane with the spin estimate; the real-ball protocol on the MPI balls
or on the user's own csv recordings)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from predictor.compat import renamed_flag
from predictor.interface import DEFAULT_HIT_PLANE_X

METHODS = ("poly", "fixed", "adaptive", "learned")  # the methods of Tables 2 and 4 (learned: a neural network)
EVAL_N = 200  # serves per simulated set when no --data is given
EVAL_SEED = 12345


def _collect(args: argparse.Namespace):

    from pingpong_env.world.dataset import collect, save_dataset
    from pingpong_env.world.serves import PRESETS

    if args.serve not in PRESETS:
        raise ValueError(f"--serve must be one of {list(PRESETS)}, got {args.serve!r}")
    if not 1 <= args.episodes <= 100_000:
        raise ValueError(f"--episodes must be in [1, 100000], got {args.episodes}")
    from pingpong_env.progress import progress  # on stderr: --json keeps stdout one JSON object

    with progress(total=args.episodes, desc="collect", unit="serves") as bar:
        ds = collect(args.episodes, args.serve, args.seed, progress=lambda i: bar.update(1))
    save_dataset(ds, args.out)
    a = ds.arrays
    data = {
        "out": str(args.out),
        "n": len(ds),
        "serve": args.serve,
        "seed": args.seed,
        "frames": int(len(a["frame_t"])),
        "with_bounce": int(np.isfinite(a["r_t"]).sum()),
        "with_hit": int(np.isfinite(a["h_t"]).sum()),
        "acceptance_rate": ds.meta["acceptance_rate"],
    }
    return data, (
        f"wrote {args.out}: {data['n']} serves ({args.serve}, seed {args.seed}), "
        f"{data['frames']} camera frames, {data['with_hit']} reach the hit plane"
    )


def _similar_subset(ds, frac: float = 0.3) -> np.ndarray:
    """Indices of the serves closest to the median serve (normalised launch position and velocity): Table 2's
    'similar initial positions and velocities'."""
    X = np.hstack([ds.arrays["serve_pos"], ds.arrays["serve_vel"]])
    Z = (X - np.median(X, 0)) / (X.std(0) + 1e-9)
    d = np.linalg.norm(Z, axis=1)
    return np.argsort(d)[: max(10, int(frac * len(d)))]


def _method_factory(method: str, model, hit_plane_x: float, learned: Any = None):
    """A predictor factory; ``model`` is the model of the methods on the paper's model, ``learned`` the learned
    predictor's (a file or a LearnedModel; None: the packaged one)."""
    from predictor import make_predictor

    if method == "learned":
        return lambda: make_predictor("learned", hit_plane_x=hit_plane_x, model=learned)
    return lambda: make_predictor(method, hit_plane_x=hit_plane_x, model=model)


def evaluate_sets(model, table2_ds, table4_ds, plots: Path | None = None, learned: Any = None) -> dict[str, Any]:
    """Table 2 (similar serves, parameters fixed and optimised to that set for both fixed methods) and Table 4
    (varied serves, [14] vs fixed vs adaptive, and the learned predictor), predictions at the virtual plane. Table
    4 also records the hit errors (``hit``) in its JSON."""
    from predictor.commands import trajectories_from_dataset
    from predictor.evaluate import errors_at, stats
    from predictor.flight import ModelParams
    from predictor.model import PredictorModel
    from predictor.train import fit_poly_constants, identify_all, inliers

    hpx = float(table4_ds.meta.get("hit_plane_x", DEFAULT_HIT_PLANE_X))
    out: dict[str, Any] = {"table2": {}, "table4": {}}
    raw: dict[str, Any] = {"table2": {}, "table4": {}}
    # Table 2: fixed parameters optimised to this trajectory set (identified on it), for both [14] and ours
    idx = _similar_subset(table2_ds)
    sub = table2_ds.subset(idx)
    ids = [r for r in identify_all(trajectories_from_dataset(sub), model.virtual_plane_x, hpx) if r.ok]
    P = np.array([r.params for r in ids])
    ids = [r for r, k in zip(ids, inliers(P)) if k]
    tuned = PredictorModel(
        ModelParams.from_array(np.median([r.params for r in ids], 0)),
        model.maps,
        fit_poly_constants(ids),
        model.virtual_plane_x,
        {"spin": model.meta["spin"]} if model.has_spin_model else {},
        model.param_lo,
        model.param_hi,
    )
    for name, ds, mdl in (("table2", sub, tuned), ("table4", table4_ds, model)):
        frames = trajectories_from_dataset(ds)
        a = ds.arrays
        for m in METHODS:
            e = errors_at(_method_factory(m, mdl, hpx, learned=learned), frames, a["v_t"], a["r_pos"], a["h_pos"])
            raw[name][m] = e
            out[name][m] = {"bounce": stats(e["bounce"]), "hit": stats(e["hit"])}
    out["table2_info"] = {
        "n_serves": int(len(idx)),
        "fixed_params": tuned.fixed.as_dict(),
        "poly_params": tuned.poly.tolist(),
    }
    out["table4_info"] = {"n_serves": len(table4_ds)}
    if plots is not None:
        _plots(plots, raw, table4_ds, model, hpx)
    return out


REAL_METHODS = ("adaptive", "fixed", "poly", "physics", "learned", "naive")  # naive: the flight model fitted, no filter
SPIN_PRESETS = ("topspin", "backspin", "sidespin", "mixed")
SPIN_METHODS = ("adaptive", "fixed", "poly", "physics", "learned")
SPIN_SEED = 4242
AFTER_BOUNCE_S = 0.03  # the re-prediction of the hit sees the frames up to this long after the bounce [s]


def real_balls_csv(folder: Path) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[str]]:
    """The balls of a folder of ``t,x,y,z`` world-frame csv files (one ball per file, read by
    :func:`predictor.commands.read_frames_csv`; missed frames, NaN positions, are left out) and their file names.
    ValueError for a folder without csv files, naming the folder."""
    from predictor.commands import read_frames_csv

    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"--real-csv must be a folder of t,x,y,z csv files (one ball per file), got {folder}")
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise ValueError(f"--real-csv {folder}: no .csv files (one ball per file, rows t,x,y,z in the world frame)")
    balls = []
    for f in files:
        t, pos = read_frames_csv(f)
        ok = np.all(np.isfinite(pos), axis=1)
        balls.append((t[ok], pos[ok]))
    return balls, [f.name for f in files]


def world_fit_method(
    hit_plane_x: float = DEFAULT_HIT_PLANE_X, drag: bool = False, along: bool = False, config: Any = None
):
    """The world's own model fitted to a ball's seen frames as a :class:`predictor.evaluate.BatchFit`
    (:func:`pingpong_env.world.calibration.predict_by_fit`; ``drag``: the ball's drag coefficient fitted too, for
    real balls; ``along``: the spin about the horizontal direction of flight too, for serves that carry it;
    ``config``: a :class:`pingpong_env.world.flight.WorldConfig` in place of the world's, e.g. other aerodynamics);
    no prediction from fewer than 6 frames."""
    from pingpong_env.world.calibration import predict_by_fit
    from pingpong_env.world.flight import FlightIntegrator
    from predictor.evaluate import BatchFit

    flight = FlightIntegrator() if config is None else FlightIntegrator(config)

    def predict(t: np.ndarray, pos: np.ndarray):
        return predict_by_fit(t, pos, flight, hit_plane_x, drag=drag, along=along) if len(t) >= 6 else (None, None)

    return BatchFit(predict)


def evaluate_real(
    model,
    hit_plane_x: float = DEFAULT_HIT_PLANE_X,
    csv_dir: Path | None = None,
    learned: Any = None,
    world_fit: bool = False,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Bounce errors on recorded balls under the real-ball protocol (:func:`predictor.evaluate.real_protocol`:
    the predictor sees the first 60 % of the frames before the lowest frame; the true bounce is where a quadratic
    fit of the 6 frames before it reaches contact height), every method with its default settings. Without
    ``csv_dir``: the shared MPI launcher balls, per spin set (none, topspin, backspin); with it: the user's csv
    files, one set. ``world_fit``: also the world's force laws fitted to the seen frames with the ball's drag
    (:func:`world_fit_method`, key ``"world_fit"``). Returns ({METHOD: {"all": stats, SET: stats}}, info)."""
    from predictor.evaluate import real_protocol, real_table

    if csv_dir is None:
        from pingpong_env.world.realdata import load_mpi

        mpi = load_mpi()
        balls = [(b.t, b.pos) for b in mpi]
        labels = [b.spin for b in mpi]
        source = "shared MPI launcher balls (pingpong_env/world/realdata.py)"
    else:
        balls, names = real_balls_csv(csv_dir)
        labels = ["csv"] * len(balls)
        source = str(csv_dir)
    makers = {
        m: (None if m == "naive" else _method_factory(m, model, hit_plane_x, learned=learned)) for m in REAL_METHODS
    }
    if world_fit:
        makers["world_fit"] = world_fit_method(hit_plane_x, drag=True)
    out = real_table(makers, balls, labels)
    clear = [real_protocol(t, p) is not None for t, p in balls]
    info: dict[str, Any] = {}
    if csv_dir is not None:
        info["files_without_clear_bounce"] = [n for n, c in zip(names, clear) if not c]
    return out, {
        **info,
        "source": source,
        "n_balls": int(sum(clear)),
        "n_total": len(balls),
        "sets": {s: labels.count(s) for s in sorted(set(labels))},
        "protocol": "first 60 % of the frames before the lowest frame seen; true bounce: quadratic fits of "
        "the 6 frames before it at z = 0.02 m; median 2-D error, mean |ex|, |ey|",
    }


def evaluate_spin_presets(
    model,
    presets: tuple[str, ...],
    n: int,
    seed: int,
    hit_plane_x: float = DEFAULT_HIT_PLANE_X,
    learned: Any = None,
    world_fit: bool = False,
) -> dict[str, Any]:
    """Per spin preset (``n`` serves, ``seed``), the prediction at the virtual plane: bounce x/y and hit y/z errors
    of every method (:func:`predictor.evaluate.stats`: mean |error|, sd, failures), and for ``adaptive`` also the
    spin estimate against the truth (:func:`predictor.evaluate.spin_errors`, the part across the flight), the hit
    error once the one spin component that the flight before the bounce reveals least (about the direction of
    flight: the spin filter's least-revealed axis) is given by an oracle, and the hit re-predicted from the frames up
    to 30 ms after the bounce.
    ``world_fit``: also the world's own model fitted to the same frames (:func:`world_fit_method`, key
    ``"world_fit"``), the reference of what the frames up to the virtual plane allow (about 1 s per serve). On a
    preset whose spin lies across the flight that fit is told so (the spin about the horizontal direction of flight
    held at 0); ``"world_fit_axis_free"`` is the same fit not told (all three spin components free, as a predictor
    that also serves ``mixed`` balls must leave them)."""
    from pingpong_env.world.dataset import collect
    from pingpong_env.world.serves import PRESET_TABLE
    from predictor.commands import trajectories_from_dataset
    from predictor.evaluate import errors_at, feed_and_predict, spin_errors, spin_stats, stats

    out: dict[str, Any] = {}
    for preset in presets:
        ds = collect(n, preset, seed)
        a = ds.arrays
        frames = trajectories_from_dataset(ds)
        res: dict[str, Any] = {"n_serves": len(ds), "seed": seed}
        # a serve whose true ball never bounces on the table or never reaches the hit plane has nothing to predict
        # there: the failures count the serves that have a truth and no prediction
        has_b = np.all(np.isfinite(a["r_pos"]), axis=1)
        has_h = np.all(np.isfinite(a["h_pos"]), axis=1)
        res["n_with_bounce"], res["n_with_hit"] = int(has_b.sum()), int(has_h.sum())
        for m in SPIN_METHODS:
            e = errors_at(
                _method_factory(m, model, hit_plane_x, learned=learned), frames, a["v_t"], a["r_pos"], a["h_pos"]
            )
            res[m] = {"bounce": stats(e["bounce"][has_b]), "hit": stats(e["hit"][has_h])}
        recs = [ds[i] for i in range(len(ds))]
        tv = a["v_t"]
        w_true = np.array([[np.interp(t, r.true_t, r.true_spin[:, k]) for k in range(3)] for r, t in zip(recs, tv)])
        v_true = np.array([[np.interp(t, r.true_t, r.true_vel[:, k]) for k in range(3)] for r, t in zip(recs, tv)])
        make = _method_factory("adaptive", model, hit_plane_x)
        res["adaptive"]["spin"] = spin_stats(spin_errors(make(), frames, tv, w_true, v_true))
        pred = make()
        eh = np.full((len(ds), 2), np.nan)
        for i, ((t, p), tu) in enumerate(zip(frames, tv)):
            if not hasattr(pred, "observe_spin"):  # a model without the spin model
                break
            if not (np.isfinite(tu) and np.all(np.isfinite(a["h_pos"][i]))):
                continue
            feed_and_predict(pred, t, p, tu)
            u = pred.filter.least_revealed_spin_axis()
            pred.observe_spin(u, float(w_true[i] @ u))
            pr = pred.predict()
            if pr.hit is not None:
                eh[i] = pr.hit.pos[1:3] - a["h_pos"][i][1:3]
        res["adaptive"]["hit_oracle_along"] = stats(eh[has_h])

        def hit_after_bounce(method) -> dict:
            """The hit's errors re-predicted from the frames up to AFTER_BOUNCE_S after the true bounce."""
            e = errors_at(method, frames, a["r_t"] + AFTER_BOUNCE_S, a["r_pos"], a["h_pos"])
            return stats(e["hit"][has_h & has_b])

        res["adaptive"]["hit_after_bounce"] = hit_after_bounce(make)
        if world_fit:  # the preset's exact model: the corkscrew spin fitted too where its serves carry it
            spec = PRESET_TABLE.get(preset)  # None for the real-play presets: spin about any axis
            along = spec is None or (spec.spin_kind == "random" and spec.spin[1] > 0.0)
            wf = world_fit_method(hit_plane_x, along=along)
            e = errors_at(wf, frames, tv, a["r_pos"], a["h_pos"])
            # the hit after the bounce too: the fit runs through the world's table contact
            res["world_fit"] = {
                "bounce": stats(e["bounce"][has_b]),
                "hit": stats(e["hit"][has_h]),
                "hit_after_bounce": hit_after_bounce(wf),
                "spin_along_fitted": along,
            }
            if not along:  # told that the spin lies across the flight; the same fit not told, as a filter is not
                e = errors_at(world_fit_method(hit_plane_x, along=True), frames, tv, a["r_pos"], a["h_pos"])
                res["world_fit_axis_free"] = {"bounce": stats(e["bounce"][has_b]), "hit": stats(e["hit"][has_h])}
        out[preset] = res
    return out


def _plots(folder: Path, raw: dict, ds, model, hpx: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from predictor.commands import trajectories_from_dataset
    from predictor.evaluate import successive

    folder.mkdir(parents=True, exist_ok=True)
    for fig_name, table, kinds in (
        ("fig5_table2_errors.png", "table2", ("bounce", "hit")),
        ("fig7_table4_bounce_errors.png", "table4", ("bounce",)),
    ):
        axes_lbl = {"bounce": ("x", "y"), "hit": ("y", "z")}
        fig, axs = plt.subplots(len(kinds), 2, figsize=(11, 3.2 * len(kinds)), squeeze=False)
        for r, kind in enumerate(kinds):
            for c in range(2):
                ax = axs[r][c]
                for m in METHODS:
                    e = np.abs(raw[table][m][kind][:, c]) * 1000
                    ax.plot(np.arange(len(e)), e, ".-", lw=0.6, ms=3, label=m)
                ax.set_title(f"{table}: {kind} error, {axes_lbl[kind][c]}")
                ax.set_xlabel("trial")
                ax.set_ylabel("|error| [mm]")
                ax.legend()
        fig.tight_layout()
        fig.savefig(folder / fig_name, dpi=110)
        plt.close(fig)
    # Fig. 6: predicted bounce point after each frame, for one serve
    t, p = trajectories_from_dataset(ds)[0]
    tr = ds.arrays["r_t"][0]
    fig, axs = plt.subplots(1, 2, figsize=(11, 3.5))
    for m in ("fixed", "adaptive"):
        seq = successive(_method_factory(m, model, hpx), t, p, tr)
        tt = [s["t"] for s in seq if s["bounce"]]
        bx = [s["bounce"][0] for s in seq if s["bounce"]]
        by = [s["bounce"][1] for s in seq if s["bounce"]]
        axs[0].plot(tt, bx, ".-", label=m)
        axs[1].plot(tt, by, ".-", label=m)
    for k, ax in enumerate(axs):
        ax.axhline(ds.arrays["r_pos"][0][k], color="k", lw=0.8, label="true")
        ax.axvline(ds.arrays["v_t"][0], color="gray", ls=":", label="virtual plane")
        ax.set_xlabel("frame time [s]")
        ax.set_ylabel(f"predicted bounce {'xy'[k]} [m]")
        ax.legend()
    fig.suptitle("Fig. 6 analog: prediction over successive frames")
    fig.tight_layout()
    fig.savefig(folder / "fig6_successive.png", dpi=110)
    plt.close(fig)


def _spin_presets(text: str) -> tuple[str, ...]:
    from pingpong_env.world.serves import PRESETS

    names = tuple(x.strip() for x in text.split(",") if x.strip() and x.strip() != "none")
    bad = [x for x in names if x not in PRESETS]
    if bad:
        raise ValueError(
            f"--spin-presets: unknown preset(s) {bad}; accepted: {', '.join(PRESETS)} (comma-separated, or none)"
        )
    return names


def _eval(args: argparse.Namespace):

    from pingpong_env.world.dataset import collect, load_dataset
    from predictor.methods.learned import load_learned
    from predictor.model import load_model

    if not 1 <= args.episodes <= 100_000 or not 1 <= args.spin_episodes <= 100_000:
        raise ValueError(
            f"--episodes and --spin-episodes must be in [1, 100000], got {args.episodes}, {args.spin_episodes}"
        )
    presets = _spin_presets(args.spin_presets)
    model = load_model(args.model)
    learned = load_learned(args.learned_model)
    if args.data:
        t4 = load_dataset(args.data)
        t2 = t4
    else:
        t4 = collect(args.episodes, "paper", EVAL_SEED)
        t2 = t4
    hpx = float(t4.meta.get("hit_plane_x", DEFAULT_HIT_PLANE_X))
    out = evaluate_sets(model, t2, t4, Path(args.out) if args.out else None, learned)
    out["spin_presets"] = evaluate_spin_presets(
        model, presets, args.spin_episodes, args.spin_seed, hpx, learned, world_fit=args.world_fit
    )
    out["real"], out["real_info"] = evaluate_real(
        model, hpx, Path(args.real_csv) if args.real_csv else None, learned, world_fit=args.world_fit
    )
    lines = []
    for tab in ("table2", "table4"):
        lines.append(
            f"{tab} ({out[tab + '_info']['n_serves']} serves)        bounce x/y mean (sd) [mm]"
            "        hit y/z mean (sd) [mm]"
        )
        for m in METHODS:
            b = out[tab][m]["bounce"]
            s = f"  {m:9s} {b['mean_mm'][0]:7.2f} {b['mean_mm'][1]:7.2f}  ({b['var_mm'][0]:.2f}, {b['var_mm'][1]:.2f})"
            h = out[tab][m]["hit"]
            s += f"   {h['mean_mm'][0]:7.2f} {h['mean_mm'][1]:7.2f}  ({h['var_mm'][0]:.2f}, {h['var_mm'][1]:.2f})"
            lines.append(s)
    for preset, res in out["spin_presets"].items():
        lines.append(
            f"{preset} ({res['n_serves']} serves, seed {res['seed']}; {res['n_with_bounce']} bounce, "
            f"{res['n_with_hit']} reach the hit plane) at the virtual plane: bounce x/y, hit y/z mean [mm] "
            "(failed)"
        )
        for m in SPIN_METHODS + tuple(k for k in ("world_fit", "world_fit_axis_free") if k in res):
            b, h = res[m]["bounce"], res[m]["hit"]
            lines.append(
                f"  {m:9s} {b['mean_mm'][0]:7.1f} {b['mean_mm'][1]:7.1f} ({b['n_failed']})   "
                f"{h['mean_mm'][0]:7.1f} {h['mean_mm'][1]:7.1f} ({h['n_failed']})"
            )
        ad = res["adaptive"]
        sp, ho, ha = ad["spin"], ad["hit_oracle_along"], ad["hit_after_bounce"]
        lines.append(
            f"  adaptive hit with the spin along the flight known: {ho['mean_mm'][0]:.1f} {ho['mean_mm'][1]:.1f}; "
            f"re-predicted 30 ms after the bounce: {ha['mean_mm'][0]:.1f} {ha['mean_mm'][1]:.1f} mm"
        )
        if "world_fit" in res:
            wa = res["world_fit"]["hit_after_bounce"]
            lines.append(
                f"  world_fit hit re-predicted 30 ms after the bounce: {wa['mean_mm'][0]:.1f} "
                f"{wa['mean_mm'][1]:.1f} mm ({wa['n_failed']} failed)"
                + ("; the spin along the flight fitted too" if res["world_fit"]["spin_along_fitted"] else "")
            )
        lines.append(
            f"  adaptive spin across the flight: median error {sp['median_err_rad_s']:.1f} rad/s of "
            f"{sp['median_spin_rad_s']:.1f} (relative {sp['median_rel_err']:.2f}; within max(20 %, "
            f"30 rad/s): {sp['within']:.2f})"
        )
    ri = out["real_info"]
    lines.append(
        f"real balls, {ri['source']} ({ri['n_balls']} of {ri['n_total']} with a clear bounce): "
        "median 2-D, mean |ex| |ey| [mm] (failed)"
    )
    sets = [s for s in out["real"]["adaptive"] if s != "all"]
    for m in REAL_METHODS + (("world_fit",) if "world_fit" in out["real"] else ()):
        r = out["real"][m]
        cells = [f"{k} {r[k]['median_2d_mm']:6.1f}" for k in ["all"] + sets]
        a = r["all"]
        lines.append(
            f"  {m:9s} " + "  ".join(cells) + f"   |ex| {a['mean_abs_mm'][0]:.1f} |ey| {a['mean_abs_mm'][1]:.1f}"
            f" ({a['failed']})"
        )
    return out, "\n".join(lines)


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    p = add("collect", _collect, "record simulated serves (true states, camera frames, events) into a dataset file")
    p.add_argument("--episodes", type=int, default=1107, help="serves to record, in [1, 100000] (default 1107)")
    renamed_flag(p, "--n", "--episodes")
    p.add_argument(
        "--serve", default="mixed", help="serve preset: paper, paper_spin, topspin, backspin, sidespin, mixed, rally"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of serves and camera noise (default 0)")
    p.add_argument("--out", required=True, help="dataset file to write (.npz)")
    e = add("eval-predictor", _eval, "errors of every predictor method on simulated and real balls (Tables 2, 4)")
    e.add_argument("--data", default=None, help="dataset file (default: collect paper serves with a fixed seed)")
    e.add_argument(
        "--episodes", type=int, default=EVAL_N, help=f"paper serves to collect without --data (default {EVAL_N})"
    )
    renamed_flag(e, "--n", "--episodes")
    e.add_argument("--model", default=None, help="predictor model (default: the packaged model)")
    e.add_argument(
        "--learned-model",
        default=None,
        help="the learned predictor's model (default: the packaged predictor/models/learned.npz)",
    )
    e.add_argument("--out", default=None, help="folder for the figures (Figs 5, 6, 7 analogs; default: none)")
    renamed_flag(e, "--plots", "--out")
    e.add_argument(
        "--spin-presets",
        default=",".join(SPIN_PRESETS),
        help=f"spin serve presets to evaluate, comma-separated or none (default {','.join(SPIN_PRESETS)})",
    )
    e.add_argument("--spin-episodes", type=int, default=EVAL_N, help=f"serves per spin preset (default {EVAL_N})")
    renamed_flag(e, "--spin-n", "--spin-episodes")
    e.add_argument(
        "--spin-seed", type=int, default=SPIN_SEED, help=f"seed of the spin presets' serves (default {SPIN_SEED})"
    )
    e.add_argument(
        "--world-fit",
        action="store_true",
        help="also fit the world's flight model to each ball's frames (rows world_fit*, about 1 s per ball)",
    )
    e.add_argument(
        "--real-csv",
        default=None,
        help="folder of t,x,y,z world-frame csv files, one per ball, instead of the shared MPI balls",
    )
