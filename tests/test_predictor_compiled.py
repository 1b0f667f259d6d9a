"""The compiled adaptive predictor (predictor.kernels, predictor.methods.compiled) against its plain-Python
reference (predictor.methods.adaptive.SpinPredictor), frame by frame, on reference flights (scipy, drag + Magnus,
not the project's world) and on the recorded MPI launcher balls: the same outcomes and reasons, the same numbers
to rounding (the compiled matrix products sum in another order than numpy's BLAS)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from predictor_refsim import camera, simulate

from pingpong_env.world.realdata import load_mpi
from predictor import make_predictor
from predictor.methods.adaptive import SpinPredictor
from predictor.methods.compiled import CompiledSpinPredictor
from predictor.model import load_model

POS_TOL = 1e-9  # [m], [s], [m/s], parameters
SPIN_TOL = 1e-6  # [rad/s] (spin estimates of O(100) rad/s: 1e-8 relative)


def _numbers(pr) -> dict[str, list[float]]:
    d = {"params": [pr.params[k] for k in sorted(pr.params)]}
    if pr.bounce is not None:
        d["bounce"] = [pr.bounce.t, *pr.bounce.pos, *pr.bounce.vel_in, *pr.bounce.vel_out]
    if pr.hit is not None:
        d["hit"] = [pr.hit.t, *pr.hit.pos, *pr.hit.vel]
        d["hit_spin"] = pr.hit.spin.tolist()
    if pr.spin is not None:
        d["spin"] = pr.spin.tolist()
        d["spin_sd"] = pr.spin_sd.tolist()
    return d


def _compare(flights, **kw) -> tuple[dict[str, float], int, int]:
    """Feed both predictors the same frames; returns (worst deviation per field, frames, bounces seen), asserting
    the same readiness, reason and structure every frame."""
    model = load_model()
    worst: dict[str, float] = {}
    n = bounced = 0
    for t, pos in flights:
        a, b = SpinPredictor(model, True, **kw), CompiledSpinPredictor(model, True, **kw)
        for tt, xx in zip(t.tolist(), pos.tolist()):
            a.update(tt, xx)
            b.update(tt, xx)
            pa, pb = a.predict(), b.predict()
            n += 1
            assert (pa.ready, pa.reason) == (pb.ready, pb.reason)
            assert (pa.bounce is None, pa.hit is None) == (pb.bounce is None, pb.hit is None)
            na, nb = _numbers(pa), _numbers(pb)
            assert na.keys() == nb.keys()
            for k in na:
                for x, y in zip(na[k], nb[k]):
                    assert math.isnan(x) == math.isnan(y), (k, x, y)
                    if not math.isnan(x):
                        worst[k] = max(worst.get(k, 0.0), abs(x - y))
        assert a.filter.bounced == b.filter.bounced and a.filter.n_outliers == b.filter.n_outliers
        assert (a._branch is None) == (b._branch is None)
        bounced += a.filter.bounced
        for k, v in a.model_weights().items():
            assert abs(v - b.model_weights()[k]) < 1e-9
    return worst, n, bounced


def _check(worst: dict[str, float]) -> None:
    for k, v in worst.items():
        assert v < (SPIN_TOL if k.startswith(("spin", "hit_spin")) else POS_TOL), (k, v)


def _reference_flights(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        spin = rng.normal(0, 120, 3) if k % 2 else (0.0, 0.0, 0.0)
        t, pos, _, _ = simulate(
            np.array([-1.6, rng.uniform(-0.2, 0.2), 0.25]),
            np.array([rng.uniform(5, 7.5), rng.uniform(-0.4, 0.4), rng.uniform(0.5, 1.5)]),
            spin,
        )
        out.append(camera(t, pos, rng=np.random.default_rng(seed + k)))
    return out


def test_compiled_matches_reference_on_simulated_flights():
    flights = _reference_flights(6, 3)
    worst, n, bounced = _compare(flights)
    assert n > 300 and bounced >= 2  # the bounce branch and the flight after it are exercised
    _check(worst)


def test_compiled_matches_reference_with_outliers_and_dropped_frames():
    t, pos = _reference_flights(1, 11)[0]
    pos = pos.copy()
    rng = np.random.default_rng(5)
    bad = rng.choice(np.arange(8, len(t)), 6, replace=False)
    pos[bad] += rng.normal(0, 0.3, (6, 3))  # gross outliers the gate rejects
    pos[bad[0] + 1] = np.nan  # a dropped frame
    worst, _, _ = _compare([(t, pos)])
    _check(worst)


def test_compiled_matches_reference_without_branch_and_with_other_settings():
    flights = _reference_flights(2, 21)
    from predictor.filters.spin import SpinFilterConfig

    _check(_compare(flights, branch=False)[0])
    _check(_compare(flights, filter_config=SpinFilterConfig(meas_sigma=0.005, shape_prior=True))[0])


def test_compiled_matches_reference_on_real_mpi_balls():
    balls = load_mpi()[::12]
    assert len(balls) >= 8
    worst, n, bounced = _compare([(b.t, b.pos) for b in balls])
    assert bounced >= 4
    _check(worst)


def test_registry_setting_selects_the_path(monkeypatch):
    assert isinstance(make_predictor("adaptive"), CompiledSpinPredictor)
    ref = make_predictor("adaptive", compiled=False)
    assert type(ref) is SpinPredictor
    monkeypatch.setenv("PINGPONG_COMPILED", "0")
    assert type(make_predictor("adaptive")) is SpinPredictor
    with pytest.raises(ValueError, match="compiled"):
        make_predictor("adaptive", compiled="yes")


def test_observe_spin_and_filter_views_follow_the_reference():
    t, pos = _reference_flights(2, 31)[1]
    model = load_model()
    a, b = SpinPredictor(model), CompiledSpinPredictor(model)
    for tt, xx in zip(t[:20].tolist(), pos[:20].tolist()):
        a.update(tt, xx)
        b.update(tt, xx)
    for p in (a, b):
        p.observe_spin((0.0, 1.0, 0.0), 80.0, 5.0)
    np.testing.assert_allclose(b.filter.x, a.filter.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.filter.P, a.filter.P, rtol=1e-9, atol=1e-12)
    assert b.filter.nested().keys() == a.filter.nested().keys()
    np.testing.assert_allclose(b.spin_estimate()[0], a.spin_estimate()[0], atol=SPIN_TOL)
    assert b.ball.state()[1] == pytest.approx(a.ball.state()[1], abs=1e-9)
    pa, pb = a.predict(), b.predict()
    assert pa.reason == pb.reason
    np.testing.assert_allclose(pb.bounce.pos, pa.bounce.pos, atol=POS_TOL)
    c = b.filter.copy()
    c.x = np.zeros(10)
    assert b.filter.x[0] != 0.0  # a copy owns its state


@pytest.mark.parametrize(
    "method, settings",
    [("paper", {}), ("fixed", {}), ("paper", {"filter": "spin"}), ("paper", {"adapt": {"max_iter": 4}})],
)
def test_compiled_paper_filter_matches_reference(method, settings):
    from predictor.methods.compiled import CompiledModelPredictor
    from predictor.methods.paper import ModelPredictor

    flights = _reference_flights(4, 41) + [(b.t, b.pos) for b in load_mpi()[::40]]
    n_bounce = 0
    for t, pos in flights:
        a = make_predictor(method, compiled=False, **settings)
        b = make_predictor(method, **settings)
        assert type(a) is ModelPredictor and isinstance(b, CompiledModelPredictor)
        for tt, xx in zip(t.tolist(), pos.tolist()):
            a.update(tt, xx)
            b.update(tt, xx)
            pa, pb = a.predict(), b.predict()
            assert (pa.ready, pa.reason) == (pb.ready, pb.reason)
            assert pa.params == pytest.approx(pb.params, abs=POS_TOL)
            for x, y in ((pa.bounce, pb.bounce), (pa.hit, pb.hit)):
                assert (x is None) == (y is None)
                if x is not None:
                    assert abs(x.t - y.t) < POS_TOL
                    np.testing.assert_allclose(y.pos, x.pos, rtol=0, atol=POS_TOL)
        assert a.filter.bounced == b.filter.bounced and a.n_outliers == b.n_outliers
        assert a.n_adapt_iters == b.n_adapt_iters
        n_bounce += a.filter.bounced
    assert n_bounce >= 3


def test_a_deep_copy_and_a_pickle_go_on_like_the_original():
    import copy
    import pickle

    t, pos = _reference_flights(1, 51)[0]
    p = make_predictor("adaptive")
    half = len(t) // 2
    for tt, xx in zip(t[:half].tolist(), pos[:half].tolist()):
        p.update(tt, xx)
    clones = [copy.deepcopy(p), pickle.loads(pickle.dumps(p))]
    for tt, xx in zip(t[half:].tolist(), pos[half:].tolist()):
        for q in (p, *clones):
            q.update(tt, xx)
        pr = p.predict()
        for q in clones:
            assert q.predict().reason == pr.reason
            np.testing.assert_array_equal(q.filter.x, p.filter.x)
            np.testing.assert_array_equal(q.filter.P, p.filter.P)
    assert p.filter.bounced and all(q.filter.bounced for q in clones)
