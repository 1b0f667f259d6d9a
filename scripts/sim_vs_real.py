"""Simulator vs the real MPI-IS launcher flights (shipped with the package).

For each recorded ball: take the frames of its first ``--fit`` seconds, fit the initial state by least squares
through the simulator's own flight model (position and velocity at the first frame, and the spin vector for the
topspin/backspin sets, or for all with --fit-spin-all), fly the fitted state in the ball world and compare with
the recording BEFORE the first bounce: the error at 100, 200 and 300 ms after the first frame is |sim - real| at
the recorded frame nearest each horizon (balls whose pre-bounce part is shorter are left out of that horizon).

    .venv/bin/python scripts/sim_vs_real.py [--fit 0.1 0.15 0.2 ...] [--fit-spin-all] [--aero-model LAW ...]
        [--fit-law] [--json]

With the default 0.2 s window the 100 and 200 ms horizons lie inside / at the end of the fitted frames (they
measure how well the flight model reproduces a real flight) and 300 ms is a 100 ms extrapolation; with
``--fit 0.1 0.15`` the 200 ms horizon is an extrapolation too. Fitted frames: the recorded frames with
t <= window, all before the first bounce; unweighted least squares on the 3-D positions (scipy
least_squares, finite-difference Jacobian), starting from a per-axis quadratic fit with zero spin. The
physical constants are the defaults (MPI-IS C_D 0.47, C_L 1.47, rho 1.18, spin decay 0.005); nothing else
is fitted. The per-law table gives the same errors per data set under each lift law (``--aero-model``, default
all of :data:`~pingpong_env.world.aero.AERO_MODELS`, each with its shipped constants; the other reports use the
first law named). ``--fit-law`` fits what the sources leave free in ``sp_valley`` (its drag's f0 and f1, its bound
on C_L) on one spin set and judges it on the other, both ways, and on both (:func:`law_folds`).

It also measures the recorded bounces and the model's bounces of the same balls in one way (normal COR and vx
ratio, see :func:`bounce_report`), and fits the table's rebound to the spin-free bounces (two folds, each judged
on the bounces it left out); and the spin the flight model needs on the first 60 % of each spinning ball's
pre-bounce frames against all of them (:func:`spin_along_flight`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pingpong_env.world.aero import AERO_MODELS  # noqa: E402
from pingpong_env.world.calibration import (  # noqa: E402
    HORIZONS,
    calibrate_table,
    compare,
    drag_vs_spin,
    fit_drag_law,
    fit_lift_max,
    fit_state,
    flight_errors,
    mean_errors,
    recorded_bounces,
    topspin_axis,
)
from pingpong_env.world.flight import FlightIntegrator, WorldConfig  # noqa: E402
from pingpong_env.world.realdata import SETS, RealBall, load_mpi  # noqa: E402


def evaluate(
    balls: list[RealBall], fit_s: float = 0.2, fit_spin_all: bool = False, config: WorldConfig = WorldConfig()
) -> dict:
    """Per-ball and mean errors at :data:`HORIZONS` (see the module docstring; :func:`flight_errors`)."""
    per = flight_errors(balls, config, fit_s, fit_spin_all)
    out: dict = {"fit_window_s": fit_s, "n_balls": len(per), "balls": per}
    for h in HORIZONS:
        key = f"err_{int(h * 1000)}ms"
        vals = [r[key] for r in per if key in r]
        out[f"mean_{key}"] = float(np.mean(vals)) if vals else float("nan")
        out[f"median_{key}"] = float(np.median(vals)) if vals else float("nan")
        out[f"n_{key}"] = len(vals)
        for lab in ("none", "topspin", "backspin"):
            v = [r[key] for r in per if key in r and r["spin"] == lab]
            out[f"mean_{key}_{lab}"] = float(np.mean(v)) if v else float("nan")
    return out


def law_config(model: str, base: WorldConfig = WorldConfig(), **aero) -> WorldConfig:
    """``base`` with the aerodynamic law ``model`` (and any other AeroParams fields given)."""
    return replace(base, aero=replace(base.aero, model=model, **aero))


def law_table(balls: list[RealBall], models: tuple[str, ...] = AERO_MODELS, fit_s: float = 0.2) -> dict:
    """Mean errors [m] at :data:`HORIZONS` per lift law (its shipped constants) and per data set, the launch state
    (spin for the spin sets) fitted on the first ``fit_s`` of each flight."""
    out = {}
    for m in models:
        rows = flight_errors(balls, law_config(m), fit_s)
        out[m] = {st: mean_errors([r for r in rows if r["set"] == st]) for st in SETS}
        out[m]["spin sets"] = mean_errors([r for r in rows if r["spin"] != "none"])
    return out


def law_folds(balls: list[RealBall], fit_s: float = 0.2) -> dict:
    """What the sources leave free in ``sp_valley``, fitted on the MPI-IS spin sets and judged on those left out.

    The drag: each ball's C_D fitted with its spin to all its pre-bounce frames (:func:`drag_vs_spin`, the constant
    law); (f0, f1) fitted to those of the no-spin balls and the training spin set(s) (:func:`fit_drag_law`). Then
    the bound L of C_L on the training spin set(s) (:func:`fit_lift_max`). Folds: topspin -> backspin, backspin ->
    topspin, and both (the shipped constants; no spin set left out). For each fold, every law's mean errors on the
    training and the left-out spin set and on the two no-spin sets (which every fold's drag fit saw)."""
    drag = drag_vs_spin(balls)
    summary = {
        st: {
            "n": len(rs),
            "median_c_d": float(np.median([r["c_d"] for r in rs])),
            "median_sp": float(np.median([r["sp"] for r in rs])),
            "median_speed": float(np.median([r["speed"] for r in rs])),
        }
        for st in SETS
        if (rs := [r for r in drag if r["set"] == st])
    }
    c_d = WorldConfig().aero.c_d
    folds = []
    spin_sets = ("mn5008_topspin", "mn5008_backspin")
    for train in (("mn5008_topspin",), ("mn5008_backspin",), spin_sets):
        f0, f1 = fit_drag_law([r for r in drag if r["spin"] == "none" or r["set"] in train], c_d)
        cfg = law_config("sp_valley", drag_f0=f0, drag_f1=f1)
        lift_max, grid = fit_lift_max([b for b in balls if b.set in train], cfg, fit_s=fit_s)
        cfg = law_config("sp_valley", drag_f0=f0, drag_f1=f1, lift_max=lift_max)
        groups = {
            "fitted": [b for b in balls if b.set in train],
            "left_out": [b for b in balls if b.set in spin_sets and b.set not in train],
            "mn5008_no_spin": [b for b in balls if b.set == "mn5008_no_spin"],
            "no_spin_robot_simple": [b for b in balls if b.set == "no_spin_robot_simple"],
        }
        errs = {}
        for law, lc in (("constant", law_config("constant")), ("mujoco", law_config("mujoco")), ("sp_valley", cfg)):
            errs[law] = {g: mean_errors(flight_errors(bs, lc, fit_s)) if bs else {} for g, bs in groups.items()}
        folds.append(
            {
                "train": list(train),
                "drag_f0": f0,
                "drag_f1": f1,
                "lift_max": lift_max,
                "lift_max_grid_err_300ms": grid,
                "errors": errs,
            }
        )
    return {"drag_vs_spin": summary, "folds": folds}


def spin_along_flight(balls: list[RealBall], frac: float = 0.6, config: WorldConfig = WorldConfig()) -> dict:
    """The spin the flight model needs on the first ``frac`` of a spinning ball's pre-bounce frames (what the
    predictor sees under the real-ball protocol) against the whole pre-bounce flight: the fitted topspin component
    (about the horizontal axis across the flight, + topspin) per topspin / backspin ball and the medians per set
    of each and of their ratio (first part / whole). With the model's constant lift coefficient and slow spin
    decay the two agree on a real ball only if its Magnus force keeps that law along the flight."""
    flight = FlightIntegrator(config)
    per = []
    for b in balls:
        if b.spin not in ("topspin", "backspin"):
            continue
        t, pos = b.pre_bounce()
        if len(t) < 20:
            continue
        n = max(10, int(round(frac * len(t))))
        side = topspin_axis(pos[min(5, len(t) - 1)] - pos[0])
        first = float(fit_state(t[:n], pos[:n], flight, True)[6:9] @ side)
        whole = float(fit_state(t, pos, flight, True)[6:9] @ side)
        per.append(
            {
                "name": b.name,
                "spin": b.spin,
                "topspin_first_rad_s": first,
                "topspin_whole_rad_s": whole,
                "ratio": first / whole if whole else float("nan"),
            }
        )
    out: dict = {"fraction": frac, "balls": per}
    for lab in ("topspin", "backspin"):
        rows = [r for r in per if r["spin"] == lab]
        out[lab] = {
            "n": len(rows),
            "median_first_rad_s": float(np.median([r["topspin_first_rad_s"] for r in rows])) if rows else float("nan"),
            "median_whole_rad_s": float(np.median([r["topspin_whole_rad_s"] for r in rows])) if rows else float("nan"),
            "median_ratio": float(np.median([r["ratio"] for r in rows])) if rows else float("nan"),
        }
    return out


def bounce_report(balls: list[RealBall], config: WorldConfig = WorldConfig()) -> dict:
    """The recorded bounces against the model (:mod:`pingpong_env.world.calibration`): the medians of the real
    and the model's normal COR and vx ratio per spin set, with ``config``'s table rebound; and the table rebound
    fitted to the spin-free bounces in two folds (every other ball), each fold's fit judged on the bounces it
    left out (the other fold's spin-free balls and all the spin sets)."""
    from dataclasses import asdict, replace

    bounces = recorded_bounces(balls, FlightIntegrator(config))
    out: dict = {"model": asdict(config.table_rebound), "with_model": compare(bounces, config), "folds": []}
    free = [rb for rb in bounces if rb.spin == "none"]
    for fold in (0, 1):
        train = free[fold::2]
        test = [rb for rb in bounces if not any(rb is t for t in train)]
        fitted, rep = calibrate_table(train, config)
        cfg = replace(config, table_rebound=fitted)
        out["folds"].append(
            {"fitted": asdict(fitted), **rep, "train": compare(train, cfg), "held_out": compare(test, cfg)}
        )
    fitted, rep = calibrate_table(free, config)
    out["fit_all_spin_free"] = {"fitted": asdict(fitted), **rep}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--fit",
        type=float,
        nargs="+",
        default=[0.2],
        help="fit window(s) from the first frame [s] (default 0.2); several give one row each",
    )
    ap.add_argument("--fit-spin-all", action="store_true", help="fit the spin for the no-spin sets too")
    ap.add_argument(
        "--aero-model",
        nargs="+",
        default=list(AERO_MODELS),
        help=f"the lift law(s) of the per-law table (default all: {', '.join(AERO_MODELS)}); the other reports "
        "use the first",
    )
    ap.add_argument(
        "--fit-law",
        action="store_true",
        help="fit sp_valley's free constants on the spin sets, each fold judged on the sets it left out (minutes)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not all(0.02 <= f <= 0.6 for f in args.fit):
        print("error: --fit must be in [0.02, 0.6] s", file=sys.stderr)
        return 2
    bad = [m for m in args.aero_model if m not in AERO_MODELS]
    if bad:
        print(f"error: --aero-model {', '.join(bad)}: accepted {', '.join(AERO_MODELS)}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    balls = load_mpi()
    config = law_config(args.aero_model[0])
    results = [evaluate(balls, f, args.fit_spin_all, config) for f in args.fit]
    laws = law_table(balls, tuple(args.aero_model), args.fit[0])
    folds = law_folds(balls, args.fit[0]) if args.fit_law else None
    bounce = bounce_report(balls, config)
    along = spin_along_flight(balls, config=config)
    elapsed = time.perf_counter() - t0
    if args.json:
        print(
            json.dumps(
                {
                    "fits": results,
                    "laws": laws,
                    "law_folds": folds,
                    "bounce": bounce,
                    "spin_along_flight": along,
                    "elapsed_s": elapsed,
                }
            )
        )
        return 0
    print(f"aerodynamic law of the reports below the per-law table: {args.aero_model[0]}")
    for res in results:
        print(
            f"{res['n_balls']} balls, initial state fitted on the frames of the first "
            f"{res['fit_window_s'] * 1000:.0f} ms"
            f" (pos, vel{', spin' if args.fit_spin_all else '; spin for the topspin/backspin sets'})"
        )
        for h in HORIZONS:
            k = f"err_{int(h * 1000)}ms"
            print(
                f"  {int(h * 1000)} ms: mean {res['mean_' + k] * 1000:6.2f} mm, "
                f"median {res['median_' + k] * 1000:6.2f} mm"
                f" (n={res['n_' + k]}; no spin {res['mean_' + k + '_none'] * 1000:.2f}, topspin "
                f"{res['mean_' + k + '_topspin'] * 1000:.2f}, backspin {res['mean_' + k + '_backspin'] * 1000:.2f})"
            )
    print(
        f"per law (shipped constants), mean error at 100 / 200 / 300 ms [mm], state fitted on the first "
        f"{args.fit[0] * 1000:.0f} ms:"
    )
    for law, per_set in laws.items():
        for st, e in per_set.items():
            print(f"  {law:9s} {st:21s} " + " / ".join(f"{e[k] * 1000:6.2f}" for k in e))
    if folds is not None:
        print("drag fitted with the spin per ball (median C_D, SP, speed):")
        for st, d in folds["drag_vs_spin"].items():
            print(
                f"  {st:21s} n={d['n']:2d}  C_D {d['median_c_d']:.3f}  SP {d['median_sp']:.3f}  "
                f"{d['median_speed']:.2f} m/s"
            )
        for f in folds["folds"]:
            print(
                f"fold fitted on {' + '.join(f['train'])}: drag_f0 {f['drag_f0']:.3f}, drag_f1 {f['drag_f1']:.3f}, "
                f"lift_max {f['lift_max']:.2f}; mean error at 100 / 200 / 300 ms [mm]:"
            )
            for law, groups in f["errors"].items():
                for g, e in groups.items():
                    if e:
                        print(f"  {law:9s} {g:21s} " + " / ".join(f"{e[k] * 1000:6.2f}" for k in e))
    tr = bounce["model"]
    print(
        f"bounces (normal COR / vx ratio, medians; model: e {tr['restitution']:.3f}, mu {tr['friction']:.3f}, "
        f"e_t {tr['tangential_restitution']:.3f}):"
    )
    for lab, c in bounce["with_model"].items():
        print(
            f"  {lab:9s} n={c['n']:2d}  real {c['real_cor']:.3f} / {c['real_vx_ratio']:.3f}   "
            f"model {c['model_cor']:.3f} / {c['model_vx_ratio']:.3f}"
        )
    for i, f in enumerate(bounce["folds"]):
        p = f["fitted"]
        print(
            f"  fold {i}: fitted on {f['n_bounces']} spin-free bounces: e {p['restitution']:.3f}, "
            f"mu {p['friction']:.3f}, "
            f"e_t {p['tangential_restitution']:.3f}; on the bounces left out:"
        )
        for lab, c in f["held_out"].items():
            print(
                f"    {lab:9s} n={c['n']:2d}  real {c['real_cor']:.3f} / {c['real_vx_ratio']:.3f}   "
                f"model {c['model_cor']:.3f} / {c['model_vx_ratio']:.3f}"
            )
    p = bounce["fit_all_spin_free"]["fitted"]
    print(
        f"  fitted on all {bounce['fit_all_spin_free']['n_bounces']} spin-free bounces: e {p['restitution']:.4f}, "
        f"mu {p['friction']:.4f}, e_t {p['tangential_restitution']:.4f}"
    )
    print(
        f"spin fitted on the first {along['fraction'] * 100:.0f} % of the pre-bounce frames / on all of them "
        "(topspin component, medians, rad/s):"
    )
    for lab in ("topspin", "backspin"):
        a = along[lab]
        print(
            f"  {lab:9s} n={a['n']:2d}  {a['median_first_rad_s']:7.1f} / {a['median_whole_rad_s']:7.1f}  "
            f"(ratio per ball, median {a['median_ratio']:.3f})"
        )
    print(f"({elapsed:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
