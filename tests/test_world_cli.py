"""``pingpong simulate`` JSON contract, plot, bad input; ``pingpong bench`` run as a user runs it."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from agents.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_json_contract(tmp_path):
    png = tmp_path / "s.png"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.cli",
            "simulate",
            "--serve",
            "backspin",
            "--seed",
            "2",
            "--json",
            "--out",
            str(png),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert set(d["serve"]) == {"pos", "vel", "spin"}
    tr = d["trajectory"]
    n = len(tr["t"])
    assert n > 100 and len(tr["pos"]) == len(tr["vel"]) == len(tr["spin"]) == n
    assert tr["t"][1] - tr["t"][0] == pytest.approx(0.001)
    assert d["events"][0]["kind"] == "table"
    assert set(d["events"][0]) >= {"kind", "t", "pos", "vel_in", "vel_out", "spin_in", "spin_out"}
    assert len(d["frames"]["t"]) == len(d["frames"]["pos"]) > 10
    assert png.exists() and png.stat().st_size > 10_000


def test_simulate_plot_flag_is_the_out_flag_with_a_warning(tmp_path, capsys):
    old, new = tmp_path / "old.png", tmp_path / "new.png"
    argv = ["simulate", "--pos", "-1.5", "0", "0.3", "--vel", "5", "0", "1", "--json"]
    with pytest.warns(FutureWarning, match="'--plot' is deprecated.*use '--out'"):
        assert main([*argv, "--plot", str(old)]) == 0
    assert json.loads(capsys.readouterr().out)["plot"] == str(old)
    assert main([*argv, "--out", str(new)]) == 0
    assert json.loads(capsys.readouterr().out)["plot"] == str(new)
    assert old.read_bytes() == new.read_bytes()


def test_simulate_exact_serve_and_rate(capsys):
    rc = main(["simulate", "--pos", "-1.5", "0", "0.3", "--vel", "5", "0", "1", "--rate", "100", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["serve"]["vel"] == [5.0, 0.0, 1.0]
    assert d["trajectory"]["t"][1] == pytest.approx(0.01)


@pytest.mark.parametrize(
    "argv,msg",
    [
        (["--serve", "lob"], "unknown serve preset"),
        (["--duration", "-1"], "--duration"),
        (["--pos", "-1.5", "0", "nan", "--vel", "5", "0", "1"], "finite"),
        (["--pos", "-1.5", "0", "0.3", "--vel", "99", "0", "1"], "speed"),
        (["--pos", "-1.5", "0", "0.3"], "--vel"),
        (["--rate", "0"], "--rate"),
    ],
)
def test_simulate_bad_input(argv, msg, capsys):
    rc = main(["simulate", *argv, "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 2 and msg in d["error"]


BENCH_KEYS = (
    "physics_steps_per_s",
    "lockstep_steps_per_s",
    "bare_steps_per_s",
    "physics_to_bare_ratio",
    "serves_per_s",
    "serve_steps_mean",
    "predictor_update_us",
    "predictor_update_cpu_us",
    "predictor_batch_us_per_traj",
    "kf10_us",
    "predictor_update_per_kf10",
    "stroke_episodes_per_s",
    "scripted_act_ms",
    "replan_episodes_per_s",
    "replan_decisions_per_episode",
    "replan_every3_episodes_per_s",
    "scripted_replan_act_ms",
    "vec_speedup_2",
    "vec_speedup_2_constant_env",
    "cpu_parallel_speedup_2",
    "scripted_return_rate_paper",
    "scripted_return_rate_mixed",
    "scripted_return_rate_paper_oracle",
    "scripted_return_rate_mixed_oracle",
)


@pytest.mark.slow
def test_pingpong_bench_quick_runs_and_its_counts_match_independent_runs(capsys):
    """``pingpong bench --quick --json`` as a user runs it: every figure present and finite (speeds are not
    judged here: CI shares the machine); the figures that are counts, not speeds, are re-measured independently:
    the scripted controller's return rates by ``pingpong evaluate`` on the same seeds, the serve acceptance rates
    and the mean flight length by sampling and flying the same serves again."""
    import math

    import numpy as np

    from pingpong_env.world.flight import BallWorld
    from pingpong_env.world.serves import PRESETS, ServeSampler

    out = subprocess.run(
        [sys.executable, "-m", "agents.cli", "bench", "--quick", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "pybullet build time" not in out.stdout + out.stderr  # PyBullet's banner stays out of the output
    r = json.loads(out.stdout)
    for k in BENCH_KEYS + tuple(f"serve_acceptance_{p}" for p in PRESETS):
        assert isinstance(r[k], float) and math.isfinite(r[k]) and r[k] >= 0, k
    for serve, obs_mode in (("paper", "adaptive"), ("mixed", "adaptive"), ("paper", "oracle"), ("mixed", "oracle")):
        assert (
            main(
                [
                    "evaluate",
                    "--policy",
                    "scripted",
                    "--env",
                    "PingPong-v0",
                    "--obs-mode",
                    obs_mode,
                    "--serve",
                    serve,
                    "--episodes",
                    "40",
                    "--seed",
                    "0",
                    "--json",
                ]
            )
            == 0
        )
        ev = json.loads(capsys.readouterr().out)
        key = f"scripted_return_rate_{serve}" + ("_oracle" if obs_mode == "oracle" else "")
        assert r[key] == pytest.approx(ev["return_rate"], abs=1e-12), key
    for preset in PRESETS:
        sampler = ServeSampler(preset, np.random.default_rng(0))
        sampler.sample_many(10)
        assert r[f"serve_acceptance_{preset}"] == pytest.approx(sampler.acceptance_rate), preset
    serves = ServeSampler("paper", np.random.default_rng(0)).sample_many(20)
    with BallWorld() as world:
        steps = [len(world.simulate(s)) - 1 for s in serves]
    assert r["serve_steps_mean"] == pytest.approx(np.mean(steps))


def test_env_bench_vec_speedup_is_the_median_of_its_pairs():
    """Invariants of the paired-chunk measurement that hold however loaded the machine is."""
    from pingpong_env.cli.bench_env import vec_speedup

    r = vec_speedup(3, 4, control_s=0.002)
    assert r["vec_pairs"] == 3 and r["vec_speedup_2_min"] <= r["vec_speedup_2"] <= r["vec_speedup_2_max"]
    assert min(r["vec_episodes_per_s_1"], r["vec_episodes_per_s_2"], r["dummy_vec_episodes_per_s_1"]) > 0
    # the slower worker of each step costs at least the mean of the two, chunk by chunk and so in the median
    assert r["vec_worker_pair_max_ms_2"] >= r["vec_worker_episode_ms_2"] > 0
    assert r["vec_pair_max_loss_2"] >= 0 and r["vec_pair_max_loss_2_constant_env"] >= 0
    # a worker's episodes happen inside the chunk that the parent times: an episode costs less than its whole step
    assert r["vec_worker_episode_ms_1"] < 1e3 / r["vec_episodes_per_s_1"]
    assert r["dummy_episode_ms_1"] < 1e3 / r["dummy_vec_episodes_per_s_1"]


def test_compute_clock_times_each_step_to_the_end_of_the_reset_after_it():
    import gymnasium as gym

    from pingpong_env.cli.bench_env import ComputeClock, ConstantCostEnv

    now = [0.0]  # a clock that moves only when the env does its work: step 2 s, reset 1 s

    class Timed(ConstantCostEnv):
        def step(self, action):
            now[0] += 2.0
            return super().step(action)

        def reset(self, *, seed=None, options=None):
            now[0] += 1.0
            return super().reset(seed=seed, options=options)

    env = ComputeClock(Timed(1), clock=lambda: now[0])
    env.reset(seed=0)  # a reset without a step before it is not timed
    assert env.take() == []
    for _ in range(3):
        env.step(env.action_space.sample())
        env.reset()
    env.step(env.action_space.sample())  # a step whose reset has not come yet is not counted
    assert env.take() == [3.0, 3.0, 3.0]
    assert env.take() == [] and isinstance(env, gym.Wrapper)


def test_constant_cost_env_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    from pingpong_env.cli.bench_env import ConstantCostEnv

    check_env(ConstantCostEnv(10), skip_render_check=True)
