"""The ``learned`` predictor: a small neural network from the last camera frames to the bounce and hit-plane state.

The data-driven alternative to the paper's model-based predictor: no identified flight model, no filter; one MLP,
trained supervised on simulated flights (:func:`train_learned`, torch imported there only), maps the last
:attr:`LearnedModel.n_frames` (K) camera frames to the bounce and hit-plane state. Inference is plain numpy.

Input (:func:`fit_features`, a fixed front end): a least-squares fit per axis of the last K frames of the current
flight segment (a table bounce in the frames starts a new segment), quadratic in time: position, velocity and
acceleration at the newest frame, with the fit's span, frame count and residual and the bounce flag; then a
drag-free ballistic first guess of every output from that state (:func:`ballistic_guess`). Each input is
standardised with the training set's mean and sd.

Output (:data:`OUTPUTS`): bounce x, y [m], time - t_newest [s], velocity before and after [m/s]; hit-plane y, z
[m], time - t_newest [s], velocity [m/s]. The network predicts each output standardised, as a correction of the
guess where the guess varies less than the output over the training set (``use_guess``), else outright. No bounce
ahead when the frames show one or the predicted bounce time is not after the newest frame.

Network: ``y = A x + c + MLP(x)`` (a linear path plus tanh hidden layers, trained with an L1 loss: the median
error counts, the spinning flights' large errors do not swamp the spin-free ones). Spin is not estimated:
``spin`` and ``spin_sd`` are None, as for the polynomial baseline.

Model file (``.npz``, ``format = "pingpong-learned-predictor"``, ``version = 1``): ``lin_W``, ``lin_b``, ``W{i}``,
``b{i}`` (``n_layers``; float32), ``in_mean``, ``in_std``, ``out_mean``, ``out_std``, ``use_guess``, ``n_frames``,
``hit_plane_x``, ``meta`` (JSON: the training command, data and report). :func:`load_learned` rejects another format
or version, or wrong shapes, with a ValueError naming the problem.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..constants import BALL_RADIUS, FLOOR_Z, GRAVITY
from ..data import open_npz
from ..flight import BOUNCE_EDGE_MARGIN, over_table
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction, TrajectoryPredictor

LEARNED_FORMAT = "pingpong-learned-predictor"
LEARNED_VERSION = 1
DEFAULT_LEARNED_PATH = Path(__file__).resolve().parent.parent / "models" / "learned.npz"
OUTPUTS: tuple[str, ...] = (
    "bounce_x",
    "bounce_y",
    "bounce_dt",
    "bounce_vin_x",
    "bounce_vin_y",
    "bounce_vin_z",
    "bounce_vout_x",
    "bounce_vout_y",
    "bounce_vout_z",
    "hit_y",
    "hit_z",
    "hit_dt",
    "hit_vx",
    "hit_vy",
    "hit_vz",
)
N_OUT = len(OUTPUTS)
#: How far the hit plane may lie from the plane the model was trained for [m]: the predicted hit state is carried
#: there by a drag-free flight (a 0.1 m shift at 5 m/s: 20 ms, under 1 mm of drag).
HIT_PLANE_SHIFT_MAX = 0.5
G = GRAVITY  # [m/s^2], the drag-free shift to another hit plane


#: The front end's features (:func:`fit_features`), each standardised before the network.
FEATURES: tuple[str, ...] = (
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "ax",
    "ay",
    "az",
    "span",
    "n_used",
    "rms",  # the fit before the bounce
    "x2",
    "y2",
    "z2",
    "vx2",
    "vy2",
    "vz2",
    "ax2",
    "ay2",
    "az2",
    "span2",
    "n_used2",
    "rms2",  # after it (0 without)
    "bounced",
    "since_bounce",
    "rebound_guess",
)
N_FEATURES = len(FEATURES)
N_IN = N_FEATURES + N_OUT  # the features and the first guess of the outputs (:func:`ballistic_guess`)
BOUNCE_Z = 0.15  # [m]: a lowest frame below this height that the ball rose from is a table bounce
BOUNCE_RISE = 0.01  # [m]: the rise above the lowest frame that marks it (as PolyConfig.bounce_rise)
MIN_AFTER = 3  # frames after a detected bounce for the fit of the rebound
GUESS_AFTER = 8  # frames after a detected bounce for the first guess to start from the rebound's fit


def bounce_index(z: np.ndarray) -> int | None:
    """Index of the frame of a table bounce among the heights z (n,) [m] (the lowest frame, below
    :data:`BOUNCE_Z`, that the two frames before came down into and the newest frame rose :data:`BOUNCE_RISE`
    above), or None."""
    if len(z) < 4:
        return None
    i = int(np.argmin(z))
    if 2 <= i < len(z) - 1 and z[i] < BOUNCE_Z and z[-1] > z[i] + BOUNCE_RISE and z[i - 2] > z[i - 1] > z[i]:
        return i
    return None


def _segment_fit(tt: np.ndarray, pp: np.ndarray, n_frames: int) -> list[float]:
    """Least-squares fit per axis of frames at times tt (m,) [s] (relative to the newest frame) and positions pp
    (m, 3): quadratic with 6 frames or more, else linear with gravity for z; [position, velocity, acceleration at
    tt = 0, span [s], m / n_frames, rms residual [m]]."""
    m = len(tt)
    if m >= 6:
        A = np.stack([np.ones(m), tt, tt * tt], axis=1)
        c, *_ = np.linalg.lstsq(A, pp, rcond=None)
        p0, v0, a0 = c[0], c[1], 2.0 * c[2]
        fit = A @ c
    else:
        g = np.array([0.0, 0.0, -GRAVITY])
        q = pp - 0.5 * g * (tt * tt)[:, None]
        A = np.stack([np.ones(m), tt], axis=1)
        c, *_ = np.linalg.lstsq(A, q, rcond=None)
        p0, v0, a0 = c[0], c[1], g
        fit = A @ c + 0.5 * g * (tt * tt)[:, None]
    rms = float(np.sqrt(np.mean((fit - pp) ** 2)))
    return [*p0, *v0, *a0, float(tt[-1] - tt[0]), m / n_frames, rms]


def fit_features(t: np.ndarray, pos: np.ndarray, n_frames: int) -> np.ndarray:
    """The front end's features (:data:`FEATURES`, raw units) from all valid frames of a ball so far, t (n,) [s],
    pos (n, 3) [m], n >= 3: least-squares fits (:func:`_segment_fit`) of the last ``n_frames`` frames before a
    detected bounce (all frames without one) and, once :data:`MIN_AFTER` frames follow the bounce, of the last
    ``n_frames`` after it (zeros until then); each evaluated at the newest frame's time: position [m], velocity
    [m/s], acceleration [m/s^2], span [s], frames / n_frames, rms residual [m]. Then the bounce flag, the time since
    the bounce frame [s] (0 without) and whether the first guess starts from the rebound's fit (:data:`GUESS_AFTER`
    frames after the bounce)."""
    t = np.asarray(t, float)
    pos = np.asarray(pos, float)
    n = len(t)
    b = bounce_index(pos[:, 2])
    hi = n if b is None else b + 1
    lo = max(0, hi - n_frames)
    pre = _segment_fit(t[lo:hi] - t[-1], pos[lo:hi], n_frames)
    n_after = 0 if b is None else n - (b + 1)
    post = [0.0] * 12
    if n_after >= MIN_AFTER:
        lo = max(b + 1, n - n_frames)
        post = _segment_fit(t[lo:] - t[-1], pos[lo:], n_frames)
    since = float(t[-1] - t[b]) if b is not None else 0.0
    return np.array([*pre, *post, 1.0 if b is not None else 0.0, since, 1.0 if n_after >= GUESS_AFTER else 0.0])


#: The guess's rebound [-]: v+ = (E_T v_x, E_T v_y, -E_N v_z) (round values near the identified eta_x, eta_z).
GUESS_E_T, GUESS_E_N = 0.75, 0.93


def ballistic_guess(f: np.ndarray, hit_plane_x: float) -> np.ndarray:
    """A physics-light first guess of the outputs (..., N_OUT) from features f (..., N_FEATURES): the fitted
    position, velocity and acceleration (of the rebound once ``rebound_guess``, else of the flight before it) (a_z
    clipped to [-15, -3], a_x, a_y to [-5, 5] m/s^2) carried at constant
    acceleration to the table height (back to the past contact when the fit is of the rebound), a rebound with
    :data:`GUESS_E_T`, :data:`GUESS_E_N`, then gravity alone to the hit plane. The network learns the correction."""
    f = np.asarray(f, float)
    after = f[..., 26] > 0.5
    st = np.where(after[..., None], f[..., 12:21], f[..., 0:9])  # the rebound's fit once it has GUESS_AFTER frames
    p0, v0 = st[..., 0:3], st[..., 3:6]
    a = np.stack([np.clip(st[..., 6], -5, 5), np.clip(st[..., 7], -5, 5), np.clip(st[..., 8], -15, -3)], axis=-1)
    dz = p0[..., 2] - BALL_RADIUS
    D = np.maximum(v0[..., 2] ** 2 - 2.0 * a[..., 2] * dz, 0.0)
    sq = np.sqrt(D)
    tau = np.where(after, (-v0[..., 2] + sq) / a[..., 2], (-v0[..., 2] - sq) / a[..., 2])
    tau = np.clip(tau, -1.0, 2.0)[..., None]
    pb = p0 + v0 * tau + 0.5 * a * tau * tau
    vb = v0 + a * tau  # before the contact (pre-bounce fit) or after it (rebound fit)
    e = np.array([GUESS_E_T, GUESS_E_T, -GUESS_E_N])
    vin = np.where(after[..., None], vb / e, vb)
    vout = np.where(after[..., None], vb, vb * e)
    # the hit plane from the contact, gravity alone
    vx = np.maximum(vout[..., 0], 0.5)
    th = np.clip((hit_plane_x - pb[..., 0]) / vx, 0.0, 2.0)
    hy = pb[..., 1] + vout[..., 1] * th
    hz = BALL_RADIUS + vout[..., 2] * th - 0.5 * G * th * th
    hv = np.stack([vout[..., 0], vout[..., 1], vout[..., 2] - G * th], axis=-1)
    t = tau[..., 0]
    return np.concatenate(
        [pb[..., :2], t[..., None], vin, vout, hy[..., None], hz[..., None], (t + th)[..., None], hv], axis=-1
    )


@dataclass
class LearnedModel:
    """The network's weights (numpy) and normalisation: ``y = use_guess * g + out_mean + out_std * (lin(x) +
    mlp(x))`` with g the first guess (:func:`ballistic_guess`) and x = ((features, g) - in_mean) / in_std."""

    lin_W: np.ndarray  # (N_OUT, n_in)
    lin_b: np.ndarray  # (N_OUT,)
    weights: list[np.ndarray]  # (n_out_k, n_in_k) per layer, the last one to N_OUT
    biases: list[np.ndarray]
    in_mean: np.ndarray
    in_std: np.ndarray
    out_mean: np.ndarray
    out_std: np.ndarray
    n_frames: int
    hit_plane_x: float = DEFAULT_HIT_PLANE_X
    meta: dict[str, Any] = field(default_factory=dict)
    use_guess: np.ndarray = field(default_factory=lambda: np.ones(N_OUT))  # 1: output = guess + network

    def __post_init__(self) -> None:
        k = int(self.n_frames)
        if k < 3:
            raise ValueError(f"n_frames must be >= 3, got {self.n_frames}")
        self.n_frames = k
        n_in = N_IN
        arrs = [
            ("lin_W", (N_OUT, n_in)),
            ("lin_b", (N_OUT,)),
            ("in_mean", (n_in,)),
            ("in_std", (n_in,)),
            ("out_mean", (N_OUT,)),
            ("out_std", (N_OUT,)),
            ("use_guess", (N_OUT,)),
        ]
        for name, shape in arrs:
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"learned model: {name} must be {shape} finite values, got shape {a.shape}")
            setattr(self, name, a)
        if np.any(self.in_std <= 0) or np.any(self.out_std <= 0):
            raise ValueError("learned model: in_std and out_std must be > 0")
        self.weights = [np.asarray(w, float) for w in self.weights]
        self.biases = [np.asarray(b, float) for b in self.biases]
        if not self.weights or len(self.weights) != len(self.biases):
            raise ValueError("learned model: needs at least one layer, as many biases as weights")
        prev = n_in
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 2 or w.shape[1] != prev or b.shape != (w.shape[0],) or not np.all(np.isfinite(w)):
                raise ValueError(
                    f"learned model: layer {i} has shapes W{w.shape}, b{b.shape}; expected W(k, {prev}) "
                    f"and b(k,), finite"
                )
            prev = w.shape[0]
        if prev != N_OUT:
            raise ValueError(
                f"learned model: the last layer outputs {prev} values, expected {N_OUT} ({', '.join(OUTPUTS)})"
            )
        # inference in float32 with the input standardisation folded into the first layers
        w0 = self.weights[0] / self.in_std[None, :]
        lw = self.lin_W / self.in_std[None, :]
        self._mu = self.in_mean.astype(np.float32)
        self._first = np.concatenate([w0, lw], axis=0).T.astype(np.float32)  # (n_in, H + N_OUT)
        self._b0 = np.concatenate([self.biases[0], self.lin_b]).astype(np.float32)
        self._h0 = self.weights[0].shape[0]
        self._rest = [(w.T.astype(np.float32), b.astype(np.float32)) for w, b in zip(self.weights[1:], self.biases[1:])]

    def __call__(self, x_raw: np.ndarray) -> np.ndarray:
        """Outputs (..., N_OUT) in physical units from features (..., N_FEATURES) (:func:`fit_features`)."""
        f = np.asarray(x_raw, dtype=float)
        feats = f.reshape(-1, f.shape[-1])
        base = ballistic_guess(feats, self.hit_plane_x)
        xc = np.concatenate([feats, base], axis=1).astype(np.float32) - self._mu
        z = xc @ self._first + self._b0
        h, lin = z[:, : self._h0], z[:, self._h0 :]
        if self._rest:
            h = np.tanh(h)
            for i, (w, b) in enumerate(self._rest):
                h = h @ w + b
                if i < len(self._rest) - 1:
                    h = np.tanh(h)
        y = base * self.use_guess + (h + lin).astype(np.float64) * self.out_std + self.out_mean
        return y.reshape(*f.shape[:-1], N_OUT)

    @property
    def n_params(self) -> int:
        return int(self.lin_W.size + self.lin_b.size + sum(w.size + b.size for w, b in zip(self.weights, self.biases)))

    def save(self, path: str | Path) -> Path:
        """Write the versioned model file (npz, float32 weights); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {
            "format": np.array(LEARNED_FORMAT),
            "version": np.array(LEARNED_VERSION),
            "n_frames": np.array(self.n_frames),
            "hit_plane_x": np.array(float(self.hit_plane_x)),
            "n_layers": np.array(len(self.weights)),
            "meta": np.array(json.dumps(self.meta)),
            "lin_W": self.lin_W.astype(np.float32),
            "lin_b": self.lin_b.astype(np.float32),
            "in_mean": self.in_mean,
            "in_std": self.in_std,
            "out_mean": self.out_mean,
            "out_std": self.out_std,
            "use_guess": self.use_guess,
        }
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            arrays[f"W{i}"] = w.astype(np.float32)
            arrays[f"b{i}"] = b.astype(np.float32)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path


