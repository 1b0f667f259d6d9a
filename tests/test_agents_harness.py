"""Training harness mechanics on a tiny one-step env and Pendulum: files, resume, Ctrl-C, corrupt checkpoints,
seeded evaluation."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from agents.cli import main as cli_main
from agents.config import TrainConfig
from agents.evaluation import run_episodes, wilson_interval
from agents.models import ModelPolicy, load_model
from agents.training import train

ROOT = Path(__file__).resolve().parent.parent


class OneStepTarget(gym.Env):
    """Contextual bandit: observe a target in [-1, 1]^2, answer with a point; returned if within 0.25."""

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._target = np.zeros(2, np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._target = self.np_random.uniform(-1, 1, 2).astype(np.float32)
        return self._target.copy(), {}

    def step(self, action):
        err = float(np.linalg.norm(np.clip(action, -1, 1) - self._target))
        outcome = "return" if err < 0.25 else ("out" if err < 1.5 else "miss")
        info = {"outcome": outcome, "hit": outcome != "miss", "landing_error_m": err if outcome != "miss" else np.nan}
        return self._target.copy(), -err, True, False, info


ENV_ID = "AgentsTestOneStep-v0"
if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=OneStepTarget, max_episode_steps=1)

HP = {
    "n_timesteps": 300,
    "policy": "MlpPolicy",
    "learning_starts": 50,
    "batch_size": 64,
    "gamma": 0.0,
    "train_freq": 1,
    "gradient_steps": 1,
    "policy_kwargs": {"net_arch": [32, 32]},
}


def _cfg(tmp_path: Path, **kw) -> TrainConfig:
    base = dict(
        env_id=ENV_ID,
        algo="sac",
        seed=3,
        out=str(tmp_path / "run"),
        hyperparams=dict(HP),
        eval_episodes=20,
        progress=False,
    )
    base.update(kw)
    return TrainConfig(**base)


def test_train_writes_its_files_and_resume_continues_steps_and_replay_buffer(tmp_path):
    cfg = _cfg(tmp_path, eval_every=100, checkpoint_every=150)
    t0 = time.perf_counter()
    res = train(cfg)
    wall_s = time.perf_counter() - t0
    run = Path(res.run_dir)
    assert res.finished and not res.interrupted and res.num_timesteps == 300 and res.episodes == 300
    for name in (
        "config.yaml",
        "versions.json",
        "model.zip",
        "best_model.zip",
        "evaluations.csv",
        "train_episodes.csv",
        "timing.json",
        "state.json",
    ):
        assert (run / name).is_file(), name
    assert list((run / "tb").rglob("events.out.tfevents.*")), "no TensorBoard event file"
    assert TrainConfig.from_dict(yaml.safe_load((run / "config.yaml").read_text())) == cfg
    v = json.loads((run / "versions.json").read_text())
    for key in ("python", "numpy", "torch", "stable_baselines3", "gymnasium", "git_commit"):
        assert key in v
    evals = list(csv.DictReader((run / "evaluations.csv").open()))
    assert [int(r["timesteps"]) for r in evals] == [0, 100, 200, 300]
    # best_model.zip is the evaluation with the best score; the state says after how many episodes
    st = json.loads((run / "state.json").read_text())
    scores = [float(r["return_rate"]) for r in evals]
    assert st["best_episode"] in [int(r["episodes"]) for r in evals]
    assert float(evals[[int(r["episodes"]) for r in evals].index(st["best_episode"])]["return_rate"]) == max(scores)
    from agents.evaluation import evaluate
    from agents.report import report

    summary, _ = evaluate(run, episodes=3)  # best_model.zip, as the main job evaluates it
    assert f"saved after {st['best_episode']} training episodes" in report(run, summary, summary)
    rows = list(csv.DictReader((run / "train_episodes.csv").open()))
    assert len(rows) == 300 and {r["outcome"] for r in rows} <= {"return", "out", "miss"}
    # timing.json: other_s is the total less the measured parts (clamped at 0), so check the measured parts
    # against the total and the total against this test's own clock; inequalities only, nothing about speed
    t = json.loads((run / "timing.json").read_text())
    assert t == res.timing
    measured = t["env_s"] + t["learner_update_s"] + t["eval_s"] + t["checkpoint_s"]
    assert all(t[k] >= 0 for k in ("total_s", "env_s", "learner_update_s", "eval_s", "checkpoint_s", "other_s"))
    assert measured <= t["total_s"] + 1e-9  # the parts are disjoint stretches of the total
    assert t["env_s"] > 0 and t["learner_update_s"] > 0 and t["eval_s"] > 0 and t["checkpoint_s"] > 0
    assert t["total_s"] <= wall_s
    assert t["env_steps"] == 300
    ckpts = sorted((run / "checkpoints").glob("ckpt_*.zip"))
    assert {p.name for p in ckpts} == {"ckpt_150.zip", "ckpt_300.zip"}
    assert (run / "checkpoints" / "ckpt_300_replay.pkl").is_file()

    res2 = train(resume=run, extra_timesteps=100)
    assert res2.finished and res2.num_timesteps == 400 and res2.episodes == 400
    model = load_model(run / "checkpoints" / "ckpt_400.zip")
    model.load_replay_buffer(run / "checkpoints" / "ckpt_400_replay.pkl")
    assert model.num_timesteps == 400 and model.replay_buffer.size() == 400  # buffer carried over, not restarted
    assert len(list(csv.DictReader((run / "train_episodes.csv").open()))) == 400
    # a finished run is not silently overwritten
    with pytest.raises(ValueError, match="already holds a run; use --resume"):
        train(_cfg(tmp_path))


class DiesAtStep(OneStepTarget):
    """The bandit, but the process dies (no Ctrl-C, no clean-up) at its DIES_AT_STEP-th step over all instances."""

    steps = 0

    def step(self, action):
        DiesAtStep.steps += 1
        if DiesAtStep.steps >= int(os.environ.get("DIES_AT_STEP", "0")) > 0:
            os._exit(137)
        return super().step(action)


DIES_ID = "AgentsTestDiesAtStep-v0"
if DIES_ID not in gym.registry:
    gym.register(DIES_ID, entry_point=DiesAtStep, max_episode_steps=1)


def test_an_episode_budget_checkpoints_every_fifth_and_a_killed_run_resumes_without_duplicate_rows(tmp_path):
    # The step bound (n_timesteps 300) is 3x what the 100 episodes take: checkpoints follow the episodes
    # (20, 40, ...), not a fifth of the steps (60, 120, ...), so a run killed before its end has one.
    out = tmp_path / "run"
    script = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'tests')!r}); import test_agents_harness as t; "
        f"from agents.training import train; from pathlib import Path; "
        f"train(t._cfg(Path({str(tmp_path)!r}), env_id=t.DIES_ID, episodes=100, eval_episodes=5, "
        f"eval_every_episodes=10))"
    )
    # a step per training episode + 5 per evaluation (at 0, 10, ...): the evaluation after episode 90 is logged
    # (and the training log flushed), the run dies in episode 95, its newest checkpoint is the one after episode 80
    proc = subprocess.run(
        [sys.executable, "-c", script],
        cwd=ROOT,
        env=dict(os.environ, DIES_AT_STEP="145"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 137, proc.stderr[-3000:]
    state = json.loads((out / "state.json").read_text())
    assert state["episodes"] == 80 and not state["finished"]
    assert sorted(p.name for p in (out / "checkpoints").glob("ckpt_*.zip")) == [f"ckpt_{n}.zip" for n in (40, 60, 80)]

    def column(name, key):
        with (out / name).open(newline="") as fh:
            return [int(r[key]) for r in csv.DictReader(fh)]

    assert column("train_episodes.csv", "episode")[-1] >= 90 and column("evaluations.csv", "episodes")[-1] == 90
    res = train(resume=out)
    assert res.finished and res.episodes == 100
    assert column("train_episodes.csv", "episode") == list(range(1, 101))
    assert column("evaluations.csv", "episodes") == list(range(0, 101, 10))


def test_episode_budget_stops_exactly(tmp_path):
    res = train(_cfg(tmp_path, episodes=120, eval_episodes=0))
    assert res.episodes == 120 and res.num_timesteps == 120


def test_training_learns_the_bandit(tmp_path):
    """Independent check that the loop really learns: a random policy returns ~5 % (0.25-disc / 4 area)."""
    hp = dict(HP, n_timesteps=800, learning_rate=3e-3)
    res = train(_cfg(tmp_path, hyperparams=hp, eval_episodes=100, eval_every=800))
    assert res.last_eval["return_rate"] > 0.5


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """One finished 300-step SAC run on the bandit without evaluations, trained once for the tests that read it (a
    test that corrupts its files works on a copy)."""
    return Path(train(_cfg(tmp_path_factory.mktemp("tiny"), eval_episodes=0)).run_dir)


def test_corrupt_checkpoint_gives_clear_error(tmp_path, tiny_run):
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))  # this test corrupts its files
    ck = run / "checkpoints" / "ckpt_300.zip"
    data = ck.read_bytes()
    ck.write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(ValueError, match=r"checkpoint .*ckpt_300.zip is corrupt"):
        train(resume=run, extra_timesteps=10)
    ck.write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match=r"checkpoint .*ckpt_300.zip is corrupt"):
        train(resume=run, extra_timesteps=10)
    # a zip whose parameters are garbage
    with zipfile.ZipFile(run / "model.zip") as src, zipfile.ZipFile(ck, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, b"garbage" if item.filename.endswith(".pth") else src.read(item))
    with pytest.raises(ValueError, match=r"corrupt or unreadable"):
        load_model(ck)


def test_evaluation_is_seeded_and_scores_independently(tiny_run):
    pol = ModelPolicy(load_model(tiny_run / "model.zip"))
    a = run_episodes(pol, ENV_ID, 40, seed=7).records
    b = run_episodes(pol, ENV_ID, 40, seed=7).records
    c = run_episodes(pol, ENV_ID, 40, seed=8).records
    assert a == b
    assert a[1:] == [dict(r, episode=r["episode"] + 1) for r in c[:-1]]  # episode i <-> seed 7 + i
    # the perfect answer returns every ball with zero error; an answer 0.3 off in x never does
    perfect = run_episodes(lambda o: o, ENV_ID, 50, seed=0).summary()
    assert perfect["return_rate"] == 1.0 and perfect["landing_error_mean_m"] < 1e-6
    assert perfect["outcomes"] == {"return": 50, "net": 0, "out": 0, "miss": 0, "double_bounce": 0}
    # 0.3 towards the centre in x: never clipped, so never within 0.25 of the target
    off = run_episodes(lambda o: o - np.array([0.3 * np.sign(o[0]), 0.0], np.float32), ENV_ID, 50, seed=0).summary()
    assert off["return_rate"] == 0.0 and off["outcomes"]["out"] == 50
    assert perfect["failure_reasons"] == {} and off["failure_reasons"] == {"out": {"unknown": 50}}  # no stroke here
    assert off["landing_error_mean_m"] == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize(
    "k,n,lo,hi", [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)]
)
def test_wilson_interval_matches_newcombe_1998(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=6e-5)


def test_cli_evaluate_json_keys(tmp_path, capsys, tiny_run):
    rc = cli_main(["evaluate", str(tiny_run), "--episodes", "25", "--seed", "5", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for key in ("episodes", "return_rate", "return_rate_ci95", "hit_rate", "landing_error_mean_m", "outcomes"):
        assert key in out, key
    assert out["episodes"] == 25 and sum(out["outcomes"].values()) == 25
    rows = list(csv.DictReader(open(out["csv"])))
    assert [int(r["seed"]) for r in rows] == list(range(5, 30))
    assert sum(r["outcome"] == "return" for r in rows) == out["returns"]
    rc = cli_main(["evaluate", str(tmp_path / "nothing-here"), "--json"])
    assert rc == 2 and "neither a run folder nor a model file" in capsys.readouterr().out


def _monitor_rows(run: Path) -> list[int]:
    """Finished training episodes in each env's monitor CSV (after its two header lines)."""
    files = sorted((run / "monitor").glob("env*.monitor.csv"))
    return [max(0, len(f.read_text().splitlines()) - 2) for f in files]


