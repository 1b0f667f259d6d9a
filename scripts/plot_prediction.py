"""One real ball's prediction as its frames arrive: docs/prediction.png.

Takes one recorded MPI-IS launcher flight (a csv of ``pingpong_env/data/mpi_launcher/csv/``, lab frame, loaded into
the world frame by :func:`pingpong_env.world.realdata.load_ball`), feeds its frames one at a time to a predictor
(``predictor.make_predictor``) and, after every frame, asks it for the bounce and the hit-plane crossing. The
figure shows the measured positions from the side (x, z) and from above (x, y), every frame's predicted bounce
point and hit point coloured by the time of the frame they were made at, the recorded bounce (where quadratic fits
of the 6 frames before the lowest frame reach the contact height, as in ``pingpong eval-predictor``'s real-ball
protocol) and the recorded crossing of the hit plane (linear between the two frames either side), and the error of
each prediction against them over time.

The recordings end at the table's far edge (world x = 1.25-1.37 m), before the robot's hit plane x = 1.5 m, so the
hit plane here is 5 cm short of the recording's last frame unless ``--hit-plane-x`` says otherwise.

    python scripts/plot_prediction.py [--csv FILE] [--obs-mode adaptive] [--hit-plane-x X] [--out docs/prediction.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pingpong_env.world.realdata import data_dir, load_ball  # noqa: E402
from predictor import METHODS, make_predictor  # noqa: E402
from predictor.evaluate import lowest_frame, real_protocol  # noqa: E402

DEFAULT_CSV = data_dir() / "csv" / "mn5008_topspin_011.csv"


def measured_crossing(t: np.ndarray, pos: np.ndarray, x_plane: float, after: int) -> tuple[float, np.ndarray] | None:
    """(time [s], position (3,) [m]) where the recorded frames from index ``after`` on first pass x = x_plane,
    linear between the two frames either side; None if they do not."""
    for i in range(max(after, 1), len(t)):
        if pos[i - 1, 0] < x_plane <= pos[i, 0]:
            u = (x_plane - pos[i - 1, 0]) / (pos[i, 0] - pos[i - 1, 0])
            return float(t[i - 1] + u * (t[i] - t[i - 1])), pos[i - 1] + u * (pos[i] - pos[i - 1])
    return None


def run(csv: Path, method: str, hit_plane_x: float | None) -> dict:
    """Feed the ball's frames to the predictor one at a time; every frame's prediction and the recorded truth."""
    ball = load_ball(csv)
    t, pos = ball.t, ball.pos
    x_plane = float(pos[-1, 0] - 0.05) if hit_plane_x is None else float(hit_plane_x)
    k = lowest_frame(pos[:, 2])
    proto = real_protocol(t, pos)
    true_bounce = None if proto is None else proto[1]
    t_protocol = None if proto is None else proto[0]
    crossing = measured_crossing(t, pos, x_plane, 0 if k is None else k)
    pred = make_predictor(method, hit_plane_x=x_plane)
    rows = []
    for tt, pp in zip(t, pos):
        if crossing is not None and tt >= crossing[0]:
            break
        pred.update(float(tt), pp)
        p = pred.predict()
        if not p.ready:
            continue
        rows.append(
            {
                "t": float(tt),
                "x": float(pp[0]),
                "bounce": None if p.bounce is None else p.bounce.pos.tolist(),
                "hit": None if p.hit is None else p.hit.pos.tolist(),
                "spin": None if p.spin is None else np.asarray(p.spin).tolist(),
            }
        )
    return {
        "ball": ball.name,
        "spin_label": ball.spin,
        "method": method,
        "hit_plane_x": x_plane,
        "t": t,
        "pos": pos,
        "lowest_frame": k,
        "true_bounce": true_bounce,
        "t_protocol": t_protocol,
        "crossing": crossing,
        "rows": rows,
    }


def plot(res: dict, out: Path) -> dict:
    """Draw the three panels; returns the summary printed at the end."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, pos, rows = res["t"], res["pos"], res["rows"]
    t_end = res["crossing"][0] if res["crossing"] is not None else float(t[-1])
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=t_end)
    cmap = matplotlib.colormaps["viridis"]
    fig, axes = plt.subplots(
        3, 1, figsize=(8.0, 8.4), gridspec_kw={"height_ratios": [1.2, 1.0, 1.1]}, layout="constrained"
    )
    side, top, err = axes
    for ax, j, label in ((side, 2, "z [m]"), (top, 1, "y [m]")):
        ax.plot(pos[:, 0], pos[:, j], ".", color="0.55", ms=3, label="measured frames", zorder=1)
        ax.axvline(res["hit_plane_x"], color="0.3", lw=0.8, ls="--")
        b = [(r["t"], r["bounce"]) for r in rows if r["bounce"] is not None]
        h = [(r["t"], r["hit"]) for r in rows if r["hit"] is not None]
        if b:
            bt, bp = zip(*b)
            bp = np.array(bp)
            ax.scatter(bp[:, 0], bp[:, j], c=bt, cmap=cmap, norm=norm, marker="o", s=14, label="predicted bounce")
        if h:
            ht, hp = zip(*h)
            hp = np.array(hp)
            ax.scatter(hp[:, 0], hp[:, j], c=ht, cmap=cmap, norm=norm, marker="^", s=16, label="predicted hit")
        if res["true_bounce"] is not None:
            tb = res["true_bounce"]
            ax.plot(tb[0], 0.02 if j == 2 else tb[1], "r*", ms=12, label="recorded bounce", zorder=5)
        if res["crossing"] is not None:
            cp = res["crossing"][1]
            ax.plot(cp[0], cp[j], "*", color="darkorange", ms=12, label="recorded crossing", zorder=5)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    side.set_title(
        f"{res['ball']} (MPI-IS launcher, {res['spin_label']} spin), '{res['method']}' predictor, "
        f"hit plane x = {res['hit_plane_x']:.2f} m",
        fontsize=9,
    )
    side.axhline(0.0, color="saddlebrown", lw=2)
    side.legend(fontsize=7, loc="upper left", ncol=2)
    top.set_xlabel("x [m] (world frame: the ball flies towards +x; the net at x = 0)")
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=[side, top], label="time of the frame the prediction was made at [s]")

    summary = {"ball": res["ball"], "method": res["method"], "hit_plane_x": res["hit_plane_x"]}
    if res["true_bounce"] is not None:
        eb = [(r["t"], 1000 * math.dist(r["bounce"][:2], res["true_bounce"])) for r in rows if r["bounce"] is not None]
        if eb:
            err.plot(*zip(*eb), "o-", ms=3, lw=1, label="bounce (x, y) error")
        if res["t_protocol"] is not None:
            err.axvline(res["t_protocol"], color="r", lw=0.8, ls=":", label="real-ball protocol's last frame")
            at = [e for tt, e in eb if tt <= res["t_protocol"]]
            summary["bounce_error_mm_at_protocol"] = round(at[-1], 1) if at else None
    if res["crossing"] is not None:
        cp = res["crossing"][1]
        eh = [(r["t"], 1000 * math.dist(r["hit"][1:], cp[1:])) for r in rows if r["hit"] is not None]
        if eh:
            err.plot(*zip(*eh), "^-", ms=3, lw=1, label="hit (y, z) error")
            summary["hit_error_mm_last"] = round(eh[-1][1], 1)
    k = res["lowest_frame"]
    if k is not None:
        err.axvline(float(t[k]), color="saddlebrown", lw=0.8, label="lowest frame (bounce)")
    err.set_yscale("log")
    err.set_xlabel("time of the frame [s]")
    err.set_ylabel("error [mm]")
    err.set_xlim(0.0, t_end)
    err.grid(alpha=0.3, which="both")
    err.legend(fontsize=7)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    summary["frames"] = len(t)
    summary["out"] = str(out)
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="plot one real ball's predicted bounce and hit point as frames arrive")
    ap.add_argument("--csv", type=Path, default=DEFAULT_CSV, help="an MPI-IS launcher csv (lab frame)")
    ap.add_argument("--obs-mode", default="adaptive", choices=METHODS, help="predictor method (default adaptive)")
    ap.add_argument("--hit-plane-x", type=float, default=None, help="hit plane x [m] (default: 5 cm short of the end)")
    ap.add_argument("--out", type=Path, default=Path("docs/prediction.png"), help="output PNG")
    args = ap.parse_args(argv)
    summary = plot(run(args.csv, args.obs_mode, args.hit_plane_x), args.out)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
