"""Serve presets: legal (checked here against the geometry), reproducible per seed, different across seeds."""

import numpy as np
import pytest

from pingpong_env.world.flight import BallWorld
from pingpong_env.world.scene import HALF_WIDTH, NET_HEIGHT, ROBOT_END_X
from pingpong_env.world.serves import PRESET_TABLE, Serve, ServeSampler

R = 0.02


@pytest.fixture(scope="module")
def world():
    with BallWorld() as w:
        yield w


@pytest.mark.parametrize("preset", tuple(PRESET_TABLE))  # the launcher's; real play: test_world_realplay.py
def test_every_preset_legal(preset, world):
    sampler = ServeSampler(preset, np.random.default_rng(7))
    serves = sampler.sample_many(15)
    assert 0.02 < sampler.acceptance_rate <= 1.0
    for s in serves:
        assert s.pos[0] < -ROBOT_END_X  # from behind the opponent's end line
        traj = world.simulate(s)
        # crosses the net plane above the net, and never touches it
        i = int(np.argmax(traj.pos[:, 0] >= 0.0))
        assert traj.pos[i, 0] >= 0.0 and traj.pos[i, 2] > NET_HEIGHT + R - 0.01
        kinds = [e.kind for e in traj.events]
        assert "net" not in kinds
        first = traj.events[0]
        assert first.kind == "table" and 0 < first.pos[0] <= ROBOT_END_X and abs(first.pos[1]) <= HALF_WIDTH
        assert abs(first.pos[2] - R) < 1e-9
        assert kinds[:2] in (["table"], ["table", "floor"])  # bounces once on the table
    if preset == "paper":
        sp = np.array([np.linalg.norm(s.vel) for s in serves])
        el = np.degrees([np.arcsin(s.vel[2] / np.linalg.norm(s.vel)) for s in serves])
        assert sp.min() >= 4.37 and sp.max() <= 8.32 and el.min() >= 3.24 and el.max() <= 20.92
    if preset in ("topspin", "backspin", "mixed", "sidespin"):
        assert max(np.linalg.norm(s.spin) for s in serves) > 250


def _dump(serves):
    return np.array([np.concatenate([s.pos, s.vel, s.spin]) for s in serves])


def test_reproducible_and_seed_dependent():
    a = _dump(ServeSampler("mixed", np.random.default_rng(3)).sample_many(5))
    b = _dump(ServeSampler("mixed", np.random.default_rng(3)).sample_many(5))
    c = _dump(ServeSampler("mixed", np.random.default_rng(4)).sample_many(5))
    assert np.array_equal(a, b)
    assert not np.any(np.all(np.isclose(a, c), axis=1))


def test_topspin_and_backspin_axes():
    d = _dump(ServeSampler("topspin", np.random.default_rng(0)).sample_many(5))
    # topspin about z x d: for a ball flying +x that is +y
    assert np.all(d[:, 7] > 0) and np.all(d[:, 3] > 0)
    d = _dump(ServeSampler("backspin", np.random.default_rng(0)).sample_many(5))
    assert np.all(d[:, 7] < 0)


def test_exact_serve_validated():
    with pytest.raises(ValueError, match="pos"):
        Serve([np.nan, 0, 0.3], [5, 0, 1])
    with pytest.raises(ValueError, match=r"speed.*\[0, 40"):
        Serve([-1.5, 0, 0.3], [50, 0, 1])
    with pytest.raises(ValueError, match=r"spin.*1000"):
        Serve([-1.5, 0, 0.3], [5, 0, 1], [0, 2000, 0])
    with pytest.raises(ValueError, match=r"pos z"):
        Serve([-1.5, 0, -0.9], [5, 0, 1])
    with pytest.raises(ValueError, match="vel must have 3"):
        Serve([-1.5, 0, 0.3], [5, 0])
    with pytest.raises(ValueError, match="unknown serve preset"):
        ServeSampler("lob", np.random.default_rng(0))


