"""Bad input to the predictors: dropped frames, time going backwards, outliers, too few frames, misses."""

import math

import numpy as np
import pytest

from predictor import make_predictor
from predictor.flight import PAPER_TABLE1, propagate

T = np.arange(0, 0.25, 1 / 120)
POS, _ = propagate(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.2, 1.0]), PAPER_TABLE1.before, T)


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_nan_frames_are_dropped_not_propagated(method):
    p = make_predictor(method)
    for k, (t, x) in enumerate(zip(T, POS)):
        p.update(t, [math.nan, 0, 0] if k % 5 == 2 else x)
    p.update(T[-1] + 0.008, [np.inf, 1, 1])
    pr = p.predict()
    assert p.n_dropped == len(range(2, len(T), 5)) + 1
    assert pr.ready and pr.bounce is not None
    assert np.all(np.isfinite(pr.bounce.pos)) and np.all(np.isfinite(pr.hit.pos))


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_timestamps_must_increase(method):
    p = make_predictor(method)
    p.update(0.1, POS[0])
    with pytest.raises(ValueError, match="strictly increase"):
        p.update(0.1, POS[1])
    with pytest.raises(ValueError, match="strictly increase"):
        p.update(0.05, POS[1])
    with pytest.raises(ValueError, match="3 numbers"):
        p.update(0.2, [1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        p.update(math.nan, POS[1])


@pytest.mark.parametrize("method", ["adaptive", "fixed"])
def test_gross_outliers_are_gated_and_counted(method):
    rng = np.random.default_rng(0)
    clean = make_predictor(method)  # the same frames with the two outliers dropped instead
    dirty = make_predictor(method)
    for k, (t, x) in enumerate(zip(T, POS)):
        z = x + rng.normal(0, 0.002, 3)
        clean.update(t, [math.nan] * 3 if k in (12, 20) else z)
        dirty.update(t, z + (np.array([0.0, 0.5, -0.4]) if k in (12, 20) else 0.0))
    assert dirty.n_outliers == 2 and clean.n_outliers == 0
    a, b = clean.predict().bounce.pos, dirty.predict().bounce.pos
    assert np.linalg.norm(a - b) < 1e-12  # the outliers had no influence at all


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_too_few_frames_is_not_ready(method):
    p = make_predictor(method)
    assert not p.predict().ready
    for t, x in zip(T[:3], POS[:3]):
        p.update(t, x)
    pr = p.predict()
    assert not pr.ready and "not ready" in pr.reason and pr.bounce is None and pr.hit is None


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_ball_missing_the_table_has_no_bounce_and_no_hit(method):
    # served wide: crosses the side line far outside the table
    pos, _ = propagate(np.array([-1.5, 0.0, 0.3]), np.array([5.0, 3.0, 1.0]), PAPER_TABLE1.before, T)
    p = make_predictor(method)
    for t, x in zip(T, pos):
        p.update(t, x)
    pr = p.predict()
    assert pr.ready and pr.bounce is None and pr.hit is None
    assert "misses the table" in pr.reason


def _edge_boundary(predicted_x, lo: float = 5.0, hi: float = 12.0) -> float:
    """The largest predicted bounce x before the prediction turns into "misses the table", found by bisection on
    the launch speed (``predicted_x(vx)``: the bounce x, or None for no bounce)."""
    assert predicted_x(lo) is not None and predicted_x(hi) is None
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if predicted_x(mid) is not None else (lo, mid)
    return predicted_x(lo)


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_a_ball_coming_down_within_one_radius_beyond_the_end_line_is_predicted_to_bounce(method):
    from predictor.flight import BALL_RADIUS, TABLE_HALF_LENGTH

    def predicted_x(vx: float):
        pos, _ = propagate(np.array([-1.5, 0.0, 0.3]), np.array([vx, 0.0, 1.0]), PAPER_TABLE1.before, T)
        p = make_predictor(method)
        for t, x in zip(T, pos):
            p.update(t, x)
        pr = p.predict()
        assert pr.ready
        if pr.bounce is None:
            assert pr.hit is None and "misses the table" in pr.reason
            return None
        assert pr.hit is not None  # the hit plane x = 1.5 lies beyond the edge
        return pr.bounce.pos[0]

    # the switch from a bounce to "misses" lies one ball radius beyond the end line, not on it
    x = _edge_boundary(predicted_x)
    assert TABLE_HALF_LENGTH + BALL_RADIUS - 2e-3 < x <= TABLE_HALF_LENGTH + BALL_RADIUS


def test_batch_prediction_has_the_single_state_paths_edge_margin():
    from predictor.batch import predict_batch
    from predictor.flight import BALL_RADIUS, TABLE_HALF_LENGTH, ModelParams
    from predictor.methods.paper import predict_from_state

    P = PAPER_TABLE1.as_array()
    params = ModelParams.from_array(P)

    def predicted_x(vx: float):
        pr = predict_from_state(0.0, [-0.5, 0.1, 0.3], [vx, 0.0, 0.5], params, 1.6, False)
        return None if pr.bounce is None else pr.bounce.pos[0]

    x = _edge_boundary(predicted_x, 3.0, 12.0)
    assert TABLE_HALF_LENGTH + BALL_RADIUS - 2e-3 < x <= TABLE_HALF_LENGTH + BALL_RADIUS
    # just inside and just outside the margin, the batch path agrees with the single-state path
    for vx in np.linspace(3.0, 12.0, 400):
        one = predicted_x(vx)
        bp = predict_batch(np.array([[-0.5, 0.1, 0.3]]), np.array([[vx, 0.0, 0.5]]), P[None, :], 1.6)
        assert bool(bp.has_bounce[0]) == (one is not None)
        if one is not None:
            assert bp.bounce_pos[0, 0] == pytest.approx(one, abs=1e-9)


def test_bad_factory_arguments():
    with pytest.raises(ValueError, match="adaptive, paper, fixed, poly, physics, learned"):
        make_predictor("kalman")
    with pytest.raises(ValueError, match=r"hit_plane_x must be in \(0, 4\]"):
        make_predictor("fixed", hit_plane_x=-1.0)
    with pytest.raises(ValueError, match="accepted"):
        make_predictor("fixed", nonsense=1)


def test_filter_presets_by_name_and_unknown_name_is_rejected():
    from predictor import make_predictor
    from predictor.filters.kalman import FILTER_PRESETS

    p = make_predictor("paper", filter="spin")
    assert p.filter.config == FILTER_PRESETS["spin"] and p.filter.config.z_accel_sigma > 0
    assert make_predictor("fixed").filter.config == FILTER_PRESETS["default"]
    with pytest.raises(ValueError, match="unknown filter preset 'wild'; accepted: default, spin"):
        make_predictor("paper", filter="wild")
    with pytest.raises(ValueError, match="unknown filter preset 'wild'; accepted: default, spin"):
        make_predictor("adaptive", filter="wild")
