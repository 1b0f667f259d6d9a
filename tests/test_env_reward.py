"""Reward values per outcome against the formula of the ``pingpong_env.task`` docstring, computed here from
quantities recomputed independently of the task's own bookkeeping:

* after a hit: the landing point, by flying the ball on from the end of the stroke window in a fresh 1 kHz
  ``BallWorld`` to its first table / floor contact or its fall through the playing surface's plane outside the
  table; d = its distance to the episode's target (each episode draws one; ``info["target"]``); the outcome from
  that flight;
* without a hit: the gap, the closest paddle-disc / ball-surface distance over the stroke window with the paddle
  placed by forward kinematics of the stroke plan (the motors track the plan to about a millimetre);
* double bounce: the serve flown alone in a fresh world touches the robot's half twice before the floor.

reward = 1.0 [return] + 0.2 [hit] + 0.5 exp(-(d / 0.5)^2) [hit, landed] - 0.3 min(gap / 0.3, 1) [no hit]."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.task import RewardConfig, TaskConfig
from pingpong_env.world.flight import BallState, BallWorld, Serve, WorldConfig
from policies.scripted import ScriptedController

warnings.filterwarnings("ignore", category=RuntimeWarning)

BALL_R = 0.02
PADDLE_R = 0.075
TABLE_HALF_LENGTH, TABLE_HALF_WIDTH = 1.37, 0.7625
# Thrown up high near the side line: bounces at 1.9 s, and again at 3.09 s, after the 3 s the serve's legality
# is judged on; the decision plane x = 0.885 is crossed between the two bounces.
HIGH_SERVE = Serve(np.array([0.7, 0.74, 0.3]), np.array([0.15, 0.0, 12.0]))
HIGH_DECISION_X = 0.885

ACTIONS = {
    "zero": np.zeros(6),
    "open": np.array([0, 0, 0, 1, 0, 1.0]),  # face opened 60 deg up: the ball flies long
    "below": np.array([0, 0, -1, 0, 0, -1.0]),  # 15 cm below the predicted hit, still: a near miss
}
LONG = np.array([0, 0, 0, 0, 0, 0.3])  # added to the scripted stroke: faster, lands just past the end line
SHORT = np.array([0, 0, 0, -0.15, 0, 0])  # added: face closed 9 deg, lands on the robot's half
FAR = np.array([0, 1, 1, 0, 0, -1.0])  # raw mode: 0.75 m to the side and 0.5 m up, still


def _land_alone(world, res):
    """Landing point after the hit and outcome, from the ball's state at the end of the stroke window."""
    tw = res.traj_window
    tr, _ = world.fly(
        tw.state(len(tw) - 1), float(tw.t[-1]), float(tw.t[-1]) + 2.5, stop_on=("table", "floor", "off_table")
    )
    ends = [e for e in tr.events if e.kind in ("table", "floor")]
    nets = [e for e in tr.events if e.kind == "net"]
    if ends:
        land, kind = ends[0].pos, ends[0].kind
    elif tr.stop_reason == "off_table":
        land, kind = tr.pos[-1], "off_table"
    else:
        return None, None
    if kind == "table" and land[0] < 0.0:
        outcome = "return"
    elif nets or kind == "table":
        outcome = "net"
    else:
        outcome = "out"
    return land, outcome


def _gap_from_plan(kin, res):
    """Closest disc-to-ball-surface distance over the window's physics steps, paddle from FK of the plan."""
    tw = res.traj_window
    best = math.inf
    for t, p in zip(tw.t[1:], tw.pos[1:]):
        c, R = kin.fk(res.plan.at(float(t))[0])
        r = R.T @ (p - c)  # ball centre in the paddle frame, face normal = local z
        rho = math.hypot(r[0], r[1])
        best = min(best, math.hypot(max(rho - PADDLE_R, 0.0), r[2]) - BALL_R)
    return max(best, 0.0)


def _episode(env, seed, action, serve=None):
    obs, _ = env.reset(seed=seed, options=None if serve is None else {"serve": serve})
    a = action(obs) if callable(action) else action
    _, reward, _, _, info = env.step(np.asarray(a, np.float32))
    return {"reward": reward, "info": info, "res": env.unwrapped.last_result, "env": env.unwrapped}


@pytest.fixture(scope="module")
def episodes():
    """One episode per outcome (searched over seeds and actions), plus a far miss and a double bounce."""
    oracle = gym.make(
        "PingPong-v0", obs_mode="oracle", config=TaskConfig(target=(-0.8, 0.0))
    )  # the fixed-target option
    raw = gym.make("PingPong-v0", obs_mode="raw")
    high = gym.make("PingPong-v0", obs_mode="raw", config=TaskConfig(decision_x=HIGH_DECISION_X, reach_hit_plane=False))
    ctl = ScriptedController(oracle)
    found = {}
    for seed in range(8):
        strokes = [
            ctl.act,
            lambda o: np.clip(ctl.act(o) + LONG, -1, 1),
            lambda o: np.clip(ctl.act(o) + SHORT, -1, 1),
            *ACTIONS.values(),
        ]
        for a in strokes:
            ep = _episode(oracle, seed, a)
            key = ep["info"]["outcome"]
            if key == "miss" and ep["info"]["closest_m"] >= 0.3:
                key = "miss_far"
            old = found.get(key)
            if old is None or ep["info"]["hit"] and ep["info"]["landing_error_m"] < old["info"]["landing_error_m"]:
                found[key] = ep  # after a hit: the landing nearest the target, where the landing term is largest
    for seed in range(12):
        ep = _episode(raw, seed, FAR)
        if ep["info"]["outcome"] == "miss" and ep["info"]["closest_m"] > 0.35:
            found.setdefault("miss_far", ep)
            break
    found["double_bounce"] = _episode(high, 0, FAR, serve=HIGH_SERVE)
    yield found
    for e in (oracle, raw, high):
        e.close()