def _end_group(proc: subprocess.Popen) -> None:
    """Kill a still-running child and its workers (its own process group), and reap it."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)


@pytest.mark.slow
def test_ctrl_c_saves_a_checkpoint_and_resume_continues(tmp_path):
    run = tmp_path / "int"
    cmd = [  # the `pingpong` command of this interpreter, whether or not its bin folder is on PATH
        sys.executable,
        "-m",
        "agents.cli",
        "train",
        "--env",
        "Pendulum-v1",
        "--timesteps",
        "200000",
        "--n-envs",
        "2",
        "--out",
        str(run),
        "--eval-episodes",
        "1",
        "--eval-every",
        "100000",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        # Interrupt once training steps are running: both workers have finished an episode (200 steps each,
        # past learning_starts = 100, so gradient updates are happening too). Each wait ends on an event (the
        # monitor files' rows, the process's exit), however loaded the machine; a hang is pytest-timeout's to end.
        while proc.poll() is None:
            rows = _monitor_rows(run) if (run / "monitor").is_dir() else []
            if len(rows) == 2 and min(rows) >= 1:
                break
            time.sleep(0.1)
        else:
            _, err = proc.communicate()
            pytest.fail(f"training ended before it was interrupted (exit status {proc.returncode}):\n{err[-3000:]}")
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
        out, err = proc.communicate()
    finally:
        _end_group(proc)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err, err[-3000:]
    assert "pybullet build time" not in out + err  # PyBullet's import banner stays out of the command's output
    state = json.loads((run / "state.json").read_text())
    assert state["interrupted"] and not state["finished"] and state["num_timesteps"] >= 400
    n0 = state["num_timesteps"]
    assert (run / "checkpoints" / f"ckpt_{n0}.zip").is_file()
    assert (run / "checkpoints" / f"ckpt_{n0}_replay.pkl").is_file()
    assert sorted(p.name for p in (run / "monitor").iterdir()) == ["env0.monitor.csv", "env1.monitor.csv"]
    resume = subprocess.Popen(
        cmd[:4] + ["--resume", str(run), "--timesteps", "100", "--no-progress"],  # pingpong train --resume ...
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _, err = resume.communicate()
    finally:
        _end_group(resume)
    assert resume.returncode == 0, err[-2000:]
    state = json.loads((run / "state.json").read_text())
    assert state["finished"] and state["num_timesteps"] == n0 + 100


def test_a_vec_env_left_mid_step_by_ctrl_c_still_closes():
    # Ctrl-C between the workers' replies in SubprocVecEnv.step_wait: one reply read, the other pending, and
    # `waiting` still set. SB3's own close() would block for ever on the reply already read.
    import threading

    import numpy as np
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from agents.training import TimedVecEnv, close_vec_env

    def make():
        import gymnasium as gym

        return gym.make("Pendulum-v1")

    inner = SubprocVecEnv([make, make], start_method="fork")
    venv = TimedVecEnv(inner)
    venv.reset()
    inner.step_async(np.zeros((2, 1), np.float32))
    inner.remotes[0].recv()  # the interrupt came after the first reply
    assert inner.waiting
    done = threading.Event()
    closer = threading.Thread(target=lambda: (close_vec_env(venv), done.set()), daemon=True)
    closer.start()
    closer.join(30.0)
    assert done.is_set(), "close_vec_env blocked on a vec env left mid-step"
    assert inner.closed and not any(p.is_alive() for p in inner.processes)


def test_the_shipped_yaml_trains_and_evaluates_a_replanning_id(tmp_path):
    """PingPongReplan-v0 from agents/configs/sac.yaml: its env_kwargs reach the env (every 3rd frame), episodes
    are multi-step (the budget and ``eval_every_episodes`` count episodes, not decisions), and the run evaluates on
    its own env settings."""
    from agents.config import load_hyperparams
    from agents.evaluation import evaluate

    hp = load_hyperparams("sac", "PingPongReplan-v0")
    assert hp["gamma"] > 0.9 and hp["env_kwargs"] == {"replan": {"every": 3}}
    hp.update(learning_starts=10, policy_kwargs={"net_arch": [16, 16]})
    res = train(
        TrainConfig(
            env_id="PingPongReplan-v0",
            algo="sac",
            seed=0,
            episodes=4,
            out=str(tmp_path / "run"),
            hyperparams=hp,
            eval_episodes=1,
            eval_every_episodes=2,
            progress=False,
        )
    )
    assert res.episodes == 4 and res.num_timesteps > 4 * 5  # ~16 decisions an episode at 40 Hz
    # the periodic evaluation counts training episodes, not decisions (as pingpong ablate asks for its curves)
    rows = list(csv.DictReader(open(tmp_path / "run" / "evaluations.csv")))
    assert [int(r["episodes"]) for r in rows] == [0, 2, 4], rows
    summary, result = evaluate(tmp_path / "run", episodes=2, which="final")
    assert summary["env_id"] == "PingPongReplan-v0" and summary["episodes"] == 2
    env = gym.make("PingPongReplan-v0", replan={"every": 3})
    assert env.unwrapped.replan.every == 3
    with pytest.raises(ValueError, match="unknown key.*'evry'"):
        gym.make("PingPongReplan-v0", replan={"evry": 3})


def test_cli_evaluate_set_runs_the_episodes_under_that_task_setting(tmp_path, capsys):
    """``pingpong evaluate --set KEY=VALUE``: the episodes are those of the env made with that setting directly
    (the scripted controller on it, seed by seed), the setting is in the summary, and a bad key or value is a
    clear error before anything runs. Oracle topspin seed 20: the planner's fastest posture meets the ball on
    time; without it the swing is late (different contact, different landing)."""
    from policies.scripted import ScriptedController

    def run(extra):
        out_csv = tmp_path / f"e{len(extra)}.csv"
        rc = cli_main(
            [
                "evaluate",
                "--policy",
                "scripted",
                "--env",
                "PingPong-v0",
                "--obs-mode",
                "oracle",
                "--serve",
                "topspin",
                "--episodes",
                "2",
                "--seed",
                "19",
                "--out",
                str(out_csv),
                "--json",
                *extra,
            ]
        )
        out = json.loads(capsys.readouterr().out)
        assert rc == 0, out
        return out, list(csv.DictReader(open(out_csv)))

    off, rows_off = run(["--set", "stroke.fastest_posture=false"])
    on, rows_on = run([])
    assert off["env_kwargs"]["config"] == {"stroke.fastest_posture": False} and "config" not in on["env_kwargs"]
    env = gym.make("PingPong-v0", obs_mode="oracle", serve="topspin", config={"stroke": {"fastest_posture": False}})
    ctl = ScriptedController(env)
    for row in rows_off:
        obs, _ = env.reset(seed=int(row["seed"]))
        _, _, _, _, info = env.step(ctl.act(obs))
        assert info["outcome"] == row["outcome"]
        assert abs(info["landing_error_m"] - float(row["landing_error_m"])) < 1e-9
    env.close()
    assert float(rows_on[1]["landing_error_m"]) != float(rows_off[1]["landing_error_m"])
    for bad, msg in (
        (["--set", "stroke.fastest=1"], "unknown task setting(s) stroke.fastest"),
        (["--set", "stroke.limit_margin=2"], "StrokeConfig.limit_margin"),
        (["--set", "oops"], "expected KEY=VALUE"),
    ):
        rc = cli_main(["evaluate", "--policy", "scripted", "--episodes", "1", "--json", *bad])
        assert rc == 2 and msg in capsys.readouterr().out, bad


@pytest.mark.slow
def test_evaluate_over_worker_processes_gives_the_records_of_one_process(tmp_path, capsys):
    """``evaluate(jobs=N)`` / ``pingpong evaluate --jobs N``: each worker runs a contiguous block of the seeds, and
    the merged records (a trained SAC policy, the scripted controller) equal one process's episode by episode;
    a bad count or a video with workers is refused naming the rule."""
    from agents.config import load_hyperparams
    from agents.evaluation import evaluate

    hp = load_hyperparams("sac", "PingPong-v0")
    hp.update(learning_starts=5, batch_size=8, policy_kwargs={"net_arch": [16, 16]})
    res = train(
        TrainConfig(
            env_id="PingPong-v0",
            algo="sac",
            seed=0,
            episodes=12,
            out=str(tmp_path / "run"),
            hyperparams=hp,
            eval_episodes=0,
            progress=False,
        )
    )
    one = evaluate(res.run_dir, episodes=5, seed=3, which="final")
    two = evaluate(res.run_dir, episodes=5, seed=3, which="final", jobs=2)
    assert two[1].records == one[1].records and json.dumps(two[0]) == json.dumps(one[0])
    assert [r["seed"] for r in two[1].records] == [3, 4, 5, 6, 7]
    serial = evaluate(policy="scripted", env_id="PingPong-v0", serve="topspin", episodes=3, seed=11)
    rc = cli_main(
        [
            "evaluate",
            "--policy",
            "scripted",
            "--serve",
            "topspin",
            "--episodes",
            "3",
            "--seed",
            "11",
            "--jobs",
            "2",
            "--out",
            str(tmp_path / "s.csv"),
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and {k: v for k, v in out.items() if k != "csv"} == json.loads(json.dumps(serial[0]))
    assert [r["outcome"] for r in csv.DictReader(open(out["csv"]))] == [r["outcome"] for r in serial[1].records]
    for jobs, msg in ((0, r"jobs must be an integer in 1\.\.64"), (2.0, "jobs must be an integer")):
        with pytest.raises(ValueError, match=msg):
            evaluate(policy="scripted", episodes=2, jobs=jobs)
    with pytest.raises(ValueError, match="a video needs jobs=1"):
        evaluate(policy="scripted", episodes=2, jobs=2, video=tmp_path / "v.gif")
