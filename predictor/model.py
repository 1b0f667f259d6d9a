"""The trained predictor model: one versioned ``.npz`` file with the three neural maps of section 4 (exported to
numpy), their input/output normalisation, the fixed parameters and the [14] baseline's constants.

Maps (section 4, steps 1-5):
  ``flight``: (S_v, V_v) -> (p_x, p_z, q_z), input (s_y, s_z, v_x, v_y, v_z) at the virtual plane (s_x is
  the plane itself, so it carries no information);
  ``bounce``: V_r- -> (eta_x, eta_z);
  ``after``:  V_r+ -> (p_x2, p_z2, q_z2).
Inference is plain numpy (tanh MLPs with the normalisation folded into the first and last layers), so the
predictor never needs torch at run time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .data import open_npz
from .flight import PAPER_TABLE1, ModelParams

MODEL_FORMAT = "pingpong-predictor-model"
MODEL_VERSION = 2
# Version 2 records the spin model (meta["spin"]: k_magnus, the table's friction and tangential restitution) the
# spin-aware adaptive predictor needs. A version-1 file still loads, for the predictors of the paper; the adaptive
# predictor then runs without spin adaptation and warns (see predictor.make_predictor).
READABLE_VERSIONS = (1, 2)
MAP_SPECS: dict[str, tuple[int, int]] = {"flight": (5, 3), "bounce": (3, 2), "after": (3, 3)}
DEFAULT_MODEL_PATH = Path(__file__).resolve().parent / "models" / "default.npz"
# [14]'s constants (Table 1, "method in [14]"): K_m [1/m], g [m/s^2], rebound gains K_r (x, y, z), offsets b [m/s]
PAPER_POLY_PARAMS = np.array([0.160, 11.200, 0.503, 0.752, -0.813, 0.107, -0.011, 0.322])
POLY_NAMES = ("K_m", "g", "K_rx", "K_ry", "K_rz", "b_x", "b_y", "b_z")


@dataclass
class MLPMap:
    """A small tanh MLP y = W_n tanh(... tanh(W_0 (x - mu)/sd + b_0)) * osd + omu, evaluated in numpy."""

    weights: list[np.ndarray]  # (n_out_k, n_in_k) per layer
    biases: list[np.ndarray]
    in_mean: np.ndarray
    in_std: np.ndarray
    out_mean: np.ndarray
    out_std: np.ndarray
    _fw: list[np.ndarray] = field(default_factory=list, repr=False)
    _fb: list[np.ndarray] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        w = [np.asarray(a, dtype=float) for a in self.weights]
        b = [np.asarray(a, dtype=float) for a in self.biases]
        # fold the normalisation in: first layer sees raw x, last layer emits raw y
        w0 = w[0] / self.in_std[None, :]
        b0 = b[0] - w0 @ self.in_mean
        wl = w[-1] * self.out_std[:, None]
        bl = b[-1] * self.out_std + self.out_mean
        if len(w) == 1:
            w0 = w[0] / self.in_std[None, :] * self.out_std[:, None]
            b0 = (b[0] - (w[0] / self.in_std[None, :]) @ self.in_mean) * self.out_std + self.out_mean
            self._fw, self._fb = [w0.T.copy()], [b0]
        else:
            self._fw = [w0.T.copy()] + [a.T.copy() for a in w[1:-1]] + [wl.T.copy()]
            self._fb = [b0] + b[1:-1] + [bl]

    @property
    def folded(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The layers with the normalisation folded in, raw x in and raw y out: (weights (n_in_k, n_out_k), biases
        (n_out_k,)) per layer, h_k+1 = tanh(h_k W_k + b_k) (no tanh on the last)."""
        return self._fw, self._fb

    @property
    def n_in(self) -> int:
        return self.weights[0].shape[1]

    @property
    def n_out(self) -> int:
        return self.weights[-1].shape[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Evaluate on inputs (..., n_in) -> (..., n_out) in float64."""
        h = x
        last = len(self._fw) - 1
        for i, (w, b) in enumerate(zip(self._fw, self._fb)):
            h = h @ w + b
            if i < last:
                h = np.tanh(h)
        return h

    def call32(self, x: np.ndarray) -> np.ndarray:
        """Batched evaluation in float32 (about 5x faster tanh; outputs agree with float64 to ~1e-6 relative)."""
        if not hasattr(self, "_fw32"):
            self._fw32 = [w.astype(np.float32) for w in self._fw]
            self._fb32 = [b.astype(np.float32) for b in self._fb]
        h = np.asarray(x, dtype=np.float32)
        last = len(self._fw32) - 1
        for i, (w, b) in enumerate(zip(self._fw32, self._fb32)):
            h = h @ w + b
            if i < last:
                h = np.tanh(h)
        return h.astype(np.float64)


def stack_maps(maps: dict[str, MLPMap]) -> tuple[np.ndarray, ...] | None:
    """The three one-hidden-layer maps as one block-diagonal MLP: input (s_y, s_z at v, V_v, V_r-, V_r+) (11,)
    -> the 8 parameters in ModelParams.NAMES order; (W0 (11, H), b0, W1 (H, 8), b1). None if a map is deeper.

    Used by the online adaptation to evaluate all of section 4's steps 1, 3, 5 in one pass (a Jacobi step of
    the fixed-point iteration: V_r- and V_r+ come from the previous iterate's parameters)."""
    if any(len(m.weights) != 2 for m in maps.values()):
        return None
    order = (("flight", 0, (0, 1, 2)), ("bounce", 8, (6, 7)), ("after", 11, (3, 4, 5)))
    ins = {"flight": (0, 5), "bounce": (5, 8), "after": (8, 11)}
    H = sum(m.folded[0][0].shape[1] for m in maps.values())
    W0, b0 = np.zeros((11, H)), np.zeros(H)
    W1, b1 = np.zeros((H, 8)), np.zeros(8)
    h = 0
    for name, _, outs in order:
        fw, fb = maps[name].folded
        a, b = ins[name]
        k = fw[0].shape[1]
        W0[a:b, h : h + k] = fw[0]
        b0[h : h + k] = fb[0]
        W1[h : h + k, list(outs)] = fw[1]
        b1[list(outs)] = fb[1]
        h += k
    return W0, b0, W1, b1


@dataclass
class PredictorModel:
    """Everything a predictor needs: fixed parameters, the three maps (None: non-adaptive model), [14] constants."""

    fixed: ModelParams = PAPER_TABLE1
    maps: dict[str, MLPMap] | None = None
    poly: np.ndarray = field(default_factory=lambda: PAPER_POLY_PARAMS.copy())
    virtual_plane_x: float = 0.0  # predictor.VIRTUAL_PLANE_X; a model file records its own
    meta: dict[str, Any] = field(default_factory=dict)
    # box of the identified parameters: adaptation clips the maps' outputs to it (a map queried far outside
    # its training data must not produce a non-physical model, e.g. p > 0)
    param_lo: np.ndarray | None = None
    param_hi: np.ndarray | None = None
    file_version: int = field(default=MODEL_VERSION, compare=False)  # the version of the file it was loaded from

    @property
    def adaptive(self) -> bool:
        return self.maps is not None

    @property
    def has_spin_model(self) -> bool:
        """True if the file records the spin model (version 2 and later): the adaptive predictor adapts the spin."""
        return "spin" in self.meta

    @property
    def ref_speed(self) -> float:
        """Median ball speed at the virtual plane of the training set [m/s] (where the fixed p_x, p_z hold;
        0 if the file does not record it: the filter then keeps p constant)."""
        return float(self.meta.get("ref_speed", 0.0))

    def spin_filter_settings(self) -> dict[str, float]:
        """The spin filter's physical settings this model records (``meta["spin"]``: k_magnus, friction,
        tangential_restitution of the table); {} for a model without them (the filter's defaults)."""
        return {
            k: float(v)
            for k, v in self.meta.get("spin", {}).items()
            if k in ("k_magnus", "friction", "tangential_restitution")
        }

    def save(self, path: str | Path) -> Path:
        """Write the versioned model file (npz); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {
            "format": np.array(MODEL_FORMAT),
            "version": np.array(MODEL_VERSION),
            "fixed": self.fixed.as_array(),
            "poly": np.asarray(self.poly, dtype=float),
            "virtual_plane_x": np.array(float(self.virtual_plane_x)),
            "meta": np.array(json.dumps(self.meta)),
            "has_maps": np.array(self.maps is not None),
        }
        if self.param_lo is not None and self.param_hi is not None:
            arrays["param_lo"] = np.asarray(self.param_lo, dtype=float)
            arrays["param_hi"] = np.asarray(self.param_hi, dtype=float)
        if self.maps is not None:
            for name, m in self.maps.items():
                arrays[f"{name}/n_layers"] = np.array(len(m.weights))
                for i, (w, b) in enumerate(zip(m.weights, m.biases)):
                    arrays[f"{name}/W{i}"] = np.asarray(w, dtype=float)
                    arrays[f"{name}/b{i}"] = np.asarray(b, dtype=float)
                for k in ("in_mean", "in_std", "out_mean", "out_std"):
                    arrays[f"{name}/{k}"] = np.asarray(getattr(m, k), dtype=float)
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
        return path


def _need(z: Any, key: str, path: Path) -> np.ndarray:
    if key not in z.files:
        raise ValueError(f"{path}: not a valid predictor model: missing entry {key!r}")
    return z[key]


def load_model(path: str | Path | None = None) -> PredictorModel:
    """Load a model file written by :meth:`PredictorModel.save` (None: the packaged default model).

    Raises FileNotFoundError for a missing file and ValueError naming the problem for a corrupt file, a
    different format or version, or arrays of the wrong shape.
    """
    path = DEFAULT_MODEL_PATH if path is None else Path(path)
    z = open_npz(path, "predictor model", MODEL_FORMAT)
    with z:
        fmt = str(_need(z, "format", path))
        if fmt != MODEL_FORMAT:
            raise ValueError(f"{path}: format {fmt!r} is not {MODEL_FORMAT!r}")
        ver = int(_need(z, "version", path))
        if ver not in READABLE_VERSIONS:
            raise ValueError(
                f"{path}: model version {ver} is not supported (this code reads versions "
                f"{', '.join(map(str, READABLE_VERSIONS))})"
            )
        fixed = np.asarray(_need(z, "fixed", path), dtype=float)
        poly = np.asarray(_need(z, "poly", path), dtype=float)
        if fixed.shape != (8,) or not np.all(np.isfinite(fixed)):
            raise ValueError(
                f"{path}: 'fixed' must be 8 finite parameters {ModelParams.NAMES}, got shape {fixed.shape}"
            )
        if poly.shape != (8,) or not np.all(np.isfinite(poly)):
            raise ValueError(f"{path}: 'poly' must be 8 finite constants {POLY_NAMES}, got shape {poly.shape}")
        vpx = float(_need(z, "virtual_plane_x", path))
        meta = json.loads(str(_need(z, "meta", path)))
        lo = np.asarray(z["param_lo"], dtype=float) if "param_lo" in z.files else None
        hi = np.asarray(z["param_hi"], dtype=float) if "param_hi" in z.files else None
        maps = None
        if bool(_need(z, "has_maps", path)):
            maps = {}
            for name, (n_in, n_out) in MAP_SPECS.items():
                n = int(_need(z, f"{name}/n_layers", path))
                ws = [np.asarray(_need(z, f"{name}/W{i}", path), dtype=float) for i in range(n)]
                bs = [np.asarray(_need(z, f"{name}/b{i}", path), dtype=float) for i in range(n)]
                stats = {
                    k: np.asarray(_need(z, f"{name}/{k}", path), dtype=float)
                    for k in ("in_mean", "in_std", "out_mean", "out_std")
                }
                prev = n_in
                for i, (w, b) in enumerate(zip(ws, bs)):
                    if w.ndim != 2 or w.shape[1] != prev or b.shape != (w.shape[0],):
                        raise ValueError(
                            f"{path}: map {name!r} layer {i} has shapes W{w.shape}, b{b.shape}; "
                            f"expected W(k, {prev}) and b(k,)"
                        )
                    prev = w.shape[0]
                if prev != n_out:
                    raise ValueError(f"{path}: map {name!r} outputs {prev} values, expected {n_out}")
                for k, v in stats.items():
                    want = n_in if k.startswith("in") else n_out
                    if v.shape != (want,) or not np.all(np.isfinite(v)) or (k.endswith("std") and np.any(v <= 0)):
                        raise ValueError(f"{path}: map {name!r} {k} must be {want} finite values (std > 0)")
                maps[name] = MLPMap(ws, bs, stats["in_mean"], stats["in_std"], stats["out_mean"], stats["out_std"])
    return PredictorModel(ModelParams.from_array(fixed), maps, poly, vpx, meta, lo, hi, file_version=ver)
