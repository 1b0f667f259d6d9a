"""How fast the MPI-IS launcher balls' Magnus lift falls off, measured as a spin decay through the world's own model.

For each spin decay c [1/s] of ``--decays`` (the world's dw/dt = -c w; its default is MPI-IS's 0.005): the world's
flight model with that decay, fitted per ball to the frames the real-ball protocol lets it see (the first 60 % of
the frames before the bounce; launch state, spin across the flight and the ball's drag coefficient, as
``pingpong eval-predictor``'s ``world_fit``), predicts the bounce. Per spin set (none, topspin, backspin): the
median 2-D bounce error and the mean signed error along x (> 0: predicted long).

With the constant-C_L Magnus law and the default decay the spinning balls' errors have opposite signs (topspin
short, backspin long): over the unseen part of the flight their lift falls off faster than that law's. Leave one
spin set out: the grid's decay whose mean x error on the other spinning set is nearest 0, and the left-out set's
figures there against the default's.

    .venv/bin/python scripts/mpi_spin_decay.py [--decays 0.005 0.25 0.4 0.5 0.6 0.75 1.0] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pingpong_env.cli.data import world_fit_method  # noqa: E402
from pingpong_env.world.aero import AeroParams  # noqa: E402
from pingpong_env.world.flight import WorldConfig  # noqa: E402
from pingpong_env.world.realdata import load_mpi  # noqa: E402
from predictor.evaluate import real_errors  # noqa: E402

SETS = ("none", "topspin", "backspin")


def scan(decays: list[float]) -> dict:
    """{"grid": [{"spin_decay", SET: {"n", "median_2d_mm", "mean_ex_mm"}}], "leave_one_out": {SET: ...}}."""
    mpi = load_mpi()
    balls = {s: [(b.t, b.pos) for b in mpi if b.spin == s] for s in SETS}
    grid = []
    for c in decays:
        method = world_fit_method(drag=True, config=WorldConfig(aero=dataclasses.replace(AeroParams(), spin_decay=c)))
        row: dict = {"spin_decay": c}
        for s in SETS:
            e = real_errors(method, balls[s]) * 1e3
            e = e[np.all(np.isfinite(e), axis=1)]
            row[s] = {
                "n": int(len(e)),
                "median_2d_mm": round(float(np.median(np.linalg.norm(e, axis=1))), 2),
                "mean_ex_mm": round(float(e[:, 0].mean()), 2),
            }
        grid.append(row)
    default = min(grid, key=lambda r: abs(r["spin_decay"] - AeroParams().spin_decay))
    loo = {}
    for held, other in (("topspin", "backspin"), ("backspin", "topspin")):
        best = min(grid, key=lambda r: abs(r[other]["mean_ex_mm"]))
        loo[held] = {
            "chosen_on": other,
            "spin_decay": best["spin_decay"],
            "at_chosen": best[held],
            "none_at_chosen": best["none"],
            "at_default": default[held],
            "default_spin_decay": default["spin_decay"],
        }
    return {"grid": grid, "leave_one_out": loo}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--decays",
        type=float,
        nargs="+",
        default=[0.005, 0.25, 0.4, 0.5, 0.6, 0.75, 1.0],
        help="spin decays c [1/s] to try, each in [0, 10] (the world's default 0.005)",
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object for machines")
    args = ap.parse_args(argv)
    bad = [c for c in args.decays if not (math.isfinite(c) and 0.0 <= c <= 10.0)]
    if bad:
        print(f"error: --decays must each be in [0, 10] 1/s, got {bad}", file=sys.stderr)
        return 2
    t0 = time.time()
    res = scan(sorted(set(args.decays)))
    res["elapsed_s"] = round(time.time() - t0, 1)
    if args.json:
        print(json.dumps(res))
        return 0
    print("spin decay [1/s]: median 2-D bounce error / mean x error [mm] per set (n balls), world fit per ball")
    for r in res["grid"]:
        cells = "  ".join(f"{s} {r[s]['median_2d_mm']:5.1f} / {r[s]['mean_ex_mm']:+6.1f} (n {r[s]['n']})" for s in SETS)
        print(f"  {r['spin_decay']:6.3f}: {cells}")
    for held, v in res["leave_one_out"].items():
        at, dflt = v["at_chosen"], v["at_default"]
        print(
            f"{held} left out: decay {v['spin_decay']} chosen on {v['chosen_on']}; {held} there "
            f"{at['median_2d_mm']:.1f} / {at['mean_ex_mm']:+.1f} mm, at the default {v['default_spin_decay']}: "
            f"{dflt['median_2d_mm']:.1f} / {dflt['mean_ex_mm']:+.1f}; "
            f"none there {v['none_at_chosen']['median_2d_mm']:.1f}"
        )
    print(f"({res['elapsed_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
