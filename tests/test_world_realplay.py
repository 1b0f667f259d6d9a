"""Real ball states as serves (pingpong_env.world.realplay): the frame mapping, the seeded draws, their legality,
a user's file and its errors, and the shipped data's licence notice."""

import zlib

import numpy as np
import pytest

from pingpong_env.world import realplay as rp
from pingpong_env.world.flight import BallWorld
from pingpong_env.world.scene import HALF_WIDTH, NET_HEIGHT, ROBOT_END_X
from pingpong_env.world.serves import PRESETS, ServeSampler, real_play_counts

R = 0.02
HEADER = ",".join(rp.COLUMNS)


@pytest.fixture(scope="module")
def world():
    with BallWorld() as w:
        yield w


def _row(id_, pos, vel, spin):
    return np.array([id_, *pos, *vel, *spin], float)


def test_mapping_is_a_proper_rotation_towards_the_robot():
    m = rp.DM_TO_WORLD
    assert np.allclose(m @ m.T, np.eye(3)) and np.isclose(np.linalg.det(m), 1.0)
    assert np.isclose(np.linalg.det(m @ rp.MIRROR), 1.0)
    # a ball flying towards -y_dm (DeepMind's serves): world x = -y_dm, y = x_dm, z = z_dm, spin alike
    pos, vel, spin, mir = rp.to_world(_row(0, (0.1, 1.2, 0.3), (0.5, -5.0, 1.0), (10.0, 20.0, 30.0)))
    assert not mir[0]
    assert np.allclose(pos[0], [-1.2, 0.1, 0.3]) and np.allclose(vel[0], [5.0, 0.5, 1.0])
    assert np.allclose(spin[0], [-20.0, 10.0, 30.0])
    assert vel[0][0] > 0  # towards the robot (+x)
    # topspin stays topspin: about z x d for the direction of flight d (d = -y_dm: +x_dm; in the world +y)
    _, v, w, _ = rp.to_world(_row(0, (0, 1.2, 0.3), (0, -5.0, 0), (50.0, 0, 0)))
    d = v[0] / np.linalg.norm(v[0])
    assert np.allclose(w[0] / 50.0, np.cross([0, 0, 1], d))
    # the Magnus force's direction w x v maps like a vector (handedness kept), mirrored states too
    for vy in (-5.0, 5.0):
        r = _row(0, (0.2, -np.sign(vy) * 1.0, 0.3), (0.7, vy, 1.1), (13.0, -21.0, 34.0))
        _, v, w, mir = rp.to_world(r)
        rot = m @ rp.MIRROR if vy > 0 else m
        assert mir[0] == (vy > 0)
        assert np.allclose(np.cross(w[0], v[0]), rot @ np.cross(r[7:10], r[4:7]))
        assert v[0][0] > 0


def test_mirror_turns_a_shot_flying_away_by_180_degrees_about_z():
    pos, vel, spin, mir = rp.to_world(_row(0, (0.2, -1.0, 0.3), (0.5, 5.0, 1.0), (10.0, 20.0, 30.0)))
    assert mir[0]
    assert np.allclose(pos[0], [-1.0, -0.2, 0.3]) and np.allclose(vel[0], [5.0, -0.5, 1.0])
    assert np.allclose(spin[0], [20.0, -10.0, 30.0])


def test_split_halves_the_files_and_the_parts_are_disjoint():
    for kind, n in (("serves", 2704), ("rallies", 9162)):
        ev, fit, every = (rp.load_dm(kind, p) for p in ("eval", "fit", "all"))
        assert ev.rows + fit.rows == every.rows == n
        assert not set(ev.ids) & set(fit.ids) and set(ev.ids) | set(fit.ids) == set(every.ids)
        assert all(zlib.crc32(str(int(i)).encode()) % 2 == 1 for i in ev.ids[:50])
        assert 0.45 < ev.rows / n < 0.55
    assert rp.load_dm("serves", "all").mirrored_rows == 0  # serves all fly towards -y_dm
    assert rp.load_dm("rallies", "all").mirrored_rows == 748


def _shipped_rows(kind):
    return np.loadtxt(rp.data_dir() / f"{kind}.csv", delimiter=",", skiprows=1)


