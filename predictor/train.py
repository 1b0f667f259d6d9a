"""Learning the parameters (section 4): identify every recorded trajectory, then train the three neural maps.

``fit_model(trajectories)`` takes an iterable of (t (n,), pos (n, 3)) camera recordings (world frame), runs
:func:`predictor.identify.identify` on each, drops failed and outlying identifications, and trains (torch,
imported here only) the maps (S_v, V_v) -> (p_x, p_z, q_z), V_r- -> (eta_x, eta_z), V_r+ -> (p_x2, p_z2,
q_z2) with a seeded held-out split, early stopping and a tqdm progress bar. The fixed parameters are the
medians of the identified ones; the [14] baseline's constants (K_m, g, K_r, b) are fitted to the same
identified states. The result is a :class:`predictor.model.PredictorModel` (numpy maps, no torch needed later).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .flight import ModelParams
from .identify import Identified, SmootherConfig, identify, identify_true
from .model import MAP_SPECS, MLPMap, PredictorModel


@dataclass
class TrainConfig:
    """Map training: hidden layer sizes, Adam learning rate, epochs cap, early-stopping patience [epochs],
    validation fraction, batch size, seed."""

    hidden: tuple[int, ...] = (32,)
    lr: float = 3e-3
    max_epochs: int = 1500
    patience: int = 100
    val_fraction: float = 0.2
    batch_size: int = 128
    seed: int = 0
    weight_decay: float = 1e-5

    def __post_init__(self) -> None:
        if not 0.05 <= self.val_fraction <= 0.5:
            raise ValueError(f"val_fraction must be in [0.05, 0.5], got {self.val_fraction}")
        if self.max_epochs < 1 or self.patience < 1:
            raise ValueError("max_epochs and patience must be >= 1")


def identify_all(
    trajectories: Iterable[tuple[np.ndarray, np.ndarray]],
    virtual_plane_x: float,
    hit_plane_x: float,
    smoother: SmootherConfig | None = None,
    progress: bool = False,
) -> list[Identified]:
    """Identify each (t, pos) recording; failed ones come back with ok=False and a reason."""
    items = list(trajectories)
    it = items
    if progress:
        from tqdm import tqdm

        it = tqdm(items, desc="identify", unit="traj")
    return [identify(t, p, virtual_plane_x, hit_plane_x, smoother) for t, p in it]


def identify_dataset_true(
    ds, progress: bool = False, smoother: SmootherConfig | None = None, k_magnus: float | None = None
) -> list[Identified]:
    """:func:`predictor.identify.identify_true` on every trajectory of a simulated dataset
    (:class:`predictor.data.Dataset`); with ``k_magnus`` the true spin's Magnus force is taken out of the fits."""
    it = range(len(ds))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="identify (true states)", unit="traj")
    out = []
    for i in it:
        rec = ds[i]
        out.append(
            identify_true(
                rec.true_t,
                rec.true_pos,
                rec.events,
                cfg=smoother,
                true_spin=rec.true_spin if k_magnus is not None else None,
                k_magnus=k_magnus,
            )
        )
    return out


def inliers(P: np.ndarray, k: float = 6.0, columns: list[int] | None = None) -> np.ndarray:
    """A mask of the rows of P (n, m) whose every column (of ``columns``; default all) lies within k scaled MADs
    (1.4826 MAD, the sd of a normal) of the median."""
    Q = P if columns is None else P[:, columns]
    med = np.median(Q, axis=0)
    mad = 1.4826 * np.median(np.abs(Q - med), axis=0) + 1e-9
    return np.all(np.abs(Q - med) <= k * mad, axis=1)


def fit_poly_constants(ids: list[Identified]) -> np.ndarray:
    """[14]'s constants from identified states: (K_m, g) by least squares on the mean acceleration between the
    virtual plane and the bounce; rebound K_r, b by per-axis linear regression of V_r+ on V_r-."""
    rows, rhs = [], []
    for r in ids:
        T = r.t_r - r.t_v
        if not T > 0.02:
            continue
        m = 0.5 * (np.linalg.norm(r.V_v) * r.V_v + np.linalg.norm(r.V_r_in) * r.V_r_in)  # mean |v| v
        a = (r.V_r_in - r.V_v) / T  # = -K_m |v| v - g e_z
        for k in range(3):
            rows.append([-m[k], -1.0 if k == 2 else 0.0])
            rhs.append(a[k])
    (km, g), *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    vin = np.array([r.V_r_in for r in ids])
    vout = np.array([r.V_r_out for r in ids])
    K, b = np.zeros(3), np.zeros(3)
    for k in range(3):
        A = np.stack([vin[:, k], np.ones(len(vin))], axis=1)
        (K[k], b[k]), *_ = np.linalg.lstsq(A, vout[:, k], rcond=None)
    return np.array([km, g, *K, *b])