def load_learned(path: str | Path | None = None) -> LearnedModel:
    """Load a learned-predictor file (None: the packaged default, :data:`DEFAULT_LEARNED_PATH`).
    FileNotFoundError for a missing file; ValueError naming the problem for another format or version, or bad
    shapes."""
    path = DEFAULT_LEARNED_PATH if path is None else Path(path)
    z = open_npz(path, "learned predictor model", LEARNED_FORMAT)
    with z:

        def need(key: str) -> np.ndarray:
            if key not in z.files:
                raise ValueError(f"{path}: not a valid {LEARNED_FORMAT} file: missing entry {key!r}")
            return z[key]

        fmt = str(need("format"))
        if fmt != LEARNED_FORMAT:
            raise ValueError(
                f"{path}: format {fmt!r} is not {LEARNED_FORMAT!r} (a model of the adaptive predictor "
                f"goes to make_predictor('adaptive', model=...))"
            )
        ver = int(need("version"))
        if ver != LEARNED_VERSION:
            raise ValueError(
                f"{path}: learned model version {ver} is not supported (this code reads version {LEARNED_VERSION})"
            )
        n = int(need("n_layers"))
        try:
            return LearnedModel(
                need("lin_W"),
                need("lin_b"),
                [need(f"W{i}") for i in range(n)],
                [need(f"b{i}") for i in range(n)],
                need("in_mean"),
                need("in_std"),
                need("out_mean"),
                need("out_std"),
                int(need("n_frames")),
                float(need("hit_plane_x")),
                json.loads(str(need("meta"))),
                need("use_guess"),
            )
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None