@pytest.fixture(scope="module")
def world():
    w = BallWorld(WorldConfig())
    yield w
    w.close()


@pytest.mark.parametrize("outcome", ["return", "net", "out"])
def test_hit_outcomes(episodes, world, outcome):
    assert outcome in episodes, sorted(episodes)
    ep = episodes[outcome]
    info, res, reward = ep["info"], ep["res"], ep["reward"]
    assert info["hit"] and res.contact is not None and res.contact.kind == "paddle"
    land, my_outcome = _land_alone(world, res)
    assert my_outcome == outcome
    np.testing.assert_allclose(res.landing, land, rtol=0, atol=1e-6)
    target = info["target"]
    d = float(np.hypot(land[0] - target[0], land[1] - target[1]))
    assert info["landing_error_m"] == pytest.approx(d, abs=1e-6)
    landing = 0.5 * math.exp(-((d / 0.5) ** 2))
    assert reward == pytest.approx(1.0 * (outcome == "return") + 0.2 + landing, abs=1e-6)
    terms = info["reward_terms"]
    assert terms["return"] == (1.0 if outcome == "return" else 0.0)
    assert terms["hit"] == 0.2
    assert terms["landing"] == pytest.approx(landing, abs=1e-6)
    assert landing > 0.02  # the episode's landing term is not negligible, so the check bites
    assert terms["miss_distance"] == 0.0
    if outcome == "return":
        assert land[0] < 0.0 and abs(land[1]) <= TABLE_HALF_WIDTH + BALL_R


@pytest.mark.parametrize("outcome", ["miss", "miss_far", "double_bounce"])
def test_no_hit_outcomes(episodes, outcome):
    assert outcome in episodes, sorted(episodes)
    ep = episodes[outcome]
    info, res, reward = ep["info"], ep["res"], ep["reward"]
    assert not info["hit"] and res.contact is None
    assert not [e for e in res.traj_window.events if e.kind == "paddle"]
    assert info["outcome"] == ("miss" if outcome == "miss_far" else outcome)
    gap = _gap_from_plan(ep["env"].task.kin, res)
    assert info["closest_m"] == pytest.approx(gap, abs=2e-3)  # the motors track the plan to ~1 mm
    if outcome == "miss":
        assert 0.0 < gap < 0.25
        assert reward == pytest.approx(-0.3 * gap / 0.3, abs=2e-3)
        assert reward == pytest.approx(-0.3 * info["closest_m"] / 0.3, abs=1e-12)
    else:
        assert gap > 0.31
        assert reward == -0.3  # saturated: min(gap / 0.3, 1) = 1
    terms = info["reward_terms"]
    assert terms == {"return": 0.0, "hit": 0.0, "landing": 0.0, "miss_distance": pytest.approx(reward, abs=1e-15)}
    assert math.isnan(info["landing_error_m"]) and info["landing"] is None


def test_double_bounce_is_two_table_contacts_on_the_robots_half(episodes, world):
    """The serve flown alone (no arm) touches the robot's half twice before anything else; the episode's decision
    falls between the two bounces (the first one is behind the decision)."""
    tr, _ = world.fly(BallState(HIGH_SERVE.pos, HIGH_SERVE.vel, HIGH_SERVE.spin), 0.0, 5.0, stop_on=("floor",))
    kinds = [(e.kind, e.pos[0], e.pos[1], e.t) for e in tr.events]
    assert [k[0] for k in kinds[:2]] == ["table", "table"], kinds
    for _, x, y, _ in kinds[:2]:
        assert 0.0 < x <= TABLE_HALF_LENGTH and abs(y) <= TABLE_HALF_WIDTH
    ep = episodes["double_bounce"]
    assert kinds[0][3] < ep["info"]["decision_time"] < kinds[1][3]


def test_reward_lies_in_the_documented_range(episodes):
    for ep in episodes.values():
        assert -0.3 <= ep["reward"] <= 1.7


def test_custom_weights_are_used():
    """Other RewardConfig weights and scales change the reward by the same formula."""
    rc = RewardConfig(w_return=2.0, w_hit=0.5, w_landing=1.0, landing_scale=0.25, w_miss=1.0, miss_scale=0.1)
    env = gym.make("PingPong-v0", obs_mode="oracle", config=TaskConfig(reward=rc))
    ctl = ScriptedController(env)
    try:
        seen = set()
        for seed in range(6):
            for a in (ctl.act, ACTIONS["below"]):
                ep = _episode(env, seed, a)
                info, r = ep["info"], ep["reward"]
                if info["hit"]:
                    d = info["landing_error_m"]
                    landing = math.exp(-((d / 0.25) ** 2)) if math.isfinite(d) else 0.0
                    want = 2.0 * (info["outcome"] == "return") + 0.5 + 1.0 * landing
                else:
                    want = -1.0 * min(info["closest_m"] / 0.1, 1.0)
                assert r == pytest.approx(want, abs=1e-12)
                seen.add(info["outcome"])
        assert "return" in seen and "miss" in seen
    finally:
        env.close()
