"""The predictor methods by name (predictor.registry): each method's own settings, errors naming the accepted
names, and the paper's per-axis filter as the method ``paper`` (its old spelling on ``adaptive`` still works for one
version, with a FutureWarning)."""

import numpy as np
import pytest

from predictor import METHODS, make_predictor
from predictor.filters.kalman import FILTER_PRESETS, FilterConfig
from predictor.flight import PAPER_TABLE1, propagate
from predictor.interface import TrajectoryPredictor
from predictor.registry import REGISTRY

T = np.arange(0, 0.25, 1 / 120)
POS, _ = propagate(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.2, 1.0]), PAPER_TABLE1.before, T)
NOISE = np.random.default_rng(5).normal(0.0, 0.002, POS.shape)


def _predictions(p):
    out = []
    for t, x in zip(T, POS + NOISE):
        p.update(float(t), x)
        pr = p.predict()
        row = [pr.ready, pr.reason]
        if pr.bounce is not None:
            row += [pr.bounce.t, *pr.bounce.pos, *pr.bounce.vel_out]
        if pr.hit is not None:
            row += [pr.hit.t, *pr.hit.pos, *pr.hit.vel]
        out.append(row)
    return out


def test_every_method_is_registered_and_builds_a_trajectory_predictor():
    assert METHODS == ("adaptive", "paper", "fixed", "poly", "physics", "learned")
    assert tuple(REGISTRY) == METHODS
    for m in METHODS:
        p = make_predictor(m)
        assert isinstance(p, TrajectoryPredictor), m
        assert _predictions(p)[-1][0] is True, m


def test_an_unknown_method_or_setting_is_an_error_naming_the_accepted_ones():
    with pytest.raises(ValueError, match="unknown predictor method 'kalman'; accepted: adaptive, paper, fixed"):
        make_predictor("kalman")
    with pytest.raises(ValueError, match=r"unknown predictor settings \['nonsense'\].*accepted: poly, min_frames"):
        make_predictor("poly", nonsense=1)


def test_a_setting_of_another_method_is_ignored_with_a_future_warning():
    with pytest.warns(FutureWarning, match=r"\['adapt'\] are not settings of method 'learned'"):
        p = make_predictor("learned", adapt={"max_iter": 2})
    assert _predictions(p) == _predictions(make_predictor("learned"))


def test_paper_is_the_per_axis_filter_with_adapted_parameters():
    p = make_predictor("paper")
    assert p.adaptive and p.filter.config == FilterConfig()
    f = make_predictor("fixed")
    assert not f.adaptive
    got, fixed = _predictions(p), _predictions(f)
    assert got[-1][0] and got != fixed  # the maps adapt the parameters: another prediction than the fixed one


def test_the_old_spelling_of_paper_warns_and_predicts_the_same():
    for flt in ("spin", FilterConfig(accel_psd=0.005), {"speed_drag": False}):
        with pytest.warns(FutureWarning, match=r'make_predictor\("paper", \.\.\.\)'):
            old = make_predictor("adaptive", filter=flt)
        new = make_predictor("paper", filter=flt)
        assert type(old) is type(new) and old.filter.config == new.filter.config
        assert _predictions(old) == _predictions(new)
    assert make_predictor("paper", filter="spin").filter.config == FILTER_PRESETS["spin"]


def test_the_corkscrew_branch_is_a_setting_of_adaptive():
    assert make_predictor("adaptive").branch is True
    assert make_predictor("adaptive", branch=False).branch is False


def test_the_physics_filter_narrows_its_own_spin_prior_by_default_and_the_config_can_say_otherwise():
    from predictor.filters.spin import SpinFilterConfig

    assert make_predictor("physics").filter.shape_prior is True
    assert make_predictor("physics", filter={"shape_prior": False}).filter.shape_prior is False
    assert make_predictor("adaptive").filter.shape_prior is False
    with pytest.raises(ValueError, match="shape_prior"):
        SpinFilterConfig(shape_prior="yes")


def _csv(tmp_path):
    f = tmp_path / "ball.csv"
    rows = [",".join(repr(float(v)) for v in (t, *xyz)) for t, xyz in zip(T, POS + NOISE)]
    f.write_text("t,x,y,z\n" + "\n".join(rows))
    return str(f)


def _predict_json(capsys, args):
    import json

    from agents.cli import main

    assert main(["predict", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_predict_takes_the_method_as_obs_mode_and_settings_by_set(tmp_path, capsys):
    f = _csv(tmp_path)
    paper = _predict_json(capsys, ["--csv", f, "--obs-mode", "paper", "--set", "filter=spin"])
    p = make_predictor("paper", filter="spin")
    for t, x in zip(T, POS + NOISE):
        p.update(float(t), x)
    assert paper["method"] == "paper" and paper["bounce"]["pos"] == p.predict().bounce.pos.tolist()
    with pytest.warns(FutureWarning, match="'--filter' is deprecated .* use '--obs-mode paper --set filter=PRESET'"):
        assert _predict_json(capsys, ["--csv", f, "--filter", "spin"]) == paper
    fixed = _predict_json(capsys, ["--csv", f, "--obs-mode", "fixed"])
    with pytest.warns(FutureWarning, match="'--method' is deprecated .* use '--obs-mode'"):
        assert _predict_json(capsys, ["--csv", f, "--method", "fixed"]) == fixed
