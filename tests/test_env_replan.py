"""Re-planning environments (``pingpong_env.replan``): the Gymnasium API, the same physics as the one-step
environment (a constant command gives its outcome), a reference that stays continuous through every re-plan
and inside the joint limits, the predictor fed frame by frame, and bad input refused."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pingpong_env  # noqa: F401
from pingpong_env.replan import ACCEL_LIMIT, REPLAN_DECISION_X, ReplanConfig
from pingpong_env.task import DEFAULT_DECISION_X, TaskConfig
from policies.scripted import ScriptedController
from predictor import make_predictor

warnings.filterwarnings("ignore", category=RuntimeWarning)


def _play(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    n, done = 0, False
    while not done:
        obs, reward, done, truncated, info = env.step(policy(obs))
        assert not truncated
        n += 1
        if not done:
            assert reward == 0.0
    return reward, info, n


def test_api_and_spaces():
    env = gym.make("PingPongReplan-v0")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (23,)
    raw = gym.make("PingPongReplan-v0", obs_mode="raw", raw_frames=4)
    assert raw.observation_space.shape == (4 * 5 + 2 + 5,)
    env.close()
    raw.close()


def test_a_constant_command_gives_the_one_step_outcome():
    """Oracle observations (the true hit state does not change) and the scripted controller's first action held
    for the whole episode: each re-plan asks for the same contact, the quintic through the arm's current state to
    it is the same curve, and outcome and landing equal the one-step environment's on the same seeds. (Where the
    one-step planner had to clip the stroke, a re-plan from the moving arm may find another feasible one: those
    seeds are left out.)"""
    one = gym.make("PingPong-v0", obs_mode="oracle", serve="mixed")
    rep = gym.make("PingPongReplan-v0", obs_mode="oracle", serve="mixed", config={"decision_x": DEFAULT_DECISION_X})
    ctl = ScriptedController(one)
    compared = 0
    for seed in range(12):
        obs, _ = one.reset(seed=seed)
        a = ctl.act(obs)
        _, r1, _, _, i1 = one.step(a)
        if i1["stroke_clip_reasons"]:
            continue
        r2, i2, n = _play(rep, lambda o: a, seed)
        assert i2["replan_reasons"] == []
        assert n > 10  # it did re-plan, many times
        assert i2["outcome"] == i1["outcome"] and i2["hit"] == i1["hit"]
        if i1["hit"] and i1["landing"] is not None:
            np.testing.assert_allclose(i2["landing"], i1["landing"], atol=2e-3)
            compared += 1
        assert r2 == pytest.approx(r1, abs=0.02)
    assert compared >= 4
    one.close()
    rep.close()


def test_the_first_decisions_prediction_errors_are_the_one_step_envs():
    """Same seed, same frames by the decision time, same predictor: the re-planning env's first-decision errors
    equal the one-step env's; its last decision's hit-point error is smaller (more frames, nearer the contact)."""
    one = gym.make("PingPong-v0", serve="topspin")
    rep = gym.make("PingPongReplan-v0", serve="topspin", config={"decision_x": DEFAULT_DECISION_X})
    for seed in range(3):
        one.reset(seed=seed)
        i1 = one.step(np.zeros(6, np.float32))[4]
        _, i2, _ = _play(rep, lambda o: np.zeros(6, np.float32), seed)
        assert i2["prediction_first_error_m"] == pytest.approx(i1["prediction_error_m"], rel=1e-9)
        assert i2["prediction_first_bounce_error_m"] == pytest.approx(i1["prediction_bounce_error_m"], rel=1e-9)
        assert i2["prediction_error_m"] < i2["prediction_first_error_m"]
    one.close()
    rep.close()


@pytest.mark.slow
def test_the_first_decision_comes_early_and_more_topspin_balls_are_returned():
    """By default the re-planning env decides first at the first frame at or beyond x = -1.0 m (the one-step env
    at -0.3, unless the config sets decision_x). Topspin balls reach the hit plane ~0.33 s after x = -0.3 while
    the swing from the ready pose takes up to ~0.43 s: on seeds 9-18 the scripted controller starting at -0.3
    fails (no return) on 5, starting early on 2."""
    early = gym.make("PingPongReplan-v0", serve="topspin")
    late = gym.make("PingPongReplan-v0", serve="topspin", config={"decision_x": DEFAULT_DECISION_X})
    assert early.unwrapped.config.decision_x == REPLAN_DECISION_X == -1.0
    assert late.unwrapped.config.decision_x == DEFAULT_DECISION_X
    fails = {"early": 0, "late": 0}
    for env, key in ((early, "early"), (late, "late")):
        ctl = ScriptedController(env)
        for seed in range(9, 19):
            fails[key] += _play(env, ctl.act, seed)[1]["outcome"] != "return"
        # the first decision's frames end at the first one at or beyond the decision plane
        env.reset(seed=0)
        x_d = env.unwrapped.episode.seen_pos[:, 0]
        assert x_d[-1] >= env.unwrapped.config.decision_x > x_d[:-1].max()
    assert fails["late"] >= 4 and fails["early"] <= fails["late"] - 2, fails
    early.close()
    late.close()


def test_the_reference_is_continuous_through_every_replan_and_within_limits():
    """Random commands (the hardest case): at each re-plan's start the new reference has the old one's position,
    velocity and acceleration; every plan that was not stretched ('late') keeps the joint velocity limits (to the
    0.1 % that the planner's 41 samples per segment leave between them)."""
    env = gym.make("PingPongReplan-v0", serve="paper")
    rng = np.random.default_rng(3)
    u = env.unwrapped
    kin = u.task.kin
    vmax = kin.vel_limit * u.config.stroke.limit_margin
    for seed in range(3):
        _play(env, lambda o: rng.uniform(-1, 1, 6).astype(np.float32), seed)
        plans = u._plans
        assert len(plans) > 5
        for old, new in zip(plans, plans[1:]):
            for a, b in zip(old.state(new.t0), new.state(new.t0)):
                np.testing.assert_allclose(a, b, atol=1e-8)
        for p in plans:
            if "late" in p.reasons:
                continue
            _, qd = p.at(np.linspace(p.t0, p.t_f, 200))
            assert np.all(np.abs(qd) <= vmax * 1.002), p.reasons
        for old, new in zip(plans, plans[1:]):  # a re-plan that could only arrive late was refused
            assert "late" not in new.reasons or "late" in old.reasons
            # and so was one asking a joint more acceleration than its motor gives
            assert "late" in old.reasons or np.all(new.peak_accel() <= np.array(ACCEL_LIMIT)), new.peak_accel()
    env.close()


def test_the_acceleration_limits_are_within_what_the_motors_give():
    """ACCEL_LIMIT is no more than each joint's motor gives it alone at the ready pose: the URDF's effort over the
    diagonal of PyBullet's joint-space mass matrix (the physics the arm is simulated with)."""
    import pybullet as pb

    from pingpong_env.robot.arm import Arm

    cid = pb.connect(pb.DIRECT)
    try:
        arm = Arm(cid)
        q = [float(v) for v in arm.kin.home]
        M = np.array(pb.calculateMassMatrix(arm.body, q, physicsClientId=cid))
        alone = arm.kin.effort / np.diag(M)
        assert np.all(np.array(ACCEL_LIMIT) <= alone), alone
        assert np.all(np.array(ACCEL_LIMIT) >= 0.5 * np.minimum(alone, 1e5)), alone  # not a needless brake
    finally:
        pb.disconnect(cid)


def test_the_paddle_meets_the_ball_where_it_was_planned():
    """Backspin serves with the true state: the scripted controller's last re-plans keep the contact posture, so
    the motors follow the plan to contact (before the re-plan's inverse kinematics started from the contact
    pose, the rail moved 7 cm and the wrist rolled 0.28 rad 50 ms before contact on seed 11, 123 m/s^2, and the
    paddle met the ball 22 mm off its plan, into the net; seed 13: 26 mm)."""
    env = gym.make("PingPongReplan-v0", obs_mode="oracle", serve="backspin")
    c = ScriptedController(env)
    for seed in (11, 13):
        _, info, _ = _play(env, c.act, seed)
        assert info["tracking_error_m"] < 0.005 and info["outcome"] == "return", info
    env.close()


def test_a_swing_too_far_for_the_quintic_is_met_with_the_flat_top():
    """Topspin serves wide and high (seed 10: y -0.74 m, z 0.58 m at the hit plane; seed 28: y -0.73, z 0.39): the
    rail must travel ~0.7 m in ~0.4 s, which the quintic time law could only make late. With the flat-top swing
    (StrokeConfig.flat_top, default) a plan of each episode is one, and both balls are returned, the paddle within
    5 mm of its plan; with the quintic alone seed 10 is missed, late (seed 28 is returned, its paddle 18 mm off
    its plan)."""
    for flat in (True, False):
        env = gym.make("PingPongReplan-v0", serve="topspin", config={"stroke": {"flat_top": flat}})
        c = ScriptedController(env)
        for seed in (10, 28):
            _, info, _ = _play(env, c.act, seed)
            if flat:
                assert info["outcome"] == "return" and info["tracking_error_m"] < 0.005, info
                assert any(p.flat > 0 for p in env.unwrapped._plans) and "late" not in info["stroke_clip_reasons"]
            elif seed == 10:
                assert info["outcome"] == "miss" and "late" in info["stroke_clip_reasons"], info
        env.close()


@pytest.mark.slow
def test_a_stroke_the_arm_slows_is_aimed_at_the_flight_time_it_can_swing():
    """Backspin serves wide of the table's centre line (seeds 53 and 79, y +0.50 / -0.48 m at the hit plane): from
    the moving arm every flight time's stroke is slowed, the shortest most (1.63 m/s of 2.60 asked on seed 53), and
    that stroke aimed at its own speed reaches no point past the net: the ball went into the net. The controller
    now aims each flight time's stroke at the speed the planner gives it, the least slowed first: both balls are
    returned (short of their targets), the executed stroke within 5 cm/s of the speed it asks."""
    env = gym.make("PingPongReplan-v0", serve="backspin")
    c = ScriptedController(env)
    for seed in (53, 79):
        _, info, _ = _play(env, c.act, seed)
        plan = env.unwrapped._plan
        assert info["outcome"] == "return", (seed, info)
        assert plan.speed >= plan.command.speed - 0.05, (seed, plan.speed, plan.command.speed)
    env.close()


def test_a_wider_rail_meets_balls_that_cross_the_hit_plane_far_to_the_side():
    """Mixed serves kicked sideways at the bounce (seed 28: y +1.35 m, z 0.10 m at the hit plane; seed 66: y -1.52,
    z -0.02), with the true state at every 3rd frame: out of the packaged rail's reach (+-0.80 m), the plan clipped
    to the nearest pose (``ik``) and the ball missed; on a rail of +-1.2 m (``ArmConfig.rail_limit``) both are
    returned, the rail driven past 0.80 m."""
    for rail in (None, 1.2):
        env = gym.make(
            "PingPongReplan-v0",
            obs_mode="oracle",
            serve="mixed",
            replan={"every": 3},
            config={"arm": {"rail_limit": rail}},
        )
        c = ScriptedController(env)
        for seed in (28, 66):
            _, info, _ = _play(env, c.act, seed)
            hit_y = env.unwrapped.episode.truth.hit_pos[1]
            assert abs(hit_y) > 1.3, hit_y
            if rail is None:
                assert info["outcome"] == "miss" and "ik" in info["stroke_clip_reasons"], (seed, info)
            else:
                assert info["outcome"] == "return", (seed, info)
                assert abs(env.unwrapped._plan.q_c[0]) > 0.8
        env.close()


def test_a_replan_that_would_arrive_late_is_refused():
    """Random commands late in the swing ask for contacts the moving arm cannot make in time: those re-plans are
    refused (counted in info), the arm keeps its plan, and the decisions outnumber the plans."""
    env = gym.make("PingPongReplan-v0", serve="paper")
    rng = np.random.default_rng(5)
    refused = 0
    for seed in range(3):
        _, info, n = _play(env, lambda o: rng.uniform(-1, 1, 6).astype(np.float32), seed)
        assert info["decisions"] == n and info["plans"] + info["replans_refused"] <= n
        refused += info["replans_refused"]
    assert refused > 0
    env.close()


@pytest.mark.parametrize("method", ["adaptive", "learned"])
def test_the_predictor_is_fed_each_frame_once(method):
    """At each decision the observation equals a fresh predictor's answer for the frames arrived by then (the
    environment feeds frames incrementally)."""
    env = gym.make("PingPongReplan-v0", obs_mode=method, serve="topspin", replan=ReplanConfig(every=5))
    assert env.unwrapped.obs_mode == method and env.observation_space.shape == (23,)
    obs, _ = env.reset(seed=2)
    u = env.unwrapped
    checked = 0
    for _ in range(4):
        ep = u.episode
        p = make_predictor(method, hit_plane_x=1.5)
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), xyz)
        h = p.predict().hit
        if h is not None:
            assert u.estimate.hit_pos == pytest.approx(h.pos, abs=1e-9) and u.estimate.hit_t == pytest.approx(h.t)
            checked += 1
        obs, _, done, _, info = env.step(np.zeros(6, np.float32))
        if done:
            break
        assert info["frames_seen"] == ep.n_seen
    assert checked >= 2
    env.close()


