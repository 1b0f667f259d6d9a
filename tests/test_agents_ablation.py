"""Ablation sweeps on Ray Tune: modes x env settings x seeds, on a local Ray or an existing cluster, a table and
plots; a crashed trial is a failed row; an interrupted sweep resumes through Tune's restore; bad input fails
before any trial starts. No test leaves a Ray process behind (checked by the GCS port of each Ray it used)."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.ablation import AblationConfig, load_sweep, parse_grid, run_ablation
from agents.cli import build_parser, main

# Ray's start-up slows down on a loaded machine far more than the rest does (about 20 times against 4 or 5): the
# tests that start Ray get twice the suite's 600 s per test (pyproject.toml) before a hang is called, and run one
# after another on one worker (xdist_group "ray", under scripts/test.sh's `--dist loadgroup`), not two Rays at once
RAY_TIMEOUT_S = 1200

#: A few training episodes, a tiny net: each trial trains and evaluates in seconds.
TINY = dict(
    episodes=12,
    eval_episodes=6,
    curve_points=2,
    curve_eval_episodes=3,
    overrides={"learning_starts": 4, "policy_kwargs": {"net_arch": [16, 16]}},
)
TINY_FLAGS = [
    "--episodes",
    "12",
    "--eval-episodes",
    "6",
    "--curve-points",
    "2",
    "--curve-eval-episodes",
    "3",
    "--hp",
    "learning_starts=4",
    "--hp",
    "policy_kwargs={net_arch: [16, 16]}",
]


def _ray_processes(port: int | str) -> list[str]:
    """Ray's processes (GCS, raylet, workers, agents) of the cluster whose GCS listens on ``port``."""
    out = subprocess.run(
        ["pgrep", "-af", "raylet|gcs_server|ray/_private|default_worker"], capture_output=True, text=True
    ).stdout
    return [line for line in out.splitlines() if f":{port}" in line or f"={port}" in line]


@pytest.fixture
def ray_shutdown():
    """Whatever a test leaves connected is shut down (run_ablation shuts down the Ray it started itself)."""
    yield
    if "ray" in sys.modules:
        import ray

        ray.shutdown()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rows(root: Path) -> list[dict[str, str]]:
    return list(csv.DictReader((root / "results.csv").open()))


def _strings(x):
    if isinstance(x, dict):
        return [s for v in x.values() for s in _strings(v)]
    if isinstance(x, list):
        return [s for v in x for s in _strings(v)]
    return [x] if isinstance(x, str) else []


