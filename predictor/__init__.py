"""Adaptive ball-trajectory prediction (Zhang, Xiong, Zhao, Chu).

Pure numpy / scipy / filterpy / torch: this package never imports the simulator, so it runs on a real robot
fed by any vision system that gives timestamped 3-D ball positions in the world frame (origin at the centre of
the table surface, z up, x towards the robot; metres, seconds).

Entry points: :func:`make_predictor` (update/predict/reset predictors: "adaptive", "fixed", "poly", "physics",
"learned"),
:func:`predictor.batch.predict_batch` (many states at once), :func:`predictor.model.load_model`.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from .flight import BALL_RADIUS, FlightParams, ModelParams
from .interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction, TrajectoryPredictor

# Virtual plane (section 2.2): the measurement plane where the parameters are identified and the maps queried
# [m]. The paper does not place it; we take the net plane x = 0, the last plane every legal serve crosses before
# its bounce (the bounce is on the robot's half, x > 0). Measured on 200 spin-free paper serves with the model
# trained for x = -0.3: the bounce-x error of the prediction made at the plane falls from 8.0 mm (x = -0.3) to
# 6.3 (x = -0.15) and 5.0 mm (x = 0): more frames and a shorter extrapolation. The model file records the plane
# it was trained for.
VIRTUAL_PLANE_X = 0.0
METHODS = ("adaptive", "fixed", "poly", "physics", "learned")

__all__ = [
    "BALL_RADIUS",
    "DEFAULT_HIT_PLANE_X",
    "VIRTUAL_PLANE_X",
    "METHODS",
    "make_predictor",
    "FlightParams",
    "ModelParams",
    "Prediction",
    "BouncePrediction",
    "HitPrediction",
    "TrajectoryPredictor",
]


def make_predictor(
    method: str = "adaptive",
    hit_plane_x: float = DEFAULT_HIT_PLANE_X,
    model: str | Path | Any | None = None,
    **config: Any,
) -> TrajectoryPredictor:
    """Build a predictor.

    method: "adaptive" (the paper's method, extended: the parameters and the spin adapted from the frames, a
    spin-aware bounce; :class:`predictor.spinpredictor.SpinPredictor`), "fixed" (the paper without adapting, its
    per-axis filter), "poly" (the baseline [14]), "physics" (an EKF on drag + Magnus with the spin in its state,
    :class:`predictor.physics.PhysicsPredictor`), "learned" (a neural network from the last frames to the bounce
    and hit-plane state, :class:`predictor.learned.LearnedPredictor`; its ``model`` is a learned model file or a
    :class:`predictor.learned.LearnedModel`, None for the packaged ``models/learned.npz``).
    hit_plane_x: x of the hit plane [m], in (0, 4]. model: a model file (str or Path; FileNotFoundError if
    missing, ValueError if it is not a model file), a loaded :class:`predictor.model.PredictorModel`, or None
    for the packaged default (TypeError for anything else). config: keyword settings passed on: ``filter`` (for
    "adaptive" and "physics": a SpinFilterConfig or dict, or "default"; for "fixed": a FilterConfig, dict, or a
    preset name of :data:`predictor.kalman.FILTER_PRESETS`; giving "adaptive" a FilterConfig or one of those
    presets other than "default" runs the paper's per-axis filter without spin, for experts), ``adapt``
    (AdaptConfig or dict), ``poly`` (PolyConfig or dict), ``min_frames`` (int). A setting of another kind of
    predictor is ignored, so one set of settings serves all methods.

    A model file from before the spin model (version 1) runs "adaptive" without spin adaptation, with a warning.
    """
    from .kalman import FILTER_PRESETS, FilterConfig
    from .model import PredictorModel, load_model
    from .predictors import AdaptConfig, ModelPredictor, PolyConfig, PolyPredictor
    from .spinfilter import SpinFilterConfig

    if method not in METHODS:
        raise ValueError(f"unknown predictor method {method!r}; accepted: {', '.join(METHODS)}")
    unknown = set(config) - {"filter", "adapt", "poly", "min_frames"}
    if unknown:
        raise ValueError(f"unknown predictor settings {sorted(unknown)}; accepted: filter, adapt, poly, min_frames")
    kw = {"min_frames": int(config["min_frames"])} if "min_frames" in config else {}
    flt = config.get("filter")
    if method == "physics":
        from .physics import PhysicsPredictor

        return PhysicsPredictor(hit_plane_x, _spin_config(flt, SpinFilterConfig), **kw)
    if method == "learned":
        from .learned import LearnedModel, LearnedPredictor, load_learned

        if isinstance(model, LearnedModel):
            lm = model
        elif model is None or isinstance(model, (str, Path)):
            lm = load_learned(model)
        else:
            raise TypeError(
                f"model for the learned predictor must be a learned model file (str or pathlib.Path, "
                f"from `pingpong train-learned`), a predictor.learned.LearnedModel or None (the packaged "
                f"default), got {type(model).__name__}"
            )
        return LearnedPredictor(lm, hit_plane_x, **kw)
    if isinstance(model, PredictorModel):
        m = model
    elif model is None or isinstance(model, (str, Path)):
        m = load_model(model)  # FileNotFoundError for a missing file, ValueError naming the problem otherwise
    else:
        raise TypeError(
            f"model must be a model file path (str or pathlib.Path), a predictor.model.PredictorModel "
            f"or None (the packaged default), got {type(model).__name__}"
        )

    def _cfg(key: str, cls: type) -> Any:
        v = config.get(key)
        if key == "filter" and isinstance(v, str):
            if v not in FILTER_PRESETS:
                raise ValueError(f"unknown filter preset {v!r}; accepted: {', '.join(FILTER_PRESETS)}")
            return FILTER_PRESETS[v]
        return cls(**v) if isinstance(v, dict) else v

    if method == "poly":
        return PolyPredictor(m, hit_plane_x, _cfg("poly", PolyConfig), **kw)
    adaptive = method == "adaptive"
    if adaptive and not m.adaptive and model is None:
        warnings.warn(
            "the packaged default model has no trained maps yet: running with fixed parameters",
            RuntimeWarning,
            stacklevel=2,
        )
        adaptive = False
    per_axis = (
        isinstance(flt, FilterConfig)
        or (isinstance(flt, str) and flt != "default")
        or (isinstance(flt, dict) and not set(flt) <= set(SpinFilterConfig.__dataclass_fields__))
    )
    if adaptive and not per_axis:
        if m.has_spin_model:
            from .spinpredictor import SpinPredictor

            return SpinPredictor(m, True, hit_plane_x, _spin_config(flt, SpinFilterConfig, m), **kw)
        warnings.warn(
            f"the predictor model (file version {m.file_version}) records no spin model (meta 'spin', "
            "written by `pingpong fit-predictor` since version 2): the adaptive predictor runs without "
            "spin adaptation; refit the model to adapt the spin",
            RuntimeWarning,
            stacklevel=2,
        )
    return ModelPredictor(m, adaptive, hit_plane_x, _cfg("filter", FilterConfig), _cfg("adapt", AdaptConfig), **kw)


def _spin_config(flt: Any, cls: type, model: Any = None) -> Any:
    """The spin filter's config from a ``filter`` setting (None / "default": the model's own settings)."""
    base = model.spin_filter_settings() if model is not None else {}
    if flt is None or flt == "default":
        return cls(**base)
    if isinstance(flt, dict):
        return cls(**{**base, **flt})
    if isinstance(flt, cls):
        return flt
    raise ValueError(
        f"filter for the spin-aware predictors must be a SpinFilterConfig, a dict of its fields or "
        f"'default', got {flt!r}"
    )