def test_replanning_meets_balls_the_single_decision_misses():
    """On mixed serves (spin about the flight direction kicks the ball sideways at the bounce) the scripted
    controller re-planning from the adaptive predictor's refined answer misses fewer balls than the same
    controller deciding once before the net."""
    one = gym.make("PingPong-v0", serve="mixed")
    rep = gym.make("PingPongReplan-v0", serve="mixed", replan=ReplanConfig(every=3))
    c1, c2 = ScriptedController(one), ScriptedController(rep)
    misses = {"one": 0, "replan": 0}
    for seed in range(10):
        obs, _ = one.reset(seed=seed)
        misses["one"] += not one.step(c1.act(obs))[4]["hit"]
        misses["replan"] += not _play(rep, c2.act, seed)[1]["hit"]
    assert misses["one"] >= 3 and misses["replan"] <= misses["one"] - 2, misses
    one.close()
    rep.close()


def test_bad_input():
    env = gym.make("PingPongReplan-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(6, np.nan, np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5, np.float32))
    while not env.step(np.zeros(6, np.float32))[2]:
        pass
    with pytest.raises(RuntimeError, match="finished episode"):
        env.step(np.zeros(6, np.float32))
    env.close()
    with pytest.raises(ValueError, match=r"ReplanConfig\.every"):
        ReplanConfig(every=0)
    with pytest.raises(ValueError, match=r"ReplanConfig\.commit"):
        ReplanConfig(commit=0.01)
    with pytest.raises(ValueError, match=r"ReplanConfig\.accel_limit must be a sequence of finite numbers > 0"):
        ReplanConfig(accel_limit=(45.0, -1.0))
    with pytest.raises(ValueError, match=r"one limit per joint of the arm \(7: rail, A1"):
        gym.make("PingPongReplan-v0", replan={"accel_limit": [45.0, 65.0]})
    with pytest.raises(ValueError, match="must be at least TaskConfig.window_pre"):
        gym.make("PingPongReplan-v0", config=TaskConfig(window_pre=0.08), replan=ReplanConfig(commit=0.05))