@pytest.mark.slow
@pytest.mark.timeout(RAY_TIMEOUT_S)
@pytest.mark.xdist_group("ray")
def test_local_sweep_over_camera_noise_writes_table_records_and_restores(tmp_path, ray_shutdown):
    root = tmp_path / "abl"
    cfg = AblationConfig(
        modes=("adaptive",), seeds=(0,), grid={"camera.noise_std": [0.0, 0.02]}, jobs=2, out=str(root), **TINY
    )
    rep = run_ablation(cfg, progress=False)
    assert not rep["interrupted"] and rep["trials"] == 2 and rep["trials_failed"] == 0
    assert not _ray_processes(rep["ray_address"].rsplit(":", 1)[1]), "the local Ray must be shut down"
    for name in (
        "manifest.json",
        "results.csv",
        "results.md",
        "return_vs_error.png",
        "return_vs_setting.png",
        "learning_curves.png",
    ):
        assert (root / name).is_file(), name
    assert tuple(Path(p).name for p in rep["plots"]) == (
        "return_vs_error.png",
        "return_vs_setting.png",
        "learning_curves.png",
    )
    assert (root / "tune" / "sweep").is_dir()  # Tune's experiment inside the results folder
    rows = _rows(root)
    assert [(r["mode"], r["seed"], r["camera.noise_std"], r["status"]) for r in rows] == [
        ("adaptive", "0", "0.0", "ok"),
        ("adaptive", "0", "0.02", "ok"),
    ]
    evals = {}
    for r in rows:
        ev = json.loads(
            (root / "runs" / f"adaptive_s0_camera.noise_std={float(r['camera.noise_std']):g}" / "eval.json").read_text()
        )
        evals[float(r["camera.noise_std"])] = ev
        assert ev["episodes"] == 6 and sum(ev["outcomes"].values()) == 6
        assert float(r["return_rate"]) == ev["return_rate"]
        assert float(r["hit_point_error_mean_m"]) == ev["hit_point_error_mean_m"] == ev["prediction_error_m_mean"]
        assert float(r["bounce_error_mean_m"]) == ev["prediction_bounce_error_m_mean"]
        # the env of both training and evaluation got the setting through its config= keyword
        assert ev["env_kwargs"]["config"] == {"camera.noise_std": float(r["camera.noise_std"])}
    # the measured errors follow the camera noise: the setting reached the predictor's frames
    assert evals[0.02]["hit_point_error_mean_m"] > 5 * evals[0.0]["hit_point_error_mean_m"]
    assert evals[0.02]["bounce_error_mean_m"] > 5 * evals[0.0]["bounce_error_mean_m"]
    md = (root / "results.md").read_text()
    assert "| mode | camera.noise_std | env id |" in md and "| adaptive | 0.02 | PingPong-v0 | 1 |" in md
    # the records travel: no absolute path of this machine in the manifest or a run's records
    for path in [root / "manifest.json", *sorted(root.glob("runs/*/eval.json"))]:
        found = [s for s in _strings(json.loads(path.read_text())) if s.startswith("/") or str(tmp_path) in s]
        assert not found, (path.name, found)
    assert json.loads((root / "manifest.json").read_text())["config"]["out"] == "."
    # run again: Tune restores the finished experiment, nothing is trained again
    mtimes = {p: p.stat().st_mtime_ns for p in root.glob("runs/*/state.json")}
    rep2 = run_ablation(AblationConfig(**{**cfg.__dict__, "jobs": 1}), progress=False)
    assert {p: p.stat().st_mtime_ns for p in root.glob("runs/*/state.json")} == mtimes
    assert rep2["per_mode"] == rep["per_mode"] and _rows(root) == rows
    # a different budget or grid in the same folder is refused
    with pytest.raises(ValueError, match="different episodes"):
        run_ablation(AblationConfig(**{**cfg.__dict__, "episodes": 13}), progress=False)
    with pytest.raises(ValueError, match="different grid"):
        run_ablation(AblationConfig(**{**cfg.__dict__, "grid": {"camera.noise_std": [0.0]}}), progress=False)