def _solve_ivp_descent(serve, aero):
    """Independent reference: scipy's adaptive RK45 (rtol 1e-11) of dv/dt = -k_d |v| v + k_m (w x v) - g_eff z
    with w = w0 e^{-ct}, no contacts; events at x = 0 and at the first descent to z = r."""
    from scipy.integrate import solve_ivp

    kd, km, g, c, r = aero.k_d, aero.k_m, aero.g_eff, aero.spin_decay, aero.radius
    w0 = np.asarray(serve.spin, float)

    def f(t, y):
        v = y[3:]
        w = w0 * np.exp(-c * t)
        return np.concatenate([v, -kd * np.linalg.norm(v) * v + km * np.cross(w, v) - np.array([0.0, 0.0, g])])

    net = lambda t, y: y[0]  # noqa: E731
    land = lambda t, y: y[2] - r  # noqa: E731
    land.terminal, land.direction = True, -1
    sol = solve_ivp(f, (0.0, 3.0), np.concatenate([serve.pos, serve.vel]), events=[net, land], rtol=1e-11, atol=1e-12)
    yn = sol.y_events[0][0] if len(sol.t_events[0]) else None
    yl = sol.y_events[1][0] if len(sol.t_events[1]) else None
    return yn, yl


@pytest.mark.parametrize("preset", ["paper", "mixed", "backspin"])
def test_serve_precheck_matches_an_independent_integration_and_rejects_no_legal_serve(preset):
    """The serve pre-check (serves.surely_illegal) flies each draw coarsely (10 ms RK4, Hermite-located
    crossings): its net-plane height and first-descent point agree with scipy's RK45 to 1e-6 m (2000x below its
    2 mm margin), it never rejects a serve that the exact flight finds legal, and it rejects most illegal ones
    (so few are flown: over 1,500 draws of each preset it caught 98 % of the illegal paper draws, 91 % of mixed,
    none of them legal)."""
    from pingpong_env.task import HittingTask, TaskConfig
    from pingpong_env.world.serves import coarse_first_descent, surely_illegal

    task = HittingTask(TaskConfig(serve=preset, reach_hit_plane=False))  # legality alone, as the pre-check judges it
    aero = task.config.world.aero
    sampler = ServeSampler(preset, np.random.default_rng(11))
    worst = 0.0
    pre, illegal = 0, 0
    for _ in range(60):
        s = sampler.draw()
        z_net, y_net, x, y = coarse_first_descent(s, task.world.flight)
        yn, yl = _solve_ivp_descent(s, aero)
        if yn is not None and yl is not None and z_net is not None and x is not None:
            worst = max(worst, abs(z_net - yn[2]), abs(y_net - yn[1]), abs(x - yl[0]), abs(y - yl[1]))
        rejected = surely_illegal(s, task.world.flight)
        legal = task._incoming(s, precheck=False) is not None
        assert not (rejected and legal), s.to_dict()
        pre += rejected
        illegal += not legal
    task.close()
    assert worst < 1e-6, worst
    assert illegal >= 10 and pre >= 0.85 * illegal, (pre, illegal)


def test_a_hit_on_the_tables_side_face_is_not_a_bounce(world):
    """A ball thrown at the side of the table below the playing surface hits the table block (a 'table'
    contact on the robot's half) but not the playing surface: not a legal serve; the same ball 1 cm higher
    clips the top edge, which is."""
    from pingpong_env.world.flight import BallState
    from pingpong_env.world.serves import is_legal

    def first_contact(z):
        traj, _ = world.fly(BallState([0.6, -0.85, z], [0.0, 6.0, 0.0]), 0.0, 0.5, stop_on=("table", "floor"))
        return traj.events

    side = first_contact(-0.05)
    assert side[0].kind == "table" and 0 < side[0].pos[0] <= ROBOT_END_X and side[0].point[2] < -0.01
    assert not is_legal(side)
    edge = first_contact(R - 0.005)
    assert edge[0].kind == "table" and abs(edge[0].point[2]) < 1e-9 and is_legal(edge[:1])
