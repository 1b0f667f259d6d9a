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


def test_bad_factory_arguments():
    with pytest.raises(ValueError, match="adaptive, fixed, poly"):
        make_predictor("kalman")
    with pytest.raises(ValueError, match=r"hit_plane_x must be in \(0, 4\]"):
        make_predictor("fixed", hit_plane_x=-1.0)
    with pytest.raises(ValueError, match="accepted"):
        make_predictor("fixed", nonsense=1)


def test_filter_presets_by_name_and_unknown_name_is_rejected():
    from predictor import make_predictor
    from predictor.kalman import FILTER_PRESETS

    p = make_predictor("adaptive", filter="spin")
    assert p.filter.config == FILTER_PRESETS["spin"] and p.filter.config.z_accel_sigma > 0
    assert make_predictor("fixed").filter.config == FILTER_PRESETS["default"]
    with pytest.raises(ValueError, match="unknown filter preset 'wild'; accepted: default, spin"):
        make_predictor("adaptive", filter="wild")