@pytest.mark.slow
@pytest.mark.timeout(RAY_TIMEOUT_S)
@pytest.mark.xdist_group("ray")
def test_sweep_on_an_existing_cluster_reports_a_crashed_trial_and_goes_on(tmp_path, capsys, ray_shutdown):
    port = _free_port()
    log = (tmp_path / "ray_start.log").open("w")
    head = subprocess.Popen(  # `ray start` of this interpreter's Ray, whether or not its bin folder is on PATH
        [
            sys.executable,
            "-m",
            "ray.scripts.scripts",
            "start",
            "--head",
            "--port",
            str(port),
            "--num-cpus",
            "1",
            "--block",
            "--include-dashboard=false",
            "--disable-usage-stats",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"},
    )
    try:
        # until its raylet runs, or `ray start` has exited (a failure); a hang is pytest-timeout's to end
        while not any("raylet" in line for line in _ray_processes(port)):
            assert head.poll() is None, (head.returncode, (tmp_path / "ray_start.log").read_text()[-3000:])
            time.sleep(0.3)
        root = tmp_path / "abl"
        (root / "runs" / "raw_s0").mkdir(parents=True)
        (root / "runs" / "raw_s0" / "state.json").write_text("{not json")  # this trial crashes at its start
        rc = main(
            [
                "ablate",
                "--address",
                f"127.0.0.1:{port}",
                "--obs-mode",
                "oracle",
                "raw",
                "--seeds",
                "1",
                "--out",
                str(root),
                "--json",
                *TINY_FLAGS,
            ]
        )
        out = capsys.readouterr().out
        assert rc == 0
        assert len(out.strip().splitlines()) == 1, "--json prints one JSON object, nothing from Ray"
        rep = json.loads(out)
        assert rep["ray_address"].endswith(f":{port}") and rep["trials_failed"] == 1 and rep["runs"] == 1
        rows = {r["mode"]: r for r in _rows(root)}
        assert rows["oracle"]["status"] == "ok" and float(rows["oracle"]["hit_point_error_mean_m"]) == 0.0
        assert rows["raw"]["status"] == "failed" and "state.json is corrupt" in rows["raw"]["error"]
        assert "--retry-failed" in rows["raw"]["error"] and "--overwrite" not in rows["raw"]["error"]
        assert "raw_s0: ValueError: run state" in (root / "results.md").read_text()
        assert json.loads((root / "manifest.json").read_text())["ray"]["address"] == f"127.0.0.1:{port}"
    finally:
        head.terminate()  # `ray start --block` stops the cluster's processes and exits
        try:
            head.wait(120)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()
        log.close()
    # the processes it stopped are gone once reaped: a few seconds; 120 s before calling one left behind
    deadline = time.monotonic() + 120
    while _ray_processes(port) and time.monotonic() < deadline:
        time.sleep(0.3)
    assert not _ray_processes(port)


def _finished(state: Path) -> bool:
    try:
        return bool(json.loads(state.read_text()).get("finished"))
    except (OSError, ValueError):  # not there yet, or being written
        return False


@pytest.mark.slow
@pytest.mark.timeout(RAY_TIMEOUT_S)
@pytest.mark.xdist_group("ray")
def test_interrupted_sweep_resumes_through_tune_restore(tmp_path):
    root = tmp_path / "abl"
    # 300 evaluation episodes: the first trial evaluates for seconds after its training has finished, many times
    # the 0.05 s the poll below takes to see that (on a busy machine both slow down alike)
    cmd = [
        sys.executable,
        "-m",
        "agents.cli",
        "ablate",
        "--obs-mode",
        "oracle",
        "--seed-list",
        "0,1",
        "--jobs",
        "1",
        "--out",
        str(root),
        "--json",
        *TINY_FLAGS,
        "--eval-episodes",
        "300",
    ]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    state = root / "runs" / "oracle_s0" / "state.json"
    # each wait below ends on an event (a file's content, a process's exit), however loaded the machine;
    # a hang is pytest-timeout's to end
    try:
        while not _finished(state):  # the first trial's training is done
            assert first.poll() is None, first.communicate()
            time.sleep(0.05)
        first.send_signal(signal.SIGINT)  # Ctrl-C while the first trial evaluates: the second never starts
        out, err = first.communicate()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 130, (out, err)
    rep = json.loads(out)
    assert rep["interrupted"] and rep["trials_not_run"] >= 1
    assert not _ray_processes(rep["ray_address"].rsplit(":", 1)[1])
    assert ("1", "not run") in [(r["seed"], r["status"]) for r in _rows(root)]
    assert not (root / "runs" / "oracle_s1").exists()
    trained_at = state.stat().st_mtime_ns
    second = subprocess.run(cmd, capture_output=True, text=True)
    assert second.returncode == 0, (second.stdout, second.stderr)
    rep = json.loads(second.stdout)
    assert not rep["interrupted"] and rep["runs"] == 2
    assert not _ray_processes(rep["ray_address"].rsplit(":", 1)[1])
    assert state.stat().st_mtime_ns == trained_at  # the restarted trial kept its finished training
    assert [(r["seed"], r["status"]) for r in _rows(root)] == [("0", "ok"), ("1", "ok")]
    assert json.loads((root / "runs" / "oracle_s1" / "eval.json").read_text())["episodes"] == 300


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--grid", "camera.nois=0,1"], r"unknown TaskConfig setting 'camera.nois'.*noise_std"),
        (["--grid", "camera=0.1"], r"'camera' is a group"),
        (
            ["--grid", "camera.noise_std=0,fast"],
            r"CameraConfig\.noise_std must be one number or 3 numbers .* \[0, 1\] m",
        ),
        (["--grid", "camera.dropout=0,1.5"], r"CameraConfig\.dropout must be in \[0, 1\)"),
        (["--grid", "decision_x=-2"], r"TaskConfig\.decision_x must be in \[-1.2, 1.2\] m"),
        (["--grid", "camera.noise_std="], r"expected KEY=V1,V2"),
        (["--grid", "serve=paper,mixed"], r"cannot be swept: --serve"),
        (["--obs-mode", "adaptive", "kalman"], r"unknown observation mode 'kalman'; accepted adaptive, paper, fixed"),
        (["--address", "nonsense"], r"expected HOST:PORT"),
    ],
)
def test_bad_sweep_input_fails_before_any_trial(tmp_path, capsys, argv, message):
    import re

    out = tmp_path / "abl"
    assert main(["ablate", "--out", str(out), "--json", *argv]) == 2
    assert re.search(message, json.loads(capsys.readouterr().out)["error"])
    assert not out.exists()