def test_draws_are_reproducible_by_seed_and_real_held_out_rows():
    rows = {int(r[0]): r for r in _shipped_rows("rallies")}
    a = ServeSampler("dm_rally", np.random.default_rng(3))
    sa = a.sample_many(5)
    sb = ServeSampler("dm_rally", np.random.default_rng(3)).sample_many(5)
    sc = ServeSampler("dm_rally", np.random.default_rng(4)).sample_many(5)
    dump = [np.concatenate([s.pos, s.vel, s.spin]) for s in sa]
    assert np.array_equal(dump, [np.concatenate([s.pos, s.vel, s.spin]) for s in sb])
    assert not np.array_equal(dump, [np.concatenate([s.pos, s.vel, s.spin]) for s in sc])
    for s in sa:  # each is a shipped row of the held-out part, mapped by x = -y_dm, y = x_dm (or mirrored)
        match = [i for i, r in rows.items() if np.allclose(abs(r[[2, 1, 3]]), abs(s.pos))]
        assert len(match) == 1
        r = rows[match[0]]
        sign = 1.0 if r[5] < 0 else -1.0
        assert np.allclose(s.pos, [-sign * r[2], sign * r[1], r[3]])
        assert np.allclose(s.vel, [-sign * r[5], sign * r[4], r[6]])
        assert np.allclose(s.spin, [-sign * r[8], sign * r[7], r[9]])
        assert zlib.crc32(str(match[0]).encode()) % 2 == 1


def test_dm_serve_starts_after_its_own_bounce_on_the_servers_half(world):
    sampler = ServeSampler("dm_serve", np.random.default_rng(5))
    s = sampler.sample()
    raw = sampler.real.states.serve(sampler.real.last_index)
    traj = world.simulate(raw)
    first = traj.events[0]
    assert first.kind == "table" and first.pos[0] < 0  # the real serve bounces on the server's half first
    p, v, w = traj.at(first.t + rp.OWN_BOUNCE_DT)
    assert np.allclose(s.pos, p[0], atol=1e-4) and np.allclose(s.vel, v[0], atol=1e-2)
    assert s.pos[0] < 0 and s.vel[2] > 0


@pytest.mark.parametrize("preset", ["dm_serve", "dm_rally"])
def test_real_presets_are_legal_serves(preset, world):
    assert preset in PRESETS
    sampler = ServeSampler(preset, np.random.default_rng(7))
    serves = sampler.sample_many(12)
    assert 0.05 < sampler.acceptance_rate <= 1.0
    for s in serves:
        assert s.pos[0] < 0 and s.vel[0] > 0  # on the opponent's side, flying towards the robot
        traj = world.simulate(s)  # an independent flight (PyBullet's world, 1 ms) of the drawn state
        i = int(np.argmax(traj.pos[:, 0] >= 0.0))
        assert traj.pos[i, 2] > NET_HEIGHT + R - 0.01
        kinds = [e.kind for e in traj.events]
        first = traj.events[0]
        assert first.kind == "table" and 0 < first.pos[0] <= ROBOT_END_X and abs(first.pos[1]) <= HALF_WIDTH
        assert kinds[:2] in (["table"], ["table", "floor"])


def _write(tmp_path, lines, name="states.csv"):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


GOOD = [
    "7,0.279889,1.48129,0.407719,-0.328807,-4.65849,-2.28064,1.91916,5.53169,10.7561",  # shipped serve 0
    "2704,0.06,0.88,0.52,0.78,-5.55,0.52,62.81,-5.84,-7.62",  # shipped rally 2704
]


def test_user_file_via_set_is_drawn_by_seed(tmp_path):
    from pingpong_env.task import HittingTask, parse_task_settings, task_config_with

    path = _write(tmp_path, [HEADER, *GOOD])
    cfg = task_config_with(parse_task_settings([f"serve.file={path}"]))
    assert cfg.serve_file == str(path)
    assert real_play_counts(str(path), legal=False) == {"rows": 2, "mapped": 2, "mirrored": 0, "dropped": 0, "kept": 2}
    task = HittingTask(cfg)
    try:
        eps = [task.new_episode(np.random.default_rng(k)) for k in range(4)]
        again = task.new_episode(np.random.default_rng(0))
    finally:
        task.close()
    assert np.array_equal(eps[0].serve.pos, again.serve.pos)
    # the rally row is legal as given; the serve row enters 20 ms after its own bounce (x > -1.37)
    rally = rp.to_world(np.array([float(v) for v in GOOD[1].split(",")]))[0][0]
    assert any(np.allclose(e.serve.pos, rally) for e in eps)
    assert all(e.serve.pos[0] < 0 for e in eps)