class LearnedPredictor(TrajectoryPredictor):
    """update(t, xyz) / predict() / reset() on a :class:`LearnedModel`: the last ``model.n_frames`` valid frames
    through the network. ``hit_plane_x`` within :data:`HIT_PLANE_SHIFT_MAX` of the model's plane (the predicted
    hit state is carried to it by a drag-free flight). A NaN/inf position is a dropped frame (``n_dropped``);
    there is no outlier gate (``n_outliers`` stays 0)."""

    def __init__(self, model: LearnedModel, hit_plane_x: float = DEFAULT_HIT_PLANE_X, min_frames: int = 5) -> None:
        self.hit_plane_x = self._checked_hit_plane(hit_plane_x)
        if abs(self.hit_plane_x - model.hit_plane_x) > HIT_PLANE_SHIFT_MAX + 1e-12:
            raise ValueError(
                f"hit_plane_x {self.hit_plane_x} m is more than {HIT_PLANE_SHIFT_MAX} m from the plane the "
                f"learned model was trained for (x = {model.hit_plane_x} m); train one for this plane "
                f"(`pingpong train-learned --hit-plane-x`)"
            )
        self.min_frames = self._checked_min_frames(min_frames)
        self.model = model
        self.n_outliers = 0
        self.reset()

    def reset(self) -> None:
        self._reset_buffer()

    def update(self, t: float, xyz) -> None:
        """Feed one frame (t [s] strictly increasing, xyz [m]; NaN/inf -> dropped frame)."""
        self._keep(t, xyz)

    def predict(self) -> Prediction:
        n = len(self._t)
        pd = {"frames_used": float(n)}
        if n < self.min_frames:
            return Prediction(False, None, None, pd, f"not ready: {n} of {self.min_frames} frames")
        f = fit_features(np.array(self._t), np.array(self._p), self.model.n_frames)
        y = self.model(f)
        return prediction_from_output(
            y,
            self._t[-1],
            self.hit_plane_x,
            self.model.hit_plane_x,
            pd,
            bounced=bool(f[FEATURES.index("bounced")] > 0.5),
        )