def test_unreachable_address_fails_before_any_trial(tmp_path, capsys):
    out = tmp_path / "abl"
    port = _free_port()  # nothing listens there
    assert main(["ablate", "--out", str(out), "--address", f"127.0.0.1:{port}", *TINY_FLAGS]) == 2
    err = capsys.readouterr().err
    assert f"--address 127.0.0.1:{port}: no Ray cluster reachable there" in err and "ray start --head" in err
    assert not out.exists()


def test_grid_flags_and_sweep_file(tmp_path):
    assert parse_grid(
        ["camera.noise_std=0,0.002,1e-3", "decision_x=[-0.3, 0.0]", "camera.noise_std=[[0.001, 0.001, 0.004]]"]
    ) == {"camera.noise_std": [[0.001, 0.001, 0.004]], "decision_x": [-0.3, 0.0]}
    assert parse_grid(["camera.rate_hz=60,120"]) == {"camera.rate_hz": [60, 120]}
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        "obs_mode: adaptive,oracle\nseeds: 2\nepisodes: 50\ngrid:\n  camera.latency: [0, 0.01]\n"
        "  camera.dropout: [0, 0.1]\nhp: {learning_starts: 4}\n"
    )
    kw = load_sweep(sweep)
    assert kw == {
        "modes": ("adaptive", "oracle"),
        "seeds": (0, 1),
        "episodes": 50,
        "overrides": {"learning_starts": 4},
        "grid": {"camera.latency": [0, 0.01], "camera.dropout": [0, 0.1]},
    }
    from agents.cli_train import ablation_config

    args = build_parser().parse_args(
        [
            "ablate",
            "--sweep",
            str(sweep),
            "--episodes",
            "20",
            "--grid",
            "camera.dropout=0.2",
            "--grid",
            "decision_x=-0.2,0",
        ]
    )
    cfg = ablation_config(args)
    assert cfg.episodes == 20 and cfg.modes == ("adaptive", "oracle") and cfg.seeds == (0, 1)  # flags win
    assert cfg.grid == {"camera.latency": [0, 0.01], "camera.dropout": [0.2], "decision_x": [-0.2, 0]}
    assert len(cfg.trials()) == 2 * 2 * 1 * 2 * 2
    assert cfg.folder().name == "ablation_sac_20ep_2seeds_paper_sweep_camera-latency_camera-dropout_decision_x"
    sweep.write_text("obs_mode: [adaptive]\ngrids: {}\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) 'grids'; accepted: obs_mode, seeds, grid"):
        load_sweep(sweep)
    # the old key still works for one version, with a warning naming the new one
    sweep.write_text("modes: [adaptive, raw]\n")
    with pytest.warns(FutureWarning, match=r"key 'modes' is deprecated .* use 'obs_mode'"):
        assert load_sweep(sweep) == {"modes": ("adaptive", "raw")}


def test_bad_ablation_config_names_the_field():
    with pytest.raises(ValueError, match=r"unknown observation mode 'kalman'"):
        AblationConfig(modes=("kalman",)).validate()
    with pytest.raises(ValueError, match=r"seeds must be distinct"):
        AblationConfig(seeds=(1, 1)).validate()
    with pytest.raises(ValueError, match=r"jobs must be in 1..64"):
        AblationConfig(jobs=0).validate()
    with pytest.raises(ValueError, match=r"grid key 'camera.latency': values must be distinct"):
        AblationConfig(grid={"camera.latency": [0.01, 0.01]}).validate()
    with pytest.raises(ValueError, match=r"grid combination .*CameraConfig\.phase"):  # fine alone, not together
        AblationConfig(grid={"camera.rate_hz": [1000], "camera.phase": [0.005]}).validate()


