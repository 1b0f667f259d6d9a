"""The adaptive predictor on held-out simulated serves (the project's world), the batch API and the CLI."""

import json

import numpy as np
import pytest
from predictor_refsim import world_dataset

from predictor import make_predictor
from predictor.batch import adapt_batch, predict_batch
from predictor.commands import trajectories_from_dataset
from predictor.evaluate import errors_at
from predictor.methods.paper import predict_from_state
from predictor.model import load_model


@pytest.fixture(scope="module")
def held_out():
    return world_dataset(60, "paper", seed=424242)  # seeds never used for the shipped model's training set


def test_adaptive_keeps_up_with_fixed_on_held_out_spin_free_serves(held_out):
    """On the paper's spin-free serves the adaptive predictor weighs its spin-free models (the spin left free only
    adds noise there): its hit errors stay below the fixed predictor's and its bounce errors within 5 % of them
    (measured: 3.73 / 1.79 mm against 3.70 / 1.83; on spinning balls it is far better: test_predictor_spin.py)."""
    a = held_out.arrays
    fr = trajectories_from_dataset(held_out)
    err = {}
    for m in ("fixed", "adaptive"):
        e = errors_at(lambda: make_predictor(m), fr, a["v_t"], a["r_pos"], a["h_pos"])
        err[m] = np.nanmean(np.abs(e["bounce"]), axis=0), np.nanmean(np.abs(e["hit"]), axis=0)
        assert np.isfinite(e["bounce"]).all(axis=1).mean() > 0.95
    assert err["adaptive"][1].sum() < err["fixed"][1].sum()
    assert err["adaptive"][0].sum() < 1.05 * err["fixed"][0].sum()


def test_default_filter_beats_the_papers_filter_at_the_virtual_plane(held_out):
    """The per-axis filter's two extensions (speed-scaled drag, q_z offset state) lower the bounce-x error of the
    prediction at the virtual plane on held-out world serves, for both model predictors run on that filter."""
    from predictor.filters.kalman import FilterConfig

    a = held_out.arrays
    fr = trajectories_from_dataset(held_out)
    paper = {"speed_drag": False, "z_accel_sigma": 0.0}
    for m in ("fixed", "paper"):
        ex = {}
        for name, fc in (("paper", paper), ("default", {})):
            e = errors_at(lambda: make_predictor(m, filter=FilterConfig(**fc)), fr, a["v_t"], a["r_pos"])
            ex[name] = np.nanmean(np.abs(e["bounce"][:, 0]))
        assert ex["default"] < ex["paper"], (m, ex)


def test_batch_prediction_equals_the_single_state_path():
    model = load_model()
    rng = np.random.default_rng(0)
    n = 50
    pos = np.column_stack([rng.uniform(-1, -0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.15, 0.35, n)])
    vel = np.column_stack([rng.uniform(4, 8, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 1.5, n)])
    P = adapt_batch(pos, vel, model, iters=3, fast=False)
    np.testing.assert_allclose(adapt_batch(pos, vel, model, iters=3, fast=True), P, rtol=1e-4, atol=1e-5)
    bp = predict_batch(pos, vel, P, 1.6)
    from predictor.flight import ModelParams

    for i in range(n):
        pr = predict_from_state(0.0, pos[i].tolist(), vel[i].tolist(), ModelParams.from_array(P[i]), 1.6, False)
        assert (pr.bounce is not None) == bool(bp.has_bounce[i])
        if pr.bounce is not None:
            np.testing.assert_allclose(pr.bounce.pos, bp.bounce_pos[i], atol=1e-9)
            assert pr.bounce.t == pytest.approx(bp.bounce_t[i], abs=1e-9)
        assert (pr.hit is not None) == bool(bp.has_hit[i])
        if pr.hit is not None:
            np.testing.assert_allclose(pr.hit.pos, bp.hit_pos[i], atol=1e-9)
            np.testing.assert_allclose(pr.hit.vel, bp.hit_vel[i], atol=1e-9)


def test_predict_cli_json_contract(tmp_path, held_out, capsys):
    from agents.cli import main

    r = held_out[0]
    f = tmp_path / "ball.csv"
    rows = "\n".join(f"{t + 100.0},{x},{y},{z}" for t, (x, y, z) in zip(r.frame_t, r.frame_pos))
    f.write_text("t,x,y,z\n" + rows + "\n")
    until = float(held_out.arrays["v_t"][0]) + 100.0
    assert main(["predict", "--csv", str(f), "--until", str(until), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ready"] is True and d["method"] == "adaptive"
    assert set(d["bounce"]) == {"t", "pos", "vel_in", "vel_out"} and set(d["hit"]) == {"t", "pos", "vel"}
    assert abs(d["bounce"]["t"] - (held_out.arrays["r_t"][0] + 100.0)) < 0.02  # on the input's clock
    assert np.linalg.norm(np.array(d["bounce"]["pos"][:2]) - held_out.arrays["r_pos"][0][:2]) < 0.08
    assert "p_x" in d["params"]
    assert main(["predict", "--csv", str(f), "--obs-mode", "nope", "--json"]) == 2
    assert "adaptive" in json.loads(capsys.readouterr().out)["error"]
