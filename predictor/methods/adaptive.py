"""The adaptive predictor with spin: the paper's method (maps, discrete filter, closed-form bounce and hit), extended
so that the frames adapt the parameters and reveal the spin (:mod:`predictor.filters.spin`), and the bounce and the
flight after it follow that spin (:mod:`predictor.spin`).

Per frame: the extended Kalman filter folds the frame in (position, velocity, Magnus rate, drag offset); once
``min_frames`` frames are in, the estimate is traced to the virtual plane and the three maps give the flight's
(p, q) before and after the bounce and eta_z (section 4 steps 1-5, one Jacobi step per frame as in
:class:`predictor.methods.paper.ModelPredictor`); the filter's drag offset adds to the maps' p. At the bounce the
corkscrew spin (about the direction of flight) kicks the ball sideways, and the flight before it hardly shows that
spin: both of its priors go on through the rebound as two filters, weighed by the frames after it
(:meth:`SpinPredictor.corkscrew_weights`).

:meth:`SpinPredictor.predict`: the bounce is where the extended closed form reaches the table (eq (24) with the
Magnus part, :func:`predictor.spin.collision_time_spin`); the rebound is :func:`predictor.spin.table_rebound`
driven by the estimated spin (normal part eta_z from the maps, tangential from the table's friction and tangential
restitution); the hit is where the flight after it, with the rebound's spin, crosses the hit plane. The
prediction carries the spin estimate and its standard deviation per world axis; components the flight does not
reveal (the spin about the direction of flight, which bends nothing) have a NaN standard deviation.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import BALL_RADIUS, FLOOR_Z
from ..filters.kalman import BallFilter, FilterConfig
from ..filters.spin import SpinFilter, SpinFilterConfig
from ..flight import (
    BOUNCE_EDGE_MARGIN,
    ModelParams,
    collision_time_scalar,
    contact_now,
    crossing_time_x_scalar,
    over_table,
    propagate_scalar,
)
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction
from ..model import PredictorModel
from ..spin import MagnusTerms, collision_time_spin, crossing_time_spin, propagate_spin_scalar, table_rebound
from .base import NO_BOUNCE_REASON, ModelBasedPredictor, off_table_reason, stacked_map_step


class SpinPredictor(ModelBasedPredictor):
    """Method ``adaptive``: ``update(t, xyz)`` / ``predict()`` / ``reset()`` (see the module docstring).

    model: the fitted model (maps, fixed parameters, spin settings); adaptive: query the maps (False: the model's
    fixed parameters, with the filter's spin and drag adaptation still on); hit_plane_x [m]; filter_config: the
    spin filter's settings (None: the model's own); min_frames: frames before the first prediction; branch: carry
    the corkscrew decision not taken at the bounce on as a second filter (False: the filter's decision alone).
    """

    def __init__(
        self,
        model: PredictorModel,
        adaptive: bool = True,
        hit_plane_x: float = DEFAULT_HIT_PLANE_X,
        filter_config: SpinFilterConfig | None = None,
        min_frames: int = 5,
        branch: bool = True,
    ) -> None:
        self._init_model(model, adaptive, hit_plane_x, min_frames)
        self.branch = bool(branch)
        cfg = filter_config or SpinFilterConfig(**model.spin_filter_settings())
        self.filter = SpinFilter(cfg)
        # and the paper's per-axis filter, spin- and offset-free: a ball without spin is tracked best by the model
        # without spin (a spin left free only adds its estimation noise); the frames weigh the models
        self.ball = BallFilter(
            model.fixed,
            FilterConfig(
                meas_sigma=cfg.meas_sigma,
                accel_psd=cfg.accel_psd,
                gate_chi2=cfg.gate_chi2,
                max_outliers=cfg.max_outliers,
            ),
        )
        self.reset()

    def reset(self) -> None:
        self._pl = self.model.fixed.as_array().tolist()
        self._apply()
        self.filter.reset()
        self.filter.set_drag_ref(self.model.ref_speed)
        self.ball.reset()
        self.ball.set_drag_ref(self.model.ref_speed)
        self._reset_frames()
        self._guess_tc, self._guess_from = math.nan, 0.0
        self._guess_hit = math.nan  # the last prediction's hit time [s]: the next one's root search starts there
        self._weights = None
        self._cached: tuple | None = None
        # the corkscrew decision the filter did not take at the bounce, carried on as a second branch:
        # (filter, log prior odds of the filter's decision against it, of the branch's, the log-likelihood at the split)
        self._branch: tuple[SpinFilter, float, float, float] | None = None

    def observe_spin(self, axis, spin: float, sd: float = 1.0) -> None:
        """Fold in a known spin component: the spin along the unit vector ``axis`` (world frame) is ``spin`` +- ``sd``
        [rad/s] (a launcher's set spin, a vision system's spin reading, or an oracle in an evaluation), as a Kalman
        measurement of the filter's Magnus rate, so the components correlated with it move too. Call it after the
        frames it should join; a frame fed later is folded in on top."""
        u = np.asarray(axis, float).reshape(3)
        n = float(np.linalg.norm(u))
        if not (math.isfinite(n) and n > 0.0 and math.isfinite(float(spin)) and math.isfinite(float(sd)) and sd > 0):
            raise ValueError(
                f"observe_spin needs a finite nonzero axis, a finite spin and a finite sd > 0 [rad/s], "
                f"got {axis!r}, {spin!r}, {sd!r}"
            )
        if self.filter.t is None:
            raise ValueError("observe_spin needs the ball's frames first (no frame fed since reset)")
        for f in (self.filter,) if self._branch is None else (self.filter, self._branch[0]):
            f.observe_spin(u, spin, sd)
        self._weights = None

    def _apply(self) -> None:
        pl = self._pl
        self.filter.set_params((pl[0], pl[1], pl[2]), (pl[3], pl[4], pl[5]), pl[7])
        self.ball.set_param_list(pl)

    def update(self, t: float, xyz) -> None:
        """Feed one frame (t [s] strictly increasing, xyz [m]; NaN/inf -> dropped frame)."""
        t, z = self._accept(t, xyz)
        if z is None:
            return
        self.ball.update(t, z)
        f = self.filter
        # a frame that may hold the bounce (the filter looks for one below BALL_RADIUS + 0.05 m): keep the filter as
        # it was, to branch on the corkscrew decision
        snap = None
        if self.branch and not f.bounced and f.along_axis is not None and not f.shape_prior:
            dt = t - f.t
            if f.x[2] + f.x[5] * dt - 10.0 * dt * dt < BALL_RADIUS + 0.1:
                snap = f.copy()
        ok = f.update(t, z)
        if self._branch is not None:
            self._branch[0].update(t, z)
        elif snap is not None and f.bounced:
            self._split(snap, t, z)
        self._weights = None
        if ok and self.adaptive and self.filter.n_frames >= self.min_frames and not self.filter.bounced:
            self._adapt()

    def _split(self, snap: SpinFilter, t: float, z: tuple[float, float, float]) -> None:
        """The filter bounced in this frame with the corkscrew model its odds decided
        (:meth:`SpinFilter.corkscrew_log_odds`): the other model goes on as a branch from ``snap`` (the filter before
        the frame). At the rebound the corkscrew spin, which the flight before the bounce hardly shows, kicks the ball
        sideways; the frames after it weigh the two (a Gaussian sum over the corkscrew's two priors, the exact
        posterior of the nested models, where a single decision at the bounce is wrong for every ball it misjudges)."""
        lo = snap.corkscrew_log_odds()
        narrow = lo > 0.0
        snap.corkscrew = "wide" if narrow else "narrow"
        base = snap.loglik + snap.loglik_gated
        snap.update(t, z)  # (a branch that saw no bounce in this frame goes on; it mixes in once it has bounced)
        self._branch = (snap, lo if narrow else 0.0, 0.0 if narrow else lo, base)

    def _branch_weights(self) -> tuple[float, float] | None:
        """After a bounce, the posterior weights of (the filter, its corkscrew branch): prior odds at the split
        times the likelihood of the frames since (gated frames included); None without a branch."""
        if self._branch is None:
            return None
        g, lp_f, lp_g, base = self._branch
        f = self.filter
        a = lp_f + f.loglik + f.loglik_gated - base
        b = lp_g + g.loglik + g.loglik_gated - base
        top = max(a, b)
        wa, wb = math.exp(a - top), math.exp(b - top)
        return wa / (wa + wb), wb / (wa + wb)

    def corkscrew_weights(self) -> dict[str, float] | None:
        """After the bounce, the posterior probabilities {"narrow": .., "wide": ..} of the corkscrew spin's two
        priors (the filter and its branch, :meth:`_split`); None before the bounce or without a branch."""
        bw = self._branch_weights()
        if bw is None:
            return None
        branch_narrow = self._branch[0].corkscrew == "narrow"
        return {"narrow": bw[1], "wide": bw[0]} if branch_narrow else {"narrow": bw[0], "wide": bw[1]}

    def _adapt(self) -> None:
        """One Jacobi step of section 4's steps 1-5 from the estimate traced to the virtual plane."""
        _, pos, vel, _, _ = self._state()
        cur = self._pl
        tv = crossing_time_x_scalar(pos[0], vel[0], cur[0], self.virtual_plane_x)
        if math.isnan(tv):
            return
        fb = (cur[0], cur[1], cur[2])
        sv, vv = propagate_scalar(pos, vel, fb, tv)
        vref = math.sqrt(vv[0] * vv[0] + vv[1] * vv[1] + vv[2] * vv[2])  # the maps' p hold at |V_v|
        self.filter.set_drag_ref(vref)
        self.ball.set_drag_ref(vref)
        st = self._stack
        if st is not None:
            new = stacked_map_step(st, cur, sv, vv)
            if new is None:
                return
        else:
            tc = collision_time_scalar(sv[2], vv[2], cur[1], cur[2], BALL_RADIUS)
            if math.isnan(tc):
                return
            maps = self.model.maps
            new = list(cur)
            new[0:3] = maps["flight"](np.array([sv[1], sv[2], vv[0], vv[1], vv[2]])).tolist()
            _, vin = propagate_scalar(sv, vv, tuple(new[0:3]), tc)
            new[6:8] = maps["bounce"](np.array(vin)).tolist()
            vout = [vin[0] * new[6], vin[1] * new[6], vin[2] * new[7]]
            new[3:6] = maps["after"](np.array(vout)).tolist()
        self._pl = self._clip(new)
        self._apply()

    # -- prediction -----------------------------------------------------------------------------------------
    #: each nested model of :meth:`model_weights` and its block in :meth:`predictor.filters.spin.SpinFilter.nested`
    _NESTED = (
        ("spin0", "spin"),
        ("drag0", "drag"),
        ("both0", "both"),
        ("along0", "along"),
        ("along_drag0", "along_drag"),
    )

    def model_weights(self) -> dict[str, float]:
        """Posterior probabilities of the models the frames are weighed under: "full" (this filter:
        spin and drag offset free), "spin0", "drag0", "both0" (it with the spin, the drag offset or both held at 0:
        the filter's likelihood times its Savage-Dickey Bayes factor,
        :meth:`predictor.filters.spin.SpinFilter.log_bayes_zero`), "along0", "along_drag0" (the corkscrew spin about
        the horizontal direction of flight held at 0, alone or with the drag offset:
        :meth:`predictor.filters.spin.SpinFilter.along_null`; the flight before the bounce shows it only faintly, so a
        ball without it is predicted best with it held at 0, and a ball that carries it, e.g. a ``mixed`` serve,
        with it free) and "paper" (the paper's per-axis filter without
        either: its own innovation likelihood; prior odds e^``paper_log_prior`` against each other model, equal priors
        among those). Cached until the next frame. After the filter's bounce, "full"
        alone: the rebound gives every ball spin, and only the spin filter carries it (the models that hold the
        spin at 0, and the per-axis filter, would predict the flight after the bounce without it); its two
        corkscrew branches are weighed by :meth:`corkscrew_weights`."""
        if self._weights is None and self.filter.bounced:
            self._weights = {
                "full": 1.0,
                "spin0": 0.0,
                "drag0": 0.0,
                "both0": 0.0,
                "along0": 0.0,
                "along_drag0": 0.0,
                "paper": 0.0,
            }
        if self._weights is None:
            f = self.filter
            base = f.loglik
            nb = f.nested()
            la = f.config.along_log_prior
            logp = {
                "full": base,
                "spin0": base + nb["spin"][0],
                "drag0": base + nb["drag"][0],
                "both0": base + nb["both"][0],
                "along0": base + nb["along"][0] + la,
                "along_drag0": base + nb["along_drag"][0] + la,
                "paper": self.ball.loglik + f.config.paper_log_prior,
            }
            top = max(logp.values())
            w = {k: math.exp(v - top) for k, v in logp.items()}
            tot = sum(w.values())
            self._weights = {k: v / tot for k, v in w.items()}
        return self._weights

    def p_spinning(self) -> float:
        """Posterior probability that the ball spins (the models with the spin free, :meth:`model_weights`)."""
        w = self.model_weights()
        return w["full"] + w["drag0"] + w["along0"] + w["along_drag0"]

    def spin_estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(spin [rad/s], sd [rad/s]) per world axis, the posterior mean over the models (:meth:`_state`); sd NaN
        where the flight does not reveal the component."""
        _, sd = self.filter.spin_reported()
        return np.array(self._state()[3]) / self.filter.config.k_magnus, sd

    def _state(self) -> tuple[float, list[float], list[float], list[float], float]:
        """(t, position, velocity, Magnus rate, drag offset) that predicts: the posterior mean over the models of
        :meth:`model_weights` (each model's estimate; a model without a spin or drag offset contributes 0 there).
        Most balls of a launcher set to no spin, and the paper's serves, carry none, and a spin (or a drag offset)
        left free there only adds its estimation noise."""
        f = self.filter
        w = self.model_weights()
        if self._cached is not None and self._cached[0] is w:  # the same frame: the same weights and estimates
            return self._cached[1]
        bw = self._branch_weights() if f.bounced else None
        g = self._branch[0] if bw is not None else None
        if g is not None and g.bounced:  # after the bounce: the two corkscrew branches' mixture
            if g.t == f.t:
                t0, x = f.t, bw[0] * f.x + bw[1] * g.x
            else:  # one of them gated the last frame: the more probable one alone
                t0, x = (f.t, f.x) if bw[0] >= bw[1] else (g.t, g.x)
            out = (t0, x[0:3].tolist(), x[3:6].tolist(), x[6:9].tolist(), float(x[9]))
            self._cached = (w, out)
            return out
        # each nested model's estimate is x - P[:, 6:10] c_k (SpinFilter.nested; in the entries it holds at 0 that
        # conditional mean is 0 by itself): the mixture is one product with the weighted sum of the c_k
        nb = f.nested()
        wf, C = w["full"], [0.0, 0.0, 0.0, 0.0]
        for name, block in self._NESTED:
            wk = w[name]
            if wk > 1e-9:  # (a model without an estimate, c None, has weight 0)
                cv = nb[block][1]
                wf += wk
                C = [C[0] + wk * cv[0], C[1] + wk * cv[1], C[2] + wk * cv[2], C[3] + wk * cv[3]]
        x = wf * f.x - f.P[:, 6:10] @ np.array(C)
        if w["paper"] > 1e-9:
            _, p, v = self.ball.state()
            wp = w["paper"]
            x[0:6] += (wp * p[0], wp * p[1], wp * p[2], wp * v[0], wp * v[1], wp * v[2])
        out = (f.t, x[0:3].tolist(), x[3:6].tolist(), x[6:9].tolist(), float(x[9]))
        self._cached = (w, out)
        return out

    def predict(self) -> Prediction:
        f = self.filter
        pd = dict(zip(ModelParams.NAMES, self._pl))
        if f.n_frames < self.min_frames:
            return Prediction(False, None, None, pd, f"not ready: {f.n_frames} of {self.min_frames} frames")
        w, sd = self.spin_estimate()
        t0, pos, vel, m, d = self._state()
        t0 = float(t0)
        pd["drag_offset"] = d
        pd["p_spinning"] = self.p_spinning()
        pl = self._pl
        bounce = None
        c = f.config
        if not f.bounced:
            before = (pl[0] + d, pl[1] + d, pl[2])
            guess = (
                self._guess_tc - (t0 - self._guess_from)
                if not math.isnan(self._guess_tc)
                else collision_time_scalar(pos[2], vel[2], before[1], before[2], BALL_RADIUS)
            )
            mt = MagnusTerms(vel, before[0], before[2], m)  # one launch: the bounce search and the flight to it
            tc = collision_time_spin(pos, vel, before, m, BALL_RADIUS, guess=guess, terms=mt)
            if math.isnan(tc) and contact_now(pos[2], vel[2]):
                tc = 0.0
            if math.isnan(tc):
                self._guess_tc = math.nan
                return Prediction(True, None, None, pd, NO_BOUNCE_REASON, spin=w, spin_sd=sd)
            self._guess_tc, self._guess_from = tc, t0
            pc, vin = propagate_spin_scalar(pos, vel, before, m, tc, terms=mt)
            if not over_table(pc[0], pc[1], BOUNCE_EDGE_MARGIN):
                reason = off_table_reason(pc[0], pc[1], BOUNCE_EDGE_MARGIN)
                return Prediction(True, None, None, pd, reason, spin=w, spin_sd=sd)
            km = c.k_magnus
            vout, w_out = table_rebound(
                vin, [m[0] / km, m[1] / km, m[2] / km], pl[7], c.friction, c.tangential_restitution
            )
            bounce = BouncePrediction(t0 + tc, np.array(pc), np.array(vin), np.array(vout))
            ts, ps, vs, ms = t0 + tc, pc, vout, [w_out[0] * km, w_out[1] * km, w_out[2] * km]
        else:
            ts, ps, vs, ms = t0, pos, vel, m
        after = (pl[3] + d, pl[4] + d, pl[5])
        guess = crossing_time_x_scalar(ps[0], vs[0], after[0], self.hit_plane_x)
        if not math.isnan(guess) and guess < 0.0:
            return Prediction(
                True,
                bounce,
                None,
                pd,
                f"no hit: the ball is past the hit plane x={self.hit_plane_x} m",
                spin=w,
                spin_sd=sd,
            )
        if not math.isnan(self._guess_hit) and self._guess_hit > ts:
            guess = self._guess_hit - ts
        mt = MagnusTerms(vs, after[0], after[2], ms)
        th = crossing_time_spin(ps, vs, after, ms, self.hit_plane_x, guess=guess, terms=mt)
        self._guess_hit = ts + th
        if math.isnan(th):
            return Prediction(
                True,
                bounce,
                None,
                pd,
                f"no hit: the ball does not reach the hit plane x={self.hit_plane_x} m",
                spin=w,
                spin_sd=sd,
            )
        ph, vh = propagate_spin_scalar(ps, vs, after, ms, th, terms=mt)
        if ph[2] < FLOOR_Z + BALL_RADIUS:
            return Prediction(
                True,
                bounce,
                None,
                pd,
                f"no hit: the ball reaches the floor before the hit plane x={self.hit_plane_x} m",
                spin=w,
                spin_sd=sd,
            )
        km = c.k_magnus
        hit = HitPrediction(ts + th, np.array(ph), np.array(vh), spin=np.array(ms, float) / km)
        return Prediction(True, bounce, hit, pd, "", spin=w, spin_sd=sd)

    @property
    def params(self) -> ModelParams:
        return ModelParams.from_array(self._pl)

    def state(self) -> tuple[float | None, np.ndarray, np.ndarray]:
        """Current filtered (t [s], position [m], velocity [m/s])."""
        t, p, v, _, _ = self._state()
        return t, np.array(p), np.array(v)