def prediction_from_output(
    y: np.ndarray,
    t_new: float,
    hit_plane_x: float,
    model_plane_x: float,
    params: dict[str, float] | None = None,
    bounced: bool = False,
) -> Prediction:
    """The :class:`Prediction` of one network output y (N_OUT,) for frames whose newest is at t_new [s]; no bounce
    ahead when the frames show one (``bounced``) or the predicted bounce time is not after t_new."""
    pd = params or {}
    y = [float(v) for v in y]
    bounce = None
    if y[2] > 0.0 and not bounced:
        if not over_table(y[0], y[1], BOUNCE_EDGE_MARGIN):
            return Prediction(
                True,
                None,
                None,
                pd,
                f"no bounce: the ball misses the table (reaches table height at x={y[0]:.3f}, y={y[1]:.3f} m); no hit",
            )
        bounce = BouncePrediction(t_new + y[2], np.array([y[0], y[1], BALL_RADIUS]), np.array(y[3:6]), np.array(y[6:9]))
    th, vel = y[11], np.array(y[12:15])
    pos = np.array([model_plane_x, y[9], y[10]])
    dx = hit_plane_x - model_plane_x
    if dx != 0.0:
        if not vel[0] > 0.1:
            return Prediction(
                True, bounce, None, pd, f"no hit: the ball does not reach the hit plane x={hit_plane_x} m"
            )
        dt = dx / vel[0]
        pos = pos + vel * dt - np.array([0.0, 0.0, 0.5 * G * dt * dt])
        vel = vel - np.array([0.0, 0.0, G * dt])
        th += dt
        pos[0] = hit_plane_x
    if not th > 0.0:
        return Prediction(True, bounce, None, pd, f"no hit: the ball is past the hit plane x={hit_plane_x} m")
    if pos[2] < FLOOR_Z + BALL_RADIUS:
        return Prediction(
            True, bounce, None, pd, f"no hit: the ball reaches the floor before the hit plane x={hit_plane_x} m"
        )
    return Prediction(True, bounce, HitPrediction(t_new + th, pos, vel), pd, "")


