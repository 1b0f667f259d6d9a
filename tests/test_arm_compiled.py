"""The compiled kernels against the plain Python path they replace (the reference): the arm's inverse kinematics,
contact-posture search and joint velocity, the stroke planner, the flight's RK4 and the scripted controller's solve.

Bounds: the inverse kinematics and the joint velocity agree to 1e-9 (the same iterations; the small linear solves
differ in rounding only). The contact-posture search is not a well-posed function of its input in the joints: its
max-norm cost is flat along the arm's redundancy, so rounding moves the pose along it by up to a few mrad (the plain
path moves as much under a change of its own rounding, e.g. another LAPACK); what it is for agrees: the same number of
rounds, the same paddle pose (inside the inverse kinematics' tolerance), the same swing cost to 1e-4 of its value.
Plans with the posture search off agree to 1e-8; with it on, their reasons and timing agree and the contact point to
1e-6 m. The RK4 does the same float operations in the same order: bit for bit."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pingpong_env.robot.arm import Kinematics
from pingpong_env.robot.kernels import solve_small, sym_eig, use_compiled
from pingpong_env.robot.stroke import PaddleCommand, StrokeConfig, plan_stroke
from pingpong_env.world.aero import AeroParams
from pingpong_env.world.flight import make_rk4


@pytest.fixture(scope="module")
def kins():
    return Kinematics(), Kinematics(compiled=False)


def _poses(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        pos = np.array([1.65, 0.0, 0.3]) + rng.uniform([-0.3, -0.6, -0.2], [0.1, 0.6, 0.3])
        pitch, yaw = rng.uniform(-0.6, 0.8), rng.uniform(-0.6, 0.6)
        yield pos, np.array([-np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])


def test_small_linear_algebra_against_numpy():
    rng = np.random.default_rng(0)
    for n in (2, 3, 6):
        A = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        x, ok = solve_small(A, b)
        assert ok
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    assert not solve_small(np.zeros((3, 3)), np.ones(3))[1]  # singular: numpy raises, the kernel says so
    B = rng.normal(size=(7, 5))
    S = B @ B.T  # symmetric, rank 5: two zero eigenvalues
    w, V = sym_eig(S)
    np.testing.assert_allclose(V @ np.diag(w) @ V.T, S, atol=1e-12)
    np.testing.assert_allclose(V.T @ V, np.eye(7), atol=1e-12)
    np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(S), atol=1e-12)


def test_ik_and_joint_velocity_match_the_plain_path(kins):
    kc, kp = kins
    np.testing.assert_allclose(kc.home, kp.home, atol=1e-9)
    for pos, n in _poses(60):
        a, b = kc.ik(pos, n, q_seed=kp.home), kp.ik(pos, n, q_seed=kp.home)
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        assert a.ok == b.ok
        np.testing.assert_allclose(kc.joint_velocity(b.q, n), kp.joint_velocity(b.q, n), atol=1e-9)


def test_fastest_pose_matches_the_plain_path_where_it_is_defined(kins):
    kc, kp = kins
    moved = 0
    for pos, n in _poses(60, seed=2):
        start = kp.ik(pos, n, q_seed=kp.home)
        if not start.ok:  # the search starts from a solution of the constraints
            continue
        q = start.q
        a, b = kc.fastest_pose(pos, n, q, kp.home), kp.fastest_pose(pos, n, q, kp.home)
        assert a.iterations == b.iterations
        ca, cb = kp.swing_cost(a.q, kp.home), kp.swing_cost(b.q, kp.home)
        assert abs(ca - cb) <= 1e-4 * cb
        p, R = kp.fk(a.q)
        np.testing.assert_allclose(p, pos, atol=2e-3)
        assert R[:, 2] @ n > np.cos(2e-2)
        moved += a.iterations > 0
    assert moved > 10  # the search did improve on most of these postures (the comparison is not vacuous)


def _commands(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for pos, normal in _poses(n, seed):
        yield PaddleCommand(rng.uniform(0.05, 0.6), pos, normal, rng.uniform(0.0, 8.0))


@pytest.mark.parametrize("fastest", [False, True])
def test_plans_match_the_plain_path(kins, fastest):
    kc, kp = kins
    cc, cp = StrokeConfig(fastest_posture=fastest), StrokeConfig(fastest_posture=fastest, compiled=False)
    tol = 1e-8 if not fastest else 5e-3  # the posture search's redundancy (module docstring)
    reasons = set()
    prev = None
    for cmd in _commands(60, 3 + fastest):
        kw: dict = {}
        q0 = kp.home
        if prev is not None:  # a re-plan from a moving arm
            base = plan_stroke(kp, prev, 0.0, kp.home, cp)
            q0, qd, qdd = base.state(0.5 * base.t_c)
            kw = dict(qd_start=qd, qdd_start=qdd, min_time=0.04, q_seed=base.q_c)
        prev = cmd if prev is None else None
        for stretch in (True, False):
            a = plan_stroke(kc, cmd, 0.0, q0, cc, stretch=stretch, **kw)
            b = plan_stroke(kp, cmd, 0.0, q0, cp, stretch=stretch, **kw)
            assert (a is None) == (b is None)
            if a is None:
                continue
            assert a.reasons == b.reasons and a.flat == b.flat
            reasons.update(b.reasons)
            assert a.t_c == pytest.approx(b.t_c, abs=1e-12)
            np.testing.assert_allclose(a.contact_pos, b.contact_pos, atol=1e-6)
            for f in ("q_c", "qd_c", "q_f"):
                np.testing.assert_allclose(getattr(a, f), getattr(b, f), atol=tol)
            assert a.speed == pytest.approx(b.speed, abs=1e-8 if not fastest else 1e-4)
            np.testing.assert_allclose(a.at(0.5 * a.t_c)[0], b.at(0.5 * b.t_c)[0], atol=tol * 10)
    assert {"speed", "late"} <= reasons  # the clipped branches were exercised


def test_the_env_variable_selects_the_plain_path(monkeypatch):
    assert use_compiled(True) and not use_compiled(False)
    monkeypatch.setenv("PINGPONG_COMPILED", "0")
    assert not use_compiled(True)
    with pytest.raises(ValueError, match="StrokeConfig.compiled"):
        StrokeConfig(compiled="yes")


def test_compiled_rk4_is_bit_identical():
    a = AeroParams()
    rc = make_rk4(a.k_d, a.k_m, a.g_eff, a.spin_decay, 0.001, compiled=True)
    rp = make_rk4(a.k_d, a.k_m, a.g_eff, a.spin_decay, 0.001, compiled=False)
    rng = np.random.default_rng(0)
    for i in range(200):
        s = tuple(float(v) for v in rng.normal(size=9) * np.array([1, 1, 1, 8, 3, 3, 100, 100, 100]))
        h = 0.001 if i % 2 else float(rng.uniform(0.0, 0.004))
        n = int(rng.integers(1, 30))
        pc: list = []
        pp: list = []
        assert rc(s, h, n, pc) == rp(s, h, n, pp)
        assert pc == pp and len(pc) == n


def test_world_flights_are_bit_identical(monkeypatch):
    from pingpong_env.world.flight import FlightIntegrator, WorldConfig
    from pingpong_env.world.serves import ServeSampler

    compiled = FlightIntegrator(WorldConfig())
    monkeypatch.setenv("PINGPONG_COMPILED", "0")
    ref = FlightIntegrator(WorldConfig())
    assert isinstance(compiled.rk4, functools.partial) and not isinstance(ref.rk4, functools.partial)
    for serve in ServeSampler("mixed", np.random.default_rng(0)).sample_many(5):
        s = (*serve.pos.tolist(), *serve.vel.tolist(), *serve.spin.tolist())
        a = compiled.run(s, 0.0, 2.0, ("second_bounce",))
        b = ref.run(s, 0.0, 2.0, ("second_bounce",))
        assert a[0] == b[0] and a[1] == b[1] and a[3] == b[3]
        assert [e.to_dict() for e in a[2]] == [e.to_dict() for e in b[2]]
        assert compiled.rk4(s, 0.001) == ref.rk4(s, 0.001)


def test_scripted_controller_matches_the_plain_path():
    import warnings

    import gymnasium as gym

    import pingpong_env  # noqa: F401
    from policies.scripted import ScriptedConfig, ScriptedController

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make("PingPong-v0", serve="mixed")
    cc = ScriptedController(env)
    cp = ScriptedController(env, ScriptedConfig(compiled=False))
    for i in range(8):
        obs, _ = env.reset(seed=i)
        np.testing.assert_allclose(cc.act(obs), cp.act(obs), atol=1e-6)
    env.close()
