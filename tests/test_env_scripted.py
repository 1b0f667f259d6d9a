"""The stroke machinery end to end: the scripted controller returns paper serves; the short stroke window
changes no outcome compared with simulating the arm's motors for the whole swing; the 2 ms free flights change
no episode compared with 1 kHz ones."""

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.task import TaskConfig
from policies.scripted import ScriptedController

warnings.filterwarnings("ignore", category=RuntimeWarning)


@pytest.mark.parametrize("obs_mode", ["oracle", "adaptive"])  # true state; adaptive predictor
def test_scripted_controller_returns_most_paper_serves(obs_mode):
    env = gym.make("PingPong-v0", obs_mode=obs_mode, serve="paper")
    ctl = ScriptedController(env)
    outcomes = []
    for seed in range(100):
        obs, _ = env.reset(seed=1000 + seed)
        _, _, _, _, info = env.step(ctl.act(obs))
        outcomes.append(info["outcome"])
    env.close()
    rate = outcomes.count("return") / len(outcomes)
    assert rate >= 0.80, (rate, {o: outcomes.count(o) for o in set(outcomes)})


def test_zero_speed_paddle_off_the_ball_path_misses():
    env = gym.make("PingPong-v0", obs_mode="oracle")
    obs, _ = env.reset(seed=4)
    a = np.zeros(6, np.float32)
    a[2] = -1.0  # 15 cm below the ball: the blade (7.5 cm radius) cannot touch it
    _, r, _, _, info = env.step(a)
    assert not info["hit"] and info["outcome"] in ("miss", "double_bounce") and info["closest_m"] > 0.03
    assert r == info["reward_terms"]["miss_distance"] < 0
    env.close()


def test_stroke_window_matches_full_motor_simulation():
    short = gym.make("PingPong-v0", obs_mode="oracle")
    full = gym.make("PingPong-v0", obs_mode="oracle", config=dataclasses.replace(TaskConfig(), full_physics=True))
    ctl = ScriptedController(short)
    for seed in range(6):
        o1, _ = short.reset(seed=seed)
        o2, _ = full.reset(seed=seed)
        a = ctl.act(o1)
        _, _, _, _, i1 = short.step(a)
        _, _, _, _, i2 = full.step(a)
        assert i1["outcome"] == i2["outcome"] and i1["hit"] == i2["hit"]
        assert i2["physics_steps"] > 3 * i1["physics_steps"]
        if i1["hit"]:
            assert abs(i1["landing_error_m"] - i2["landing_error_m"]) < 0.05
    short.close()
    full.close()


def test_free_flights_at_2ms_give_the_episodes_of_1khz_flights():
    """incoming_dt = return_dt = 2 ms with 4 ms steps where the ball is clear of the net and the table (the
    defaults) against 1 ms steps throughout: the same decision, observation to 1e-6, the same stroke window start
    (the arm starts on the same 1 kHz grid), outcome and landing to 1e-6 m, for scripted and perturbed commands on
    paper and mixed (spinning) serves; a step beyond MAX_FREE_DT or MAX_CLEAR_DT is refused."""
    assert TaskConfig().clear_steps * TaskConfig().incoming_dt == pytest.approx(0.004)
    fine = dataclasses.replace(TaskConfig(), incoming_dt=0.001, return_dt=0.001, clear_steps=1)
    rng = np.random.default_rng(0)
    returns = 0
    for serve in ("paper", "mixed"):
        coarse_env = gym.make("PingPong-v0", serve=serve)
        fine_env = gym.make("PingPong-v0", serve=serve, config=fine)
        ctl = ScriptedController(coarse_env)
        for seed in range(12):
            o1, r1 = coarse_env.reset(seed=seed)
            o2, r2 = fine_env.reset(seed=seed)
            assert r1["decision_time"] == r2["decision_time"] and r1["serve"] == r2["serve"]
            assert np.max(np.abs(o1 - o2)) < 1e-6
            a = ctl.act(o1) if seed % 3 else np.clip(ctl.act(o1) + rng.uniform(-0.2, 0.2, 6), -1, 1).astype(np.float32)
            _, _, _, _, i1 = coarse_env.step(a)
            _, _, _, _, i2 = fine_env.step(a)
            w1, w2 = coarse_env.unwrapped.last_result.window, fine_env.unwrapped.last_result.window
            assert abs(w1[0] - w2[0]) < 1e-9 and i1["physics_steps"] == i2["physics_steps"]
            assert i1["outcome"] == i2["outcome"] and i1["hit"] == i2["hit"]
            if i1["hit"] and np.isfinite(i1["landing_error_m"]):
                assert abs(i1["landing_error_m"] - i2["landing_error_m"]) < 1e-6
            returns += i1["outcome"] == "return"
        coarse_env.close()
        fine_env.close()
    assert returns >= 4  # the comparison covers returned balls
    with pytest.raises(ValueError, match="incoming_dt must be in"):
        TaskConfig(incoming_dt=0.004)
    with pytest.raises(ValueError, match="clear_steps"):
        TaskConfig(clear_steps=3)