# ---- training (torch imported here only) -----------------------------------------------------------------------
@dataclass
class LearnedConfig:
    """Network and training: K frames of input, hidden tanh layers, Adam (lr [1/step], cosine decay to 1 % over
    ``epochs``), batch size, weight decay, the held-out fraction of flights, the truncation points (frames whose
    measured x is at least ``min_x`` [m], up to ``before_hit`` [s] before the true hit-plane crossing), noise
    re-draws per flight (``augment``: extra copies with fresh camera noise around the true frame positions, its
    sd per copy drawn uniformly from ``noise_range`` [m] (None: the dataset's own ``noise_std``), and each frame
    dropped with probability ``dropout``), the loss ("l1": mean absolute error of the
    standardised outputs, or "mse"), seed."""

    n_frames: int = 40
    hidden: tuple[int, ...] = (128, 128)
    lr: float = 2e-3
    epochs: int = 80
    batch_size: int = 256
    weight_decay: float = 0.0
    val_fraction: float = 0.1
    min_x: float = -0.8
    before_hit: float = 0.01
    augment: int = 2
    noise_range: tuple[float, float] | None = (0.0, 0.012)
    dropout: float = 0.02
    loss: str = "l1"
    seed: int = 0

    def __post_init__(self) -> None:
        if int(self.n_frames) < 3:
            raise ValueError(f"LearnedConfig.n_frames must be >= 3, got {self.n_frames}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"LearnedConfig.hidden must be one or more layer sizes >= 1, got {self.hidden}")
        if int(self.epochs) < 1 or int(self.batch_size) < 1 or not self.lr > 0:
            raise ValueError("LearnedConfig: epochs and batch_size must be >= 1, lr > 0")
        if not 0.0 < self.val_fraction < 0.5:
            raise ValueError(f"LearnedConfig.val_fraction must be in (0, 0.5), got {self.val_fraction}")
        if int(self.augment) < 0 or not 0.0 <= self.dropout < 0.5:
            raise ValueError("LearnedConfig: augment must be >= 0 and dropout in [0, 0.5)")
        if self.noise_range is not None:
            lo, hi = (float(v) for v in self.noise_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi <= 0.1):
                raise ValueError(
                    f"LearnedConfig.noise_range must be (lo, hi) with 0 <= lo <= hi <= 0.1 m, got {self.noise_range!r}"
                )
        if self.loss not in ("l1", "mse"):
            raise ValueError(f"LearnedConfig.loss must be 'l1' or 'mse', got {self.loss!r}")


def flight_samples(
    t: np.ndarray, pos: np.ndarray, ev: dict[str, Any], cfg: LearnedConfig, x_meas: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(X (m, N_FEATURES), Y (m, N_OUT)) of one flight's truncation points: frames t (n,), pos (n, 3), the truth ``ev``
    (``r_t``, ``r_pos``, ``r_vel_in``, ``r_vel_out``, ``h_t``, ``h_pos``, ``h_vel``, as in a dataset record's
    events); the truncation points are picked on ``x_meas`` (default pos[:, 0])."""
    k = cfg.n_frames
    xm = pos[:, 0] if x_meas is None else x_meas
    if not (np.isfinite(ev["r_t"]) and np.isfinite(ev["h_t"])):
        return np.zeros((0, N_FEATURES)), np.zeros((0, N_OUT))
    pick = np.nonzero((xm >= cfg.min_x) & (t <= ev["h_t"] - cfg.before_hit))[0]
    pick = pick[pick >= 4]
    X = np.zeros((len(pick), N_FEATURES))
    Y = np.zeros((len(pick), N_OUT))
    for j, i in enumerate(pick):
        X[j] = fit_features(t[: i + 1], pos[: i + 1], k)
        tn = t[i]
        Y[j] = [
            ev["r_pos"][0],
            ev["r_pos"][1],
            ev["r_t"] - tn,
            *ev["r_vel_in"],
            *ev["r_vel_out"],
            ev["h_pos"][1],
            ev["h_pos"][2],
            ev["h_t"] - tn,
            *ev["h_vel"],
        ]
    return X, Y


def dataset_samples(
    ds, idx: np.ndarray, cfg: LearnedConfig, rng: np.random.Generator, augment: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The truncation samples of trajectories ``idx`` of a :class:`predictor.data.Dataset`: the recorded frames and
    ``augment`` copies with fresh noise (sd drawn from cfg.noise_range per copy, or the dataset's camera
    ``noise_std``) and dropped frames (cfg.dropout)."""
    noise = np.asarray(ds.meta.get("camera", {}).get("noise_std", [0.003] * 3), float)
    Xs, Ys = [], []
    for i in idx:
        r = ds[int(i)]
        X, Y = flight_samples(r.frame_t, r.frame_pos, r.events, cfg)
        Xs.append(X)
        Ys.append(Y)
        for _ in range(augment):
            keep = rng.random(len(r.frame_t)) >= cfg.dropout
            sd = noise if cfg.noise_range is None else rng.uniform(*cfg.noise_range)
            p = r.frame_true + rng.normal(0.0, 1.0, r.frame_true.shape) * sd
            X, Y = flight_samples(r.frame_t[keep], p[keep], r.events, cfg)
            Xs.append(X)
            Ys.append(Y)
    if not Xs:
        return np.zeros((0, N_FEATURES)), np.zeros((0, N_OUT))
    return np.concatenate(Xs), np.concatenate(Ys)


def train_learned(
    ds,
    cfg: LearnedConfig | None = None,
    hit_plane_x: float | None = None,
    progress: Callable[[int, float, float], None] | None = None,
    meta: dict[str, Any] | None = None,
) -> tuple[LearnedModel, dict[str, Any]]:
    """Train the network on a dataset of flights (:class:`predictor.data.Dataset`; flights without a bounce or a
    hit-plane crossing are skipped), with a seeded held-out split of whole flights. ``progress(epoch, train_loss,
    val_loss)`` after each epoch (the loss of the standardised outputs, :attr:`LearnedConfig.loss`). Returns the model
    and a report (sizes, the held-out errors per output: median
    absolute [mm, ms, mm/s as the unit]). Seeded: numpy Generator and torch.manual_seed from ``cfg.seed``."""
    import torch

    cfg = cfg or LearnedConfig()
    hpx = float(ds.meta.get("hit_plane_x", DEFAULT_HIT_PLANE_X) if hit_plane_x is None else hit_plane_x)
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small batches: one thread is many times faster than two on a shared 2-core machine
    try:
        return _train(ds, cfg, hpx, rng, progress, meta)
    finally:
        torch.set_num_threads(threads)


def _train(
    ds,
    cfg: LearnedConfig,
    hpx: float,
    rng: np.random.Generator,
    progress: Callable[[int, float, float], None] | None,
    meta: dict[str, Any] | None,
) -> tuple[LearnedModel, dict[str, Any]]:
    import torch

    n = len(ds)
    perm = rng.permutation(n)
    n_val = max(1, int(round(cfg.val_fraction * n)))
    val_idx, tr_idx = np.sort(perm[:n_val]), np.sort(perm[n_val:])
    Xt, Yt = dataset_samples(ds, tr_idx, cfg, rng, int(cfg.augment))
    Xv, Yv = dataset_samples(ds, val_idx, cfg, rng, 0)
    if len(Xt) < 10 or len(Xv) < 1:
        raise ValueError(
            f"too few training samples ({len(Xt)} train, {len(Xv)} held out) from {n} flights: collect "
            f"more flights (each needs a table bounce and a hit-plane crossing)"
        )
    k = cfg.n_frames
    Bt, Bv = ballistic_guess(Xt, hpx), ballistic_guess(Xv, hpx)
    Zt = np.concatenate([Xt, Bt], axis=1)
    in_mean, in_std = Zt.mean(0), Zt.std(0)
    in_std = np.where(in_std > 1e-9, in_std, 1.0)
    # an output is learned as a correction of the guess where that varies less than the output itself
    use_guess = (Yt - Bt).std(0) < Yt.std(0)
    Gt, Gv = Bt * use_guess, Bv * use_guess
    out_mean, out_std = (Yt - Gt).mean(0), (Yt - Gt).std(0) + 1e-9

    def norm(X: np.ndarray, B: np.ndarray, G: np.ndarray, Y: np.ndarray) -> tuple[Any, Any]:
        xn = (np.concatenate([X, B], axis=1) - in_mean) / in_std
        return (torch.tensor(xn, dtype=torch.float32), torch.tensor((Y - G - out_mean) / out_std, dtype=torch.float32))

    tX, tY = norm(Xt, Bt, Gt, Yt)
    vX, vY = norm(Xv, Bv, Gv, Yv)
    n_in = N_IN
    layers: list[Any] = []
    prev = n_in
    for h in cfg.hidden:
        layers += [torch.nn.Linear(prev, int(h)), torch.nn.Tanh()]
        prev = int(h)
    layers.append(torch.nn.Linear(prev, N_OUT))
    mlp = torch.nn.Sequential(*layers)
    lin = torch.nn.Linear(n_in, N_OUT)
    params = list(mlp.parameters()) + list(lin.parameters())
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = max(1, math.ceil(len(tX) / cfg.batch_size))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.epochs * steps_per_epoch, eta_min=cfg.lr * 0.01)
    gen = torch.Generator().manual_seed(cfg.seed)

    def fwd(x: Any) -> Any:
        return mlp(x) + lin(x)

    best, best_state, best_epoch = math.inf, None, 0
    hist = []
    for ep in range(int(cfg.epochs)):
        order = torch.randperm(len(tX), generator=gen)
        tot = 0.0
        for s in range(steps_per_epoch):
            b = order[s * cfg.batch_size : (s + 1) * cfg.batch_size]
            d = fwd(tX[b]) - tY[b]
            loss = torch.mean(torch.abs(d)) if cfg.loss == "l1" else torch.mean(d**2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            tot += float(loss.detach()) * len(b)
        with torch.no_grad():
            dv = fwd(vX) - vY
            val = float(torch.mean(torch.abs(dv)) if cfg.loss == "l1" else torch.mean(dv**2))
        hist.append((tot / len(tX), val))
        if val < best:
            best, best_epoch = val, ep
            best_state = (
                [p.detach().clone() for p in mlp.parameters()],
                [p.detach().clone() for p in lin.parameters()],
            )
        if progress:
            progress(ep, tot / len(tX), val)
    assert best_state is not None
    with torch.no_grad():
        for p, q in zip(list(mlp.parameters()) + list(lin.parameters()), best_state[0] + best_state[1]):
            p.copy_(q)
    lins = [m for m in mlp if isinstance(m, torch.nn.Linear)]
    model = LearnedModel(
        lin.weight.detach().numpy().astype(float),
        lin.bias.detach().numpy().astype(float),
        [m.weight.detach().numpy().astype(float) for m in lins],
        [m.bias.detach().numpy().astype(float) for m in lins],
        in_mean,
        in_std,
        out_mean,
        out_std,
        k,
        hpx,
        {},
        use_guess.astype(float),
    )
    err = np.abs(model(Xv) - Yv)
    unit = np.array([1000.0] * N_OUT)  # m -> mm, s -> ms, m/s -> mm/s
    report = {
        "n_flights": n,
        "n_train_flights": int(len(tr_idx)),
        "n_val_flights": int(len(val_idx)),
        "n_train_samples": int(len(Xt)),
        "n_val_samples": int(len(Xv)),
        "n_params": model.n_params,
        "best_epoch": best_epoch,
        "val_loss": best,
        "train_loss": hist[best_epoch][0],
        "val_median_abs": {name: float(v) for name, v in zip(OUTPUTS, np.median(err, 0) * unit)},
        "config": {**asdict(cfg), "hidden": list(cfg.hidden)},
        "hit_plane_x": hpx,
    }
    model.meta = {**(meta or {}), "train": report}
    return model, report