@pytest.mark.parametrize(
    "lines, where",
    [
        ([HEADER.replace(",w_vel_z", ""), "1,0,1.2,0.3,0,-5,1,0,0"], "w_vel_z"),
        ([HEADER, GOOD[0], "8,0.1,1.2,0.3,0.5,nan,1,0,0,0"], "row 2 (line 3), column vel_y"),
        ([HEADER, "8,0.1,1.2,0.3,0.5,-5,inf,0,0,0"], "row 1 (line 2), column vel_z"),
        ([HEADER, "8,0.1,1.2,0.3,0.5,-5,1,0,abc,0"], "row 1 (line 2), column w_vel_y"),
        ([HEADER, "8,0.1,1.2,0.3,0.5,-5,1,0,0"], "row 1 (line 2), column w_vel_z"),
        ([HEADER, GOOD[0], GOOD[1], "9,0.1,1.2,0.3,0.5,8,6,0,0,0"], "row 3 (line 4), columns vel_x, vel_y, vel_z"),
        ([HEADER, "9,0.1,1.2,-0.1,0.5,-5,1,0,0,0"], "row 1 (line 2), column pos_z"),
        ([HEADER, "9,0.1,9.0,0.3,0.5,-5,1,0,0,0"], "row 1 (line 2), column pos_y"),
    ],
)
def test_bad_file_names_row_and_column(tmp_path, lines, where):
    from pingpong_env.task import TaskConfig

    path = _write(tmp_path, lines)
    with pytest.raises(ValueError, match=where.replace("(", r"\(").replace(")", r"\)")):
        rp.load_file(path)
    with pytest.raises(ValueError, match="serve file"):
        TaskConfig(serve_file=str(path))


def test_unreachable_state_is_reported(tmp_path):
    # flying up and away towards the robot at 15 m/s: it comes down far beyond the robot's end
    path = _write(tmp_path, [HEADER, GOOD[1], "9,0.0,1.2,0.3,0.0,-15,4,0,0,0"])
    with pytest.raises(ValueError, match=r"row 2 \(line 3\).*cannot reach the table.*off the table"):
        rp.load_file(path)


def test_shipped_readme_holds_the_licence_notice():
    text = (rp.data_dir() / "README.md").read_text()
    for s in ("CC-BY 4.0", "creativecommons.org/licenses/by/4.0", "D'Ambrosio", "2408.03906", "ICRA 2025"):
        assert s in text
    assert (rp.data_dir() / "serves.csv").stat().st_size < 2_000_000
    assert (rp.data_dir() / "rallies.csv").stat().st_size < 2_000_000


def test_launch_stats_of_the_shipped_states_match_their_readme():
    """The shared data's README measured the real states: serves 5.5 m/s (4.3-7.1), 23 rad/s (5-57), spin parameter
    0.08 (0.02-0.20); rallies 5.5 (3.9-7.8), 54 (15-104), 0.20 (0.06-0.35). The mapping keeps the norms."""
    from pingpong_env.world.serves import launch_stats

    for kind, want in (
        ("serves", {"speed": (5.5, 4.3, 7.1), "spin": (23, 5, 57), "spin_parameter": (0.08, 0.02, 0.20)}),
        ("rallies", {"speed": (5.5, 3.9, 7.8), "spin": (54, 15, 104), "spin_parameter": (0.20, 0.06, 0.35)}),
    ):
        st = rp.load_dm(kind, "all")
        got = launch_stats([st.serve(i) for i in range(len(st))])
        for k, w in want.items():
            assert np.allclose(got[k], w, rtol=0.06, atol=0.006), (kind, k, got[k])