def test_scripted_config_rejects_unknown_drag_mode_and_empty_flight_time_range():
    from policies.scripted import ScriptedConfig

    with pytest.raises(ValueError, match="drag must be 'lob', 'always' or 'never', got 'lobs'"):
        ScriptedConfig(drag="lobs")
    with pytest.raises(ValueError, match="flight_time <= max_flight_time"):
        ScriptedConfig(flight_time=0.8, max_flight_time=0.6)


def _landing_scipy(p, v, w, aero):
    """Where a ball leaving p with velocity v and spin w comes down through z = r (the table's height for the
    ball centre): scipy's RK45 on dv/dt = -k_d |v| v + k_m (w x v) - g_eff z, dw/dt = -c w."""
    from scipy.integrate import solve_ivp

    kd, km, g, c = aero.k_d, aero.k_m, aero.g_eff, aero.spin_decay

    def f(_, s):
        vel, spin = s[3:6], s[6:9]
        return np.concatenate([vel, -kd * np.linalg.norm(vel) * vel + km * np.cross(spin, vel) - [0, 0, g], -c * spin])

    def down(_, s):
        return s[2] - 0.02

    down.terminal, down.direction = True, -1
    sol = solve_ivp(f, (0.0, 3.0), np.concatenate([p, v, w]), events=down, rtol=1e-10, atol=1e-12)
    return sol.y_events[0][0][:2]


def _stroke_landing(u, tr, pitch: float, yaw: float, speed: float) -> np.ndarray:
    """Where the true incoming ball ``tr`` (the env's estimate in oracle mode), met by the stroke (pitch, yaw [rad],
    paddle speed [m/s]), comes down: the world's rubber model (pingpong_env.world.bounce.rebound with the paddle's
    speed-dependent parameters), then the flight by scipy (:func:`_landing_scipy`)."""
    from pingpong_env.observations import face_normal
    from pingpong_env.world.bounce import rebound

    n = face_normal(pitch, yaw)
    vn = float((tr.hit_vel - speed * n) @ n)
    v_out, w_out = rebound(tr.hit_vel, tr.hit_spin, n, u.config.paddle.rebound_params(vn), 0.02, surface_vel=speed * n)
    return _landing_scipy(tr.hit_pos, v_out, w_out, u.config.world.aero)


@pytest.mark.parametrize("serve", ["topspin", "backspin", "sidespin"])
def test_spin_aware_stroke_lands_on_the_target_through_an_independent_flight(serve):
    """The stroke the controller solves (face and paddle speed through the rubber model) sends the true incoming
    ball, with its true spin, to the target: the rebound's outgoing state flown by scipy lands within 2 cm."""
    env = gym.make("PingPong-v0", obs_mode="oracle", serve=serve)
    ctl = ScriptedController(env)
    u = env.unwrapped
    for seed in range(4):
        _, info = env.reset(seed=seed)
        tr = u.estimate
        land = _stroke_landing(u, tr, *ctl.stroke(tr.hit_pos, tr.hit_vel, tr.hit_spin, info["target"]))
        assert np.linalg.norm(land - info["target"]) < 0.02, (seed, land, info["target"])
    env.close()