def test_replan_ablation_trains_the_replanning_ids():
    cfg = AblationConfig(modes=("adaptive", "raw"), replan=True, serve="mixed")
    assert cfg.env_id == "PingPongReplan-v0" and AblationConfig().env_id == "PingPong-v0"
    assert cfg.folder().name == "ablation_sac_2000ep_3seeds_mixed_replan"
    args = build_parser().parse_args(["ablate", "--replan", "--obs-mode", "oracle", "raw"])
    from agents.cli_train import ablation_config

    cfg = ablation_config(args)
    assert cfg.env_id == "PingPongReplan-v0" and cfg.modes == ("oracle", "raw")


def test_old_modes_flag_still_works_and_warns_naming_obs_mode():
    from agents.cli_train import ablation_config

    with pytest.warns(FutureWarning, match=r"flag '--modes' is deprecated .* use '--obs-mode'"):
        args = build_parser().parse_args(["ablate", "--modes", "oracle,raw"])
    assert ablation_config(args).modes == ("oracle", "raw")


def test_set_is_a_grid_axis_of_one_value():
    from agents.cli_train import ablation_config

    args = build_parser().parse_args(["ablate", "--set", "camera.noise_std=0.002", "--grid", "decision_x=-0.3,0"])
    assert ablation_config(args).grid == {"decision_x": [-0.3, 0], "camera.noise_std": [0.002]}
    args = build_parser().parse_args(["ablate", "--set", "camera.nois=0.002"])
    with pytest.raises(ValueError, match=r"unknown task setting\(s\) camera.nois; accepted: .*camera.noise_std"):
        ablation_config(args)


def _record(mode: str, first: float | None, last: float | None) -> dict:
    """An eval.json-like record of one finished trial (the keys write_report reads)."""
    return {
        "mode": mode,
        "seed": 0,
        "settings": {},
        "run": f"{mode}_s0",
        "status": "ok",
        "return_rate": 0.5,
        "return_rate_ci95": [0.4, 0.6],
        "hit_rate": 0.6,
        "landing_error_mean_m": 0.1,
        "landing_error_returned_mean_m": 0.05,
        "train_wall_s": 10.0,
        "hit_point_error_mean_m": first,
        "bounce_error_mean_m": first,
        "prediction_first_error_m_mean": first,
        "prediction_error_m_mean": last,
    }


@pytest.mark.parametrize("replan", [True, False])
def test_replan_report_has_the_last_decisions_hit_error(tmp_path, replan):
    """A re-planning sweep's table and CSV carry the hit-point error at the last decision (the env's
    info["prediction_error_m"], the prediction the stroke was aimed on) beside the first decision's; a one-step
    sweep's do not (there the two are one)."""
    from agents.ablation import write_report

    cfg = AblationConfig(modes=("adaptive", "raw"), seeds=(0,), replan=replan, serve="mixed", out=str(tmp_path))
    write_report(tmp_path, cfg, [_record("adaptive", 0.25, 0.004), _record("raw", None, None)])
    rows = {r["mode"]: r for r in _rows(tmp_path)}
    md = (tmp_path / "results.md").read_text()
    assert float(rows["adaptive"]["hit_point_error_mean_m"]) == 0.25
    if replan:
        assert float(rows["adaptive"]["last_hit_point_error_mean_m"]) == 0.004
        assert rows["raw"]["last_hit_point_error_mean_m"] == ""
        assert "hit-point error at the last decision [mm] |" in md
        assert "| 250.0 ± 0.0 | 10 | 250.0 ± 0.0 | 4.0 ± 0.0 |" in md and "| n/a | 10 | n/a | n/a |" in md
    else:
        assert "last_hit_point_error_mean_m" not in rows["adaptive"] and "last decision" not in md
        assert "| 250.0 ± 0.0 | 10 | 250.0 ± 0.0 |\n" in md
    assert (tmp_path / "return_vs_error.png").is_file()