def map_datasets(ids: list[Identified]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The (input, target) pairs of the three maps (section 4)."""
    P = np.array([r.params for r in ids])
    X1 = np.array([[r.S_v[1], r.S_v[2], *r.V_v] for r in ids])
    X2 = np.array([r.V_r_in for r in ids])
    X3 = np.array([r.V_r_out for r in ids])
    return {"flight": (X1, P[:, 0:3]), "bounce": (X2, P[:, 6:8]), "after": (X3, P[:, 3:6])}


def train_map(
    X: np.ndarray, Y: np.ndarray, cfg: TrainConfig, name: str = "map", progress: bool = True
) -> tuple[MLPMap, dict]:
    """Train one tanh MLP on (X, Y) with a held-out split and early stopping; returns the numpy map and stats."""
    import torch
    from tqdm import tqdm

    rng = np.random.default_rng(cfg.seed)
    n = len(X)
    idx = rng.permutation(n)
    n_val = max(1, int(round(cfg.val_fraction * n)))
    vi, ti = idx[:n_val], idx[n_val:]
    mu_x, sd_x = X[ti].mean(0), X[ti].std(0) + 1e-9
    mu_y, sd_y = Y[ti].mean(0), Y[ti].std(0) + 1e-9
    Xn = torch.tensor((X - mu_x) / sd_x, dtype=torch.float32)
    Yn = torch.tensor((Y - mu_y) / sd_y, dtype=torch.float32)
    torch.manual_seed(cfg.seed)
    layers: list = []
    prev = X.shape[1]
    for h in cfg.hidden:
        layers += [torch.nn.Linear(prev, h), torch.nn.Tanh()]
        prev = h
    layers.append(torch.nn.Linear(prev, Y.shape[1]))
    net = torch.nn.Sequential(*layers)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    gen = torch.Generator().manual_seed(cfg.seed)
    tX, tY, vX, vY = Xn[ti], Yn[ti], Xn[vi], Yn[vi]
    best, best_state, best_epoch, wait = float("inf"), None, 0, 0
    bar = tqdm(range(cfg.max_epochs), desc=f"train {name}", unit="epoch", disable=not progress, leave=False)
    for epoch in bar:
        net.train()
        perm = torch.randperm(len(tX), generator=gen)
        for s in range(0, len(tX), cfg.batch_size):
            b = perm[s : s + cfg.batch_size]
            opt.zero_grad()
            loss = torch.mean((net(tX[b]) - tY[b]) ** 2)
            loss.backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            val = float(torch.mean((net(vX) - vY) ** 2))
        if val < best - 1e-6:
            best, best_epoch, wait = val, epoch, 0
            best_state = [p.detach().clone() for p in net.parameters()]
        else:
            wait += 1
        bar.set_postfix(val=f"{val:.4f}", best=f"{best:.4f}")
        if wait >= cfg.patience:
            break
    bar.close()
    with torch.no_grad():
        for p, b in zip(net.parameters(), best_state):
            p.copy_(b)
        train_mse = float(torch.mean((net(tX) - tY) ** 2))
    lin = [m for m in net if isinstance(m, torch.nn.Linear)]
    ws = [m.weight.detach().double().numpy().copy() for m in lin]
    bs = [m.bias.detach().double().numpy().copy() for m in lin]
    mp = MLPMap(ws, bs, mu_x, sd_x, mu_y, sd_y)
    # baseline: how much of the target variance the map explains on the held-out split
    val_rmse = np.sqrt(np.mean((mp(X[vi]) - Y[vi]) ** 2, axis=0))
    stats = {
        "n_train": int(len(ti)),
        "n_val": int(n_val),
        "best_epoch": int(best_epoch),
        "val_mse_norm": best,
        "train_mse_norm": train_mse,
        "val_rmse": val_rmse.tolist(),
        "target_std": Y[vi].std(0).tolist(),
    }
    return mp, stats


def fit_model(
    trajectories: Iterable[tuple[np.ndarray, np.ndarray]],
    virtual_plane_x: float,
    hit_plane_x: float,
    cfg: TrainConfig | None = None,
    smoother: SmootherConfig | None = None,
    progress: bool = True,
    meta: dict | None = None,
) -> tuple[PredictorModel, dict]:
    """Identify, train the three maps, and assemble the model; returns (model, report)."""
    ids_all = identify_all(trajectories, virtual_plane_x, hit_plane_x, smoother, progress)
    return fit_identified(ids_all, virtual_plane_x, cfg, progress, meta)


def fit_identified(
    ids_all: list[Identified],
    virtual_plane_x: float,
    cfg: TrainConfig | None = None,
    progress: bool = True,
    meta: dict | None = None,
    inlier_columns: list[int] | None = None,
    baseline: list[Identified] | None = None,
) -> tuple[PredictorModel, dict]:
    """Train the maps and assemble the model from identified trajectories (:func:`identify_all` or
    :func:`predictor.identify.identify_true`); returns (model, report). ``inlier_columns``: the parameters the
    outlier test looks at (default all; spinning balls' eta_x follows their spin, not their state, and is left
    out for them). ``baseline``: the identified trajectories that the fixed parameters (their median) and [14]'s
    constants come from (default ``ids_all``). Neither the paper's fixed model nor [14] knows spin: give them the
    spin-free balls identified with their effective flight (the topspin a spin-free ball picks up at the bounce
    bends its flight after it: q_z2 -11.8 m/s^2 effective against -9.8 without the Magnus part), while the maps learn
    the Magnus-free targets that the spin-aware predictor needs."""
    cfg = cfg or TrainConfig()
    ok = [r for r in ids_all if r.ok and np.all(np.isfinite(r.params))]
    if len(ok) < 20:
        reasons = sorted({r.reason for r in ids_all if not r.ok})
        raise ValueError(
            f"only {len(ok)} of {len(ids_all)} trajectories could be identified (need >= 20); reasons: {reasons}"
        )
    P = np.array([r.params for r in ok])
    keep = inliers(P, columns=inlier_columns)
    ids = [r for r, k in zip(ok, keep) if k]
    P = P[keep]
    base = ids
    if baseline is not None:
        okb = [r for r in baseline if r.ok and np.all(np.isfinite(r.params))]
        if len(okb) < 20:
            raise ValueError(f"only {len(okb)} baseline trajectories could be identified (need >= 20)")
        Pb = np.array([r.params for r in okb])
        base = [r for r, k in zip(okb, inliers(Pb)) if k]
    fixed = ModelParams.from_array(np.median([r.params for r in base], axis=0))
    poly = fit_poly_constants(base)
    maps, stats = {}, {}
    for name, (X, Y) in map_datasets(ids).items():
        assert X.shape[1] == MAP_SPECS[name][0] and Y.shape[1] == MAP_SPECS[name][1]
        maps[name], stats[name] = train_map(X, Y, cfg, name, progress)
    lo, hi = np.percentile(P, 0.5, axis=0), np.percentile(P, 99.5, axis=0)
    rb = np.array([r.resid_before_mm for r in ids])
    ra = np.array([r.resid_after_mm for r in ids])
    report = {
        "n_trajectories": len(ids_all),
        "n_identified": len(ok),
        "n_used": len(ids),
        "failed_reasons": sorted({r.reason for r in ids_all if not r.ok}),
        "fixed_params": fixed.as_dict(),
        "param_median": np.median(P, 0).tolist(),
        "param_std": P.std(0).tolist(),
        "resid_before_mm": {"median": float(np.median(rb)), "p95": float(np.percentile(rb, 95))},
        "resid_after_mm": {"median": float(np.median(ra)), "p95": float(np.percentile(ra, 95))},
        "poly": poly.tolist(),
        "maps": stats,
    }
    # the speed at which the fixed p_x, p_z hold: the filter scales p by |v|/ref_speed (FilterConfig.speed_drag)
    ref_speed = float(np.median([np.linalg.norm(r.V_v) for r in ids]))
    report["ref_speed"] = ref_speed
    model = PredictorModel(
        fixed,
        maps,
        poly,
        float(virtual_plane_x),
        dict(meta or {}, ref_speed=ref_speed, train=report, train_config=vars(cfg) | {"hidden": list(cfg.hidden)}),
        lo,
        hi,
    )
    return model, report