def test_the_controllers_rubber_is_the_worlds_paddle_rebound():
    """The controller's plain-float rubber (its aiming's inner loop) gives the world's paddle rebound
    (pingpong_env.world.bounce.rebound on the moving face, the paddle's restitution law) to 1e-12 over slipping
    and gripping impacts, slow and fast paddles."""
    from pingpong_env.observations import face_normal
    from pingpong_env.world.bounce import rebound

    env = gym.make("PingPong-v0")
    ctl = ScriptedController(env)
    paddle = env.unwrapped.config.paddle
    rng = np.random.default_rng(3)
    for _ in range(300):
        v_in = rng.uniform([2.0, -2.0, -3.0], [9.0, 2.0, 3.0])
        w_in = rng.uniform(-600.0, 600.0, 3)
        x = np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(0.0, 8.0)])
        n = face_normal(x[0], x[1])
        u = x[2] * n
        v_ref, w_ref = rebound(v_in, w_in, n, paddle.rebound_params(float((v_in - u) @ n)), 0.02, surface_vel=u)
        v, w = ctl.rebound(v_in, w_in, x)
        assert np.allclose(v, v_ref, rtol=0, atol=1e-12) and np.allclose(w, w_ref, rtol=1e-12, atol=1e-9)
    env.close()


def test_a_fast_ball_to_a_near_target_is_met_with_the_paddle_still_and_lands_on_it():
    """Topspin serves (fast, ~8 m/s at the hit plane) to targets 30-50 cm behind the net: a stroke would need
    the paddle moving back, which a command cannot ask (speed >= 0; before, the negative speed was executed as 0 and
    the ball landed up to 70 cm long). The controller's stroke keeps a speed >= 0, the paddle still where it must,
    and the rebound flown by scipy lands within 2 cm of the target."""
    env = gym.make("PingPong-v0", obs_mode="oracle", serve="topspin")
    ctl = ScriptedController(env)
    u = env.unwrapped
    still = 0
    for seed, target in enumerate([(-0.3, 0.2), (-0.35, -0.3), (-0.5, 0.0), (-0.3, -0.1), (-0.4, 0.4), (-0.3, 0.0)]):
        env.reset(seed=seed, options={"target": target})
        tr = u.estimate
        pitch, yaw, speed = ctl.stroke(tr.hit_pos, tr.hit_vel, tr.hit_spin, target)
        assert speed >= 0.0
        still += speed == 0.0
        land = _stroke_landing(u, tr, pitch, yaw, speed)
        assert np.linalg.norm(land - np.array(target)) < 0.02, (seed, land, target, speed)
    assert still >= 2
    env.close()


def test_spin_aware_controller_returns_spin_serves_the_spin_free_one_cannot():
    """With the true hit state and spin (oracle), 30 serves of each spin preset: the spin-aware controller returns
    most of them; the spin-free mirror law (the controller before spin entered the task) returns far fewer."""
    from policies.scripted import ScriptedConfig

    for serve in ("topspin", "backspin", "sidespin"):
        env = gym.make("PingPong-v0", obs_mode="oracle", serve=serve)
        aware, free = ScriptedController(env), ScriptedController(env, ScriptedConfig(spin_aware=False))
        rates = {}
        for name, ctl in (("aware", aware), ("free", free)):
            n = 0
            for seed in range(30):
                obs, _ = env.reset(seed=seed)
                n += env.step(ctl.act(obs))[4]["outcome"] == "return"
            rates[name] = n / 30
        env.close()
        assert rates["aware"] >= 0.6 and rates["aware"] >= rates["free"] + 0.3, (serve, rates)


