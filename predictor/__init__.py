"""Adaptive ball-trajectory prediction (Zhang, Xiong, Zhao, Chu).

Pure numpy / scipy / filterpy / torch: this package never imports the simulator, so it runs on a real robot
fed by any vision system that gives timestamped 3-D ball positions in the world frame (origin at the centre of
the table surface, z up, x towards the robot; metres, seconds).

Entry points: :func:`make_predictor` (a :class:`TrajectoryPredictor` by method name, :data:`METHODS`: "adaptive",
"paper", "fixed", "poly", "physics", "learned"; :mod:`predictor.registry`), :func:`predictor.batch.predict_batch`
(many states at once), :func:`predictor.model.load_model`.

Layout: :mod:`predictor.constants` (the physical constants), :mod:`predictor.flight` and :mod:`predictor.spin`
(the flight and bounce models in closed form), :mod:`predictor.filters` (the state estimators: the paper's
per-axis Kalman filter, the spin EKF, the physics EKF), :mod:`predictor.methods` (one module per method),
:mod:`predictor.registry` (the methods by name), :mod:`predictor.model` (the fitted model and its file).
"""

from __future__ import annotations

from .flight import BALL_RADIUS, FlightParams, ModelParams
from .interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction, TrajectoryPredictor
from .registry import METHODS, make_predictor

#: Virtual plane (section 2.2): the measurement plane where the parameters are identified and the maps queried,
#: x [m]. The paper does not place it; it is the net plane x = 0, the last plane every legal serve crosses before
#: its bounce (the bounce is on the robot's half, x > 0). The model file records the plane it was trained for.
VIRTUAL_PLANE_X = 0.0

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
