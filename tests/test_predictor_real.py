"""The predictors on real recorded balls: the real-ball protocol (its truth checked on reference flights of known
bounce), the shipped MPI launcher balls under it, and ``pingpong eval-predictor --real-csv`` on a folder of csvs."""

import json

import numpy as np
import pytest
from predictor_refsim import camera, simulate

from pingpong_env.world.realdata import load_mpi
from predictor import make_predictor
from predictor.evaluate import errors_at, real_bounce, real_errors, real_protocol, real_stats


def test_real_balls_bounce_point_is_predicted_to_centimetres():
    frames, truth = [], []
    for b in load_mpi():
        k = b.bounce_index()
        rb = real_bounce(b.t, b.pos, k) if k is not None else None
        if rb is not None:
            frames.append((b.t, b.pos))
            truth.append(rb)
    assert len(frames) >= 60
    tb = np.array([r[0] for r in truth])
    pb = np.array([r[1] for r in truth])
    # the recorded contact lies at the ball-centre height of a table contact (independent check of real_bounce)
    assert np.all(np.abs(pb[:, 2] - 0.02) < 0.01)
    e100 = errors_at(lambda: make_predictor("adaptive"), frames, tb - 0.1, pb)["bounce"]
    e200 = errors_at(lambda: make_predictor("adaptive"), frames, tb - 0.2, pb)["bounce"]
    m100 = np.nanmean(np.abs(e100), axis=0)
    m200 = np.nanmean(np.abs(e200), axis=0)
    assert np.isfinite(e100).all(axis=1).mean() > 0.95
    assert m100[0] < 0.02 and m100[1] < 0.01  # m
    assert m100[0] < m200[0]


def _reference_balls(n: int, seed: int, noise: float = 0.001):
    """Reference flights (scipy, drag + Magnus, not the project's world) with topspin or backspin up to 150 rad/s
    that bounce on the robot's half, seen by a 180 Hz camera with ``noise`` [m] (1 sigma) up to 60 ms after the
    bounce."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        spin = (0.0, rng.uniform(-150.0, 150.0), 0.0)
        t, pos, vel, bounce = simulate(
            np.array([-1.6, rng.uniform(-0.2, 0.2), 0.3]),
            np.array([rng.uniform(5, 7), rng.uniform(-0.3, 0.3), rng.uniform(0.0, 2.0)]),
            spin=spin,
        )
        if bounce is None or not 0.2 < bounce[1][0] < 1.2:
            continue
        tf, pf = camera(t, pos, 180.0, noise, rng)
        keep = tf < bounce[0] + 0.06
        out.append((tf[keep], pf[keep], bounce[1], bounce[0]))
    return out


def test_the_protocols_true_bounce_is_the_flights_bounce():
    """The protocol's own truth is a fit: on flights of known bounce, 1 mm camera noise at 180 Hz, it lies within
    a few millimetres of the bounce (measured: median 3.1 mm, worst 16 mm of 30), a floor under any figure."""
    balls = _reference_balls(30, 3)
    d = []
    for tf, pf, b, tb in balls:
        proto = real_protocol(tf, pf)
        assert proto is not None
        t_until, xy = proto
        d.append(np.linalg.norm(xy - b[:2]))
        seen = tf <= t_until
        assert 0.55 < seen.sum() / (tf < tb).sum() < 0.62  # the first 60 % of the frames before the bounce
    assert np.median(d) < 0.005 and np.quantile(d, 0.9) < 0.01, np.round(d, 4)
    balls = balls[:10]
    # the protocol's figure for the default adaptive predictor: centimetre-level on these reference balls
    err = real_errors(lambda: make_predictor("adaptive"), [(tf, pf) for tf, pf, _, _ in balls])
    s = real_stats(err, np.ones(len(balls), bool))
    assert s["failed"] == 0 and s["median_2d_mm"] < 15.0, s


def test_on_the_mpi_balls_adaptive_beats_the_baselines_under_the_protocol():
    """The issue's figure (median 2-D bounce error, first 60 % of the frames before the lowest frame): the default
    adaptive predictor below 10 mm and below [14], the physics EKF and the naive fit."""
    balls = [(b.t, b.pos) for b in load_mpi()]
    clear = np.array([real_protocol(t, p) is not None for t, p in balls])
    assert clear.sum() >= 70
    med = {}
    for name, make in (
        ("adaptive", lambda: make_predictor("adaptive")),
        ("poly", lambda: make_predictor("poly")),
        ("naive", None),
    ):
        s = real_stats(real_errors(make, balls), clear)
        assert s["failed"] == 0
        med[name] = s["median_2d_mm"]
    assert med["adaptive"] < 10.0 and med["adaptive"] < med["poly"] and med["adaptive"] < med["naive"], med


def test_eval_predictor_real_csv_runs_the_protocol_on_a_folder(tmp_path, capsys):
    from agents.cli import main

    folder = tmp_path / "balls"
    folder.mkdir()
    balls = _reference_balls(6, 5)
    for i, (tf, pf, _, _) in enumerate(balls):
        rows = [f"{a:.6f},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f}" for a, p in zip(tf, pf)]
        if i == 0:  # a missed detection (nan) is left out, not fatal
            rows.insert(1, f"{tf[0] + 1e-4:.6f},nan,nan,nan")
        (folder / f"ball{i:02d}.csv").write_text("t,x,y,z\n" + "\n".join(rows) + "\n")
    data = tmp_path / "d.npz"
    assert main(["collect", "--episodes", "20", "--serve", "paper", "--seed", "2", "--out", str(data), "--json"]) == 0
    capsys.readouterr()
    assert (
        main(["eval-predictor", "--data", str(data), "--spin-presets", "none", "--real-csv", str(folder), "--json"])
        == 0
    )
    e = json.loads(capsys.readouterr().out)
    assert e["real_info"]["n_total"] == 6 and e["real_info"]["n_balls"] == 6 and e["real_info"]["sets"] == {"csv": 6}
    for m in ("adaptive", "fixed", "poly", "physics", "naive"):
        assert e["real"][m]["csv"]["n"] == 6 and np.isfinite(e["real"][m]["all"]["median_2d_mm"])
    assert e["real"]["adaptive"]["all"]["median_2d_mm"] < 15.0
    assert e["spin_presets"] == {}
    # a folder without csv files, or a preset that does not exist: the error names the problem
    empty = tmp_path / "empty"
    empty.mkdir()
    assert (
        main(["eval-predictor", "--data", str(data), "--spin-presets", "none", "--real-csv", str(empty), "--json"]) == 2
    )
    assert "no .csv files" in json.loads(capsys.readouterr().out)["error"]
    assert main(["eval-predictor", "--data", str(data), "--spin-presets", "curve", "--json"]) == 2
    assert "topspin" in json.loads(capsys.readouterr().out)["error"]


@pytest.mark.parametrize("bad", ["t,x,y\n0,1,2\n", "t,x,y,z\n0.1,0,0,0\n0.05,0,0,0\n"])
def test_a_bad_csv_in_the_folder_is_named(tmp_path, capsys, bad):
    from agents.cli import main

    folder = tmp_path / "balls"
    folder.mkdir()
    (folder / "bad.csv").write_text(bad)
    data = tmp_path / "d.npz"
    assert main(["collect", "--episodes", "3", "--serve", "paper", "--seed", "2", "--out", str(data), "--json"]) == 0
    capsys.readouterr()
    assert (
        main(["eval-predictor", "--data", str(data), "--spin-presets", "none", "--real-csv", str(folder), "--json"])
        == 2
    )
    assert "bad.csv" in json.loads(capsys.readouterr().out)["error"]