def test_strokes_within_the_arms_limits_land_nearer_their_targets():
    """within_limits picks the shortest flight whose swing the planner does not slow down: on 30 backspin serves
    (they need a fast lifting stroke) with the true state, fewer strokes are speed-clipped and the returned balls
    land nearer their targets than with the shortest clearing flight alone."""
    from policies.scripted import ScriptedConfig

    env = gym.make("PingPong-v0", obs_mode="oracle", serve="backspin")
    stats = {}
    for within in (True, False):
        ctl = ScriptedController(env, ScriptedConfig(within_limits=within))
        clipped, errs = 0, []
        for seed in range(30):
            obs, _ = env.reset(seed=seed)
            info = env.step(ctl.act(obs))[4]
            clipped += "speed" in info["stroke_clip_reasons"]
            if info["outcome"] == "return":
                errs.append(info["landing_error_m"])
        stats[within] = (clipped, float(np.mean(errs)))
    env.close()
    assert stats[True][0] < stats[False][0] and stats[True][1] < 0.7 * stats[False][1], stats


@pytest.mark.parametrize("serve,seed", [("sidespin", 16), ("backspin", 6), ("backspin", 12)])
def test_a_stroke_the_arm_cannot_swing_as_fast_is_aimed_at_the_speed_it_gives(serve, seed):
    """Oracle serves for which no flight time's stroke is within the arm's speed: the controller aims with the
    paddle speed the stroke planner gives (it is not slowed again) and lands, flown by scipy, within 5 cm (the miss
    the controller accepts of an aim at that speed) of an aim between the target and the net at the target's y; the
    shortest clearing stroke asked at full speed and slowed by the planner (``within_limits=False``) falls shorter,
    nearer the net."""
    from pingpong_env.observations import face_normal
    from pingpong_env.world.bounce import rebound
    from policies.scripted import ScriptedConfig

    env = gym.make("PingPong-v0", obs_mode="oracle", serve=serve)
    u = env.unwrapped
    landings = {}
    for within in (True, False):
        ctl = ScriptedController(env, ScriptedConfig(within_limits=within))
        _, info = env.reset(seed=seed)
        tr = u.estimate
        dt = tr.hit_t - u.decision_time
        x = np.array(ctl.stroke(tr.hit_pos, tr.hit_vel, tr.hit_spin, info["target"], dt))
        s = ctl._swing_speed(tr.hit_pos, dt, x)  # what the planner executes
        if within:
            assert s >= x[2] - 0.05, (x, s)
        else:
            assert s < x[2] - 0.3, (x, s)  # a real fallback case: the full-speed stroke is slowed
        n = face_normal(x[0], x[1])
        vn = float((tr.hit_vel - s * n) @ n)
        v, w = rebound(tr.hit_vel, tr.hit_spin, n, u.config.paddle.rebound_params(vn), 0.02, surface_vel=s * n)
        landings[within] = _landing_scipy(tr.hit_pos, v, w, u.config.world.aero)
    target = np.asarray(info["target"])
    land = landings[True]
    assert abs(land[1] - target[1]) < 0.05 and target[0] - 0.05 < land[0] < ScriptedController.SHORT_X + 0.05, land
    assert landings[False][0] > land[0] + 0.1, landings
    obs, _ = env.reset(seed=seed)
    assert env.step(ScriptedController(env).act(obs))[4]["outcome"] == "return"
    env.close()


