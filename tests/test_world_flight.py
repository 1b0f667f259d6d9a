"""Free flight of the ball world against an independent integration (scipy solve_ivp) and closed forms."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pingpong_env.world.aero import AeroParams, acceleration, buoyancy_force, drag_force, magnus_force
from pingpong_env.world.flight import OFF_TABLE, BallState, BallWorld, WorldConfig, make_rk4
from pingpong_env.world.scene import HALF_WIDTH, ROBOT_END_X, TABLE_Z
from pingpong_env.world.scene import NET_HEIGHT as NET_HEIGHT_

RHO, CD, CL, R, M, G = 1.18, 0.47, 1.47, 0.02, 0.0027, 9.81
A = math.pi * R**2


def reference_rhs(drag: bool, magnus: bool, buoy: bool, c: float):
    """The ODE written out here from the force laws (not from pingpong_env)."""

    def f(t, y):
        v, w = y[3:6], y[6:9]
        sp = math.sqrt(v @ v)
        F = np.array([0.0, 0.0, -M * G])
        if drag:
            F = F - 0.5 * RHO * CD * A * sp * v
        if magnus:
            F = F + 0.5 * RHO * CL * A * R * np.cross(w, v)
        if buoy:
            F = F + np.array([0.0, 0.0, RHO * 4 / 3 * math.pi * R**3 * G])
        return np.concatenate([v, F / M, -c * w])

    return f


def high_start():
    # Start high above the floor, away from the table, so the flight is free for 1 s.
    return BallState([-3.0, 2.5, 6.0], [6.0, -1.0, 2.0], [50.0, 400.0, -300.0])


@pytest.mark.parametrize(
    "drag,magnus,buoy", [(True, False, False), (False, True, False), (True, True, True), (True, True, False)]
)
def test_free_flight_matches_solve_ivp(drag, magnus, buoy):
    aero = AeroParams(drag=drag, magnus=magnus, buoyancy=buoy)
    s0 = high_start()
    with BallWorld(WorldConfig(aero=aero, max_duration=1.0)) as w:
        traj, final = w.fly(s0, 0.0, 1.0, stop_on=())
    assert traj.events == [] and abs(traj.t[-1] - 1.0) < 1e-12
    y0 = np.concatenate([s0.pos, s0.vel, s0.spin])
    ref = solve_ivp(
        reference_rhs(drag, magnus, buoy, 0.005),
        (0, 1.0),
        y0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        dense_output=True,
    )
    for t in (0.25, 0.5, 1.0):
        i = int(round(t / 0.001))
        err = np.linalg.norm(traj.pos[i] - ref.sol(t)[0:3])
        assert err < 1e-3 * 1e-3, f"position error {err} m at {t} s"  # far below the 1 mm requirement
    assert np.linalg.norm(final.pos - ref.y[0:3, -1]) < 1e-3
    assert np.linalg.norm(final.vel - ref.y[3:6, -1]) < 1e-3


def test_rk4_steps_in_one_call_are_the_single_steps_and_the_flight():
    """rk4(s, h, n, path) (the scripted controller's aiming flights) gives exactly the floats of n single steps,
    with every step's position on the path, and stays on an independent integration of the same law."""
    a = AeroParams()
    rk4 = make_rk4(a.k_d, a.k_m, a.g_eff, a.spin_decay, 0.0)
    s0 = (1.5, 0.1, 0.2, -6.0, 0.8, 1.5, 50.0, -300.0, 120.0)
    h, n = 0.8 / 25, 25
    path: list = []
    end = rk4(s0, h, n, path)
    s, steps = s0, []
    for _ in range(n):
        s = rk4(s, h)
        steps.append(s[:3])
    assert end == s and path == steps
    ref = solve_ivp(
        reference_rhs(True, True, True, a.spin_decay), (0, 0.8), np.array(s0), method="DOP853", rtol=1e-12, atol=1e-13
    )
    assert np.linalg.norm(np.array(end[:3]) - ref.y[0:3, -1]) < 2e-5  # 32 ms steps: ~3 um off over the flight
    assert np.allclose(end[6:], np.array(s0[6:]) * math.exp(-a.spin_decay * 0.8), rtol=1e-12)


def test_drag_free_flight_is_a_parabola():
    aero = AeroParams(drag=False, magnus=False, buoyancy=False)
    s0 = high_start()
    with BallWorld(WorldConfig(aero=aero)) as w:
        traj, _ = w.fly(s0, 0.0, 1.0, stop_on=())
    t = traj.t[:, None]
    expect = s0.pos + s0.vel * t + 0.5 * np.array([0, 0, -G]) * t**2
    assert np.max(np.linalg.norm(traj.pos - expect, axis=1)) < 1e-9


def test_spin_survives_600_rad_s():
    s0 = BallState([-3.0, 0.0, 3.0], [5.0, 0.0, 1.0], [0.0, 600.0, 0.0])
    with BallWorld() as w:
        traj, final = w.fly(s0, 0.0, 1.0, stop_on=())
    assert final.spin[1] == pytest.approx(600.0 * math.exp(-0.005 * 1.0), rel=1e-9)
    assert np.all(traj.spin[:, 1] > 596.0)


def test_pybullet_ball_body_keeps_1000_rad_s():
    """The PyBullet ball body itself: damping off and the 100 rad/s clamp lifted."""
    with BallWorld() as w:
        w.set_ball(BallState([0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 1000.0, 0.0]))
        w.step_bare(500)
        st = w.get_ball()
    assert st.spin[1] == pytest.approx(1000.0, rel=1e-6)
    assert st.vel[0] == pytest.approx(1.0, rel=1e-6)  # no hidden linear damping


def test_force_laws_magnitudes_published():
    p = AeroParams()
    assert 0.12 < p.k_d < 0.14  # physics.md: about 0.13 1/m
    assert 0.007 < p.k_m < 0.009  # about 0.008
    fb = buoyancy_force(p)[2] / (p.mass * p.g)
    # rho V g / (m g) = 1.18 * 3.35e-5 / 2.7e-3 = 1.46 % (physics.md rounds it to "about 1.2 %", 0.3 mN)
    assert 0.010 < fb < 0.016
    v = np.array([[5.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    a = -drag_force(v, p)[:, 0] / p.mass
    assert a[0] == pytest.approx(3.2, abs=0.2) and a[1] == pytest.approx(13.0, abs=0.5)
    # Topspin (w_y > 0 flying +x) pushes down; vectorised over leading axes.
    f = magnus_force(np.array([5.0, 0, 0]), np.array([0, 100.0, 0]), p)
    assert f[2] < 0 and abs(f[0]) < 1e-15
    acc = acceleration(np.zeros((4, 2, 3)), np.zeros((4, 2, 3)), p)
    assert acc.shape == (4, 2, 3) and np.allclose(acc[..., 2], -p.g_eff)


def test_coarser_free_flight_step_lands_where_the_world_step_does():
    """BallWorld.fly(dt=MAX_FREE_DT) (used for the incoming and the return flights) against the default 1 kHz step: the
    same
    contacts, within 1e-6 m and 1e-7 s, for returns up to 12 m/s over the net (a net-top contact included), and
    a step beyond MAX_FREE_DT or with the lock-step is refused."""
    from pingpong_env.world.flight import MAX_FREE_DT, BallState, BallWorld

    with BallWorld() as w:
        cases = [
            ((1.5, 0.1, 0.15), (-5.0, 0.3, 1.5), (0.0, 80.0, 0.0)),
            ((1.5, -0.5, 0.05), (-9.0, 1.0, 2.0), (0.0, -150.0, 20.0)),
            ((1.45, 0.0, 0.20), (-12.0, 0.0, -0.2), (0.0, 0.0, 0.0)),
            ((0.1, 0.2, 0.178), (-2.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # clips the net top
        ]
        for pos, vel, spin in cases:
            s = BallState(np.array(pos), np.array(vel), np.array(spin))
            a, _ = w.fly(s, 0.0, 2.5, stop_on=("table", "floor"))
            b, _ = w.fly(s, 0.0, 2.5, stop_on=("table", "floor"), dt=MAX_FREE_DT)
            assert [e.kind for e in a.events] == [e.kind for e in b.events] and a.events
            for ea, eb in zip(a.events, b.events):
                assert abs(ea.t - eb.t) < 1e-7 and np.linalg.norm(ea.pos - eb.pos) < 1e-6
        assert any(e.kind == "net" for e in a.events)
        with pytest.raises(ValueError, match="dt must be in"):
            w.fly(s, 0.0, 1.0, dt=0.01)
        with pytest.raises(ValueError, match="fast path only"):
            w.fly(s, 0.0, 1.0, on_step=lambda *x: None, dt=0.001)


def _plane_event(t, y):
    return y[2] - (TABLE_Z + R)


_plane_event.terminal = True
_plane_event.direction = -1


@pytest.mark.parametrize(
    "start",
    [
        ([-1.0, 0.1, 0.4], [-4.0, 0.5, 1.0], [0.0, 150.0, 20.0]),  # long, past the opponent's end line
        ([0.5, 0.3, 0.3], [-1.0, 3.0, 0.5], [0.0, 0.0, -200.0]),  # wide, past the side line
    ],
)
def test_off_table_stop_is_the_plane_crossing_of_an_independent_integration(start):
    """A ball coming down beside the table stops where its centre crosses z = TABLE_Z + r (solve_ivp event)."""
    s0 = BallState(*start)
    with BallWorld(WorldConfig(max_duration=2.0)) as w:
        traj, final = w.fly(s0, 0.0, 2.0, stop_on=("table", "floor", OFF_TABLE), dt=0.002)
    assert traj.stop_reason == OFF_TABLE and traj.events == []
    assert abs(final.pos[0]) > ROBOT_END_X + R or abs(final.pos[1]) > HALF_WIDTH + R
    y0 = np.concatenate([s0.pos, s0.vel, s0.spin])
    ref = solve_ivp(
        reference_rhs(True, True, True, 0.005),
        (0, 2.0),
        y0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        events=_plane_event,
    )
    t_ref, y_ref = ref.t_events[0][0], ref.y_events[0][0]
    assert abs(traj.t[-1] - t_ref) < 1e-8
    assert np.linalg.norm(final.pos - y_ref[0:3]) < 1e-7
    assert np.linalg.norm(final.vel - y_ref[3:6]) < 1e-6


def test_off_table_stop_leaves_bounces_and_low_starts_alone():
    with BallWorld() as w:
        # comes down on the table: a bounce, not an off-table stop
        traj, _ = w.fly(
            BallState([-1.0, 0.0, 0.4], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            0.0,
            2.0,
            stop_on=("table", "floor", OFF_TABLE),
        )
        assert traj.stop_reason == "table" and traj.events[0].kind == "table"
        # already below the playing surface beside the table: only the floor ends it
        traj, final = w.fly(
            BallState([1.6, 0.0, -0.1], [1.0, 0.0, 0.5], [0.0, 0.0, 0.0]),
            0.0,
            2.0,
            stop_on=("table", "floor", OFF_TABLE),
        )
        assert traj.stop_reason == "floor"
        with pytest.raises(ValueError, match="fast path"):
            w.fly(
                BallState([-1.0, 0.0, 0.4], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
                0.0,
                0.1,
                stop_on=(OFF_TABLE,),
                on_step=lambda *a: None,
            )


CLEAR_CASES = [
    # serve-like: over the net, bounce, up and away
    ([-1.5, 0.1, 0.25], [6.0, -0.2, 1.2], [0.0, 0.0, 0.0]),
    # fast (15 m/s) and low: clips the net's top edge
    ([-1.0, 0.0, NET_HEIGHT_ + 0.01], [15.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    # a return with top- and sidespin onto the opponent's half
    ([1.5, -0.2, 0.3], [-6.5, 0.6, 1.4], [-60.0, 150.0, 40.0]),
    # a lob
    ([1.5, 0.0, 0.1], [-3.0, 0.1, 4.5], [0.0, -80.0, 0.0]),
]


@pytest.mark.parametrize("start", CLEAR_CASES)
def test_clear_steps_give_the_contacts_of_1khz_flights(start):
    """4 ms steps away from the net and the table (clear_steps = 2 at 2 ms) against 1 ms steps: the same
    contacts, times within 1e-9 s and positions within 1e-7 m; every sample on the 2 ms grid."""
    s0 = BallState(*start)
    stop = ("second_bounce",)
    with BallWorld(WorldConfig(max_duration=2.0)) as w:
        fine, f_end = w.fly(s0, 0.0, 2.0, stop_on=stop, dt=0.001)
        coarse, c_end = w.fly(s0, 0.0, 2.0, stop_on=stop, dt=0.002, clear_steps=2)
    assert [e.kind for e in coarse.events] == [e.kind for e in fine.events] and fine.events
    for a, b in zip(coarse.events, fine.events):
        assert abs(a.t - b.t) < 1e-9 and np.linalg.norm(a.pos - b.pos) < 1e-7
    assert np.linalg.norm(c_end.pos - f_end.pos) < 1e-7
    k = (coarse.t[:-1] - coarse.t[0]) / 0.002
    assert np.allclose(k, np.round(k), atol=1e-9)
    steps = np.diff(coarse.t[:-1])
    assert steps.max() == pytest.approx(0.004) and len(coarse.t) < 0.8 * len(fine.t) / 2


def test_clear_steps_are_checked():
    with BallWorld() as w:
        s0 = BallState([-1.0, 0.0, 0.4], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        for bad, dt in ((3, 0.002), (0, 0.002), (2.0, 0.002)):
            with pytest.raises(ValueError, match="clear_steps"):
                w.fly(s0, 0.0, 0.5, dt=dt, clear_steps=bad)
        with pytest.raises(ValueError, match="fast path"):
            w.fly(s0, 0.0, 0.1, clear_steps=2, on_step=lambda *a: None)


def test_the_world_model_fitted_to_frames_predicts_the_bounce_of_a_strongly_spinning_serve():
    """pingpong_env.world.calibration.predict_by_fit (eval-predictor's ``world_fit`` rows): on serve 4 of backspin seed
    4242 (257 rad/s of backspin, launched slightly downwards) the fit from the frames' quadratic alone falls in the
    mirrored minimum (launched upwards with topspin; its bounce 1.3 m short, on the opponent's half); with the
    spinless fit's starts as well, the bounce of the camera's noisy frames up to the virtual plane is within 3 cm
    of the world's and, from noise-free frames, within 1 mm."""
    from pingpong_env.world.calibration import fit_state, predict_by_fit
    from pingpong_env.world.dataset import collect
    from pingpong_env.world.flight import FlightIntegrator
    from predictor.commands import trajectories_from_dataset

    ds = collect(5, "backspin", 4242)
    a, rec = ds.arrays, ds[4]
    t, p = trajectories_from_dataset(ds)[4]
    m = t <= a["v_t"][4]
    flight = FlightIntegrator()
    true_bounce = a["r_pos"][4]
    quad_only = fit_state(t[m], p[m], flight)
    assert quad_only[5] > 0.0 > rec.true_vel[0][2]  # the mirrored minimum this test guards against
    bounce, hit = predict_by_fit(t[m], p[m], flight, 1.37)
    assert np.linalg.norm(bounce[:2] - true_bounce[:2]) < 0.03
    assert hit is not None and abs(hit[0] - 1.37) < 1e-6
    exact = rec.frame_true[m]
    bounce, _ = predict_by_fit(t[m], exact, flight, 1.37)
    assert np.linalg.norm(bounce[:2] - true_bounce[:2]) < 1e-3


def test_the_world_fit_with_the_corkscrew_spin_free_is_exact_on_a_mixed_serve_that_carries_it():
    """predict_by_fit(along=True): serve 1 of mixed seed 4242 carries 299 rad/s about its horizontal direction of
    flight and is launched upwards at 3.8 m/s, so that spin bends it sideways (m x v through the vertical velocity).
    From the noise-free frames up to the virtual plane the fit of all three spin components puts the bounce within
    1 mm of the world's; the fit of the two across the flight (the corkscrew held at 0) misses it by over 10 cm."""
    from pingpong_env.world.calibration import predict_by_fit, topspin_axis
    from pingpong_env.world.dataset import collect
    from pingpong_env.world.flight import FlightIntegrator
    from predictor.commands import trajectories_from_dataset

    ds = collect(2, "mixed", 4242)
    a, rec = ds.arrays, ds[1]
    fwd = np.cross(topspin_axis(rec.true_vel[0]), [0.0, 0.0, 1.0])
    assert abs(float(rec.true_spin[0] @ fwd)) > 250.0 and rec.true_vel[0][2] > 3.0  # the case this test is about
    t, _ = trajectories_from_dataset(ds)[1]
    m = t <= a["v_t"][1]
    flight, true_bounce = FlightIntegrator(), a["r_pos"][1]
    three, _ = predict_by_fit(t[m], rec.frame_true[m], flight, 1.37, along=True)
    two, _ = predict_by_fit(t[m], rec.frame_true[m], flight, 1.37)
    assert np.linalg.norm(three[:2] - true_bounce[:2]) < 1e-3
    assert np.linalg.norm(two[:2] - true_bounce[:2]) > 0.1


def test_the_world_fit_flies_the_aerodynamics_it_is_given():
    """world_fit_method(config=...) (scripts/mpi_spin_decay.py): a topspin ball (150 rad/s) flown by a world whose
    spin decays at 3 1/s, its noise-free frames of the first 60 % of the flight before the bounce: the fit through
    that world puts the bounce where the flight does (0.5 mm); through the default world (0.005 1/s), whose lift
    does not fall off, over 1 cm short, the sign of the MPI topspin balls' error."""
    import dataclasses

    from pingpong_env.cli.data import world_fit_method
    from pingpong_env.world.aero import AeroParams
    from pingpong_env.world.flight import FlightIntegrator, WorldConfig

    cfg = WorldConfig(aero=dataclasses.replace(AeroParams(), spin_decay=3.0))
    ts, ss, ev, _ = FlightIntegrator(cfg).run((-1.5, 0.0, 0.25, 5.5, 0.0, 0.8, 0.0, 150.0, 0.0), 0.0, 1.5)
    bounce = next(e for e in ev if e.kind == "table")
    t, p = np.asarray(ts)[::8], np.asarray(ss)[::8, 0:3]
    seen = t <= 0.6 * bounce.t
    same, _ = world_fit_method(drag=True, config=cfg).predict(t[seen], p[seen])
    default, _ = world_fit_method(drag=True).predict(t[seen], p[seen])
    assert np.linalg.norm(same[:2] - bounce.pos[:2]) < 5e-4
    assert default[0] - bounce.pos[0] < -0.01