def test_without_an_estimate_the_replanning_controller_holds_the_arm_and_the_one_step_one_guesses():
    """A first decision without a hit estimate (mixed serves the predictor cannot place yet): in the re-planning env
    the command keeps the paddle near its ready pose at speed 0 (a later decision acts on the estimate); in the
    one-step env it is the nominal stroke (zero action)."""
    from pingpong_env.observations import PRED_OFFSET, PRED_SCALE

    env = gym.make("PingPongReplan-v0", serve="mixed")
    c = ScriptedController(env)
    one = ScriptedController(gym.make("PingPong-v0", serve="mixed"))
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        if obs[9] * PRED_SCALE[9] + PRED_OFFSET[9] < 0.5:
            break
    else:
        pytest.fail("no mixed serve without an estimate at the first decision in 200 seeds")
    env.step(c.act(obs))
    u = env.unwrapped
    p_ready, _ = u.task.kin.fk(u.task.kin.home)
    plan = u._plan
    assert plan.speed == 0.0 and np.linalg.norm(plan.contact_pos - p_ready) < 0.2
    assert np.max(np.abs(u.arm_state()[1])) < 1.0  # creeping, not swinging
    np.testing.assert_array_equal(one.act(obs[:18]), np.zeros(6))
    env.close()


def test_an_evaluation_counts_its_failures_by_the_executed_strokes_clip_reasons(tmp_path):
    """mixed seed 66 crosses the hit plane 1.52 m to the side, beyond the +-0.80 m rail and the arm's reach: the
    true-state controller's stroke is clipped to the nearest pose (``ik``) and misses; its neighbours are returned
    with strokes executed as asked. The evaluation's summary, its printout and its CSV say so."""
    from agents.evaluation import evaluate, format_summary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        summary, res = evaluate(
            policy="scripted",
            env_id="PingPong-v0",
            obs_mode="oracle",
            serve="mixed",
            episodes=3,
            seed=65,
            csv_path=tmp_path / "episodes.csv",
        )
        env = gym.make("PingPong-v0", obs_mode="oracle", serve="mixed").unwrapped
        env.reset(seed=66)
        y_cross = float(env.episode.truth.hit_pos[1])
        env.close()
    assert abs(y_cross) > 1.5
    assert [(r["seed"], r["outcome"], r["stroke_clip_reasons"]) for r in res.records] == [
        (65, "return", ""),
        (66, "miss", "ik+joint_limit"),
        (67, "return", ""),
    ]
    assert summary["failure_reasons"] == {"miss": {"ik+joint_limit": 1}}
    assert "miss: ik+joint_limit 1" in format_summary(summary)
    import csv

    rows = list(csv.DictReader(open(summary["csv"])))
    assert [r["stroke_clip_reasons"] for r in rows] == ["", "ik+joint_limit", ""]


class PublicOnly:
    """The environment as a policy may see it: any attribute whose name starts with an underscore raises
    AttributeError (also on ``unwrapped``, which is this view again)."""

    def __init__(self, env):
        self._env = env.unwrapped

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(f"a policy read the private attribute {name!r} of the environment")
        return getattr(self._env, name)

    @property
    def unwrapped(self):
        return self


def test_the_view_refuses_private_attributes():
    env = gym.make("PingPong-v0", obs_mode="oracle")
    view = PublicOnly(env)
    env.reset(seed=0)
    assert view.episode is env.unwrapped.episode and view.unwrapped is view
    with pytest.raises(AttributeError, match="_episode"):
        view._episode  # noqa: B018
    env.close()


@pytest.mark.parametrize(
    "env_id, obs_mode", [("PingPong-v0", "oracle"), ("PingPong-v0", "raw"), ("PingPongReplan-v0", "adaptive")]
)
def test_the_scripted_controller_uses_the_public_api_only(env_id, obs_mode):
    """The controller built on a view of the environment without its private attributes acts as the one built on
    the environment itself, decision by decision (raw mode: its own predictor fed from ``env.episode``; a
    re-planning env: its plan and arm state)."""
    env = gym.make(env_id, obs_mode=obs_mode, serve="mixed", **({"replan": {"every": 4}} if "Replan" in env_id else {}))
    public, direct = ScriptedController(PublicOnly(env)), ScriptedController(env)
    decisions = 0
    for seed in range(2):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            a = public.act(obs)
            np.testing.assert_array_equal(a, direct.act(obs))
            obs, _, done, _, _ = env.step(a)
            decisions += 1
    env.close()
    assert decisions >= (4 if "Replan" in env_id else 2)
