"""Progress of the long commands (pingpong_env.progress): plain lines on stderr when it is a pipe, a tqdm bar on a
terminal, and stdout left to --json."""

from __future__ import annotations

import fcntl
import io
import json
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

from pingpong_env.progress import Progress, format_duration, interval_s, progress, progress_line

ROOT = Path(__file__).resolve().parent.parent
LINE = re.compile(r"^evaluate: (\d+)/3 episodes \((\d+) %\), \d+:\d\d elapsed")


def _env(**extra: str) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "ignore::RuntimeWarning", **extra}
    env.pop("PINGPONG_PROGRESS", None)
    return env


def test_plain_lines_count_the_work_with_elapsed_and_time_left():
    out = io.StringIO()
    with progress(total=4, desc="collect", unit="serves", every_s=0.0, file=out) as bar:
        assert not bar.is_bar
        for _ in range(4):
            bar.update()
    lines = out.getvalue().splitlines()
    # the elapsed and left times follow the clock (their format is checked exactly by progress_line below)
    assert re.match(r"collect: 1/4 serves \(25 %\), \d+:\d\d elapsed, ~\d+:\d\d left", lines[0])
    assert re.match(r"collect: 4/4 serves \(100 %\), \d+:\d\d elapsed", lines[-1]) and "left" not in lines[-1]
    assert len(lines) == 4  # no repeated last line at close
    assert (
        progress_line("train", 1200, 5000, "episodes", 151.0)
        == "train: 1200/5000 episodes (24 %), 2:31 elapsed, ~7:58 left"
    )
    assert format_duration(3725) == "1:02:05" and format_duration(59.6) == "1:00"


def test_lines_wait_for_the_interval_and_an_iterable_is_counted():
    out = io.StringIO()
    assert list(Progress(range(5), desc="x", unit="episodes", every_s=3600.0, file=out)) == [0, 1, 2, 3, 4]
    assert out.getvalue() == ""  # nothing within the interval, and no last line without a first
    out = io.StringIO()
    list(progress(range(3), "returnable", unit="episodes", every_s=0.0, file=out))
    assert out.getvalue().splitlines()[-1].startswith("returnable: 3/3 episodes (100 %)")


def test_interval_and_switch_come_from_the_environment(monkeypatch):
    monkeypatch.setenv("PINGPONG_PROGRESS_INTERVAL", "0.5")
    assert interval_s() == 0.5
    monkeypatch.setenv("PINGPONG_PROGRESS_INTERVAL", "soon")
    with pytest.raises(ValueError, match="PINGPONG_PROGRESS_INTERVAL must be a number of seconds >= 0, got 'soon'"):
        interval_s()
    monkeypatch.delenv("PINGPONG_PROGRESS_INTERVAL")
    assert interval_s() == 30.0
    monkeypatch.setenv("PINGPONG_PROGRESS", "0")
    out = io.StringIO()
    with progress(total=2, desc="x", every_s=0.0, file=out) as bar:
        bar.update(2)
    assert out.getvalue() == ""


def test_evaluate_to_a_pipe_writes_progress_lines_to_stderr_and_json_to_stdout():
    cmd = [sys.executable, "-m", "agents.cli", "evaluate", "--policy", "scripted", "--episodes", "3", "--json"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=_env(PINGPONG_PROGRESS_INTERVAL="0"))
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["episodes"] == 3
    lines = [m.groups() for m in map(LINE.match, res.stderr.splitlines()) if m]
    assert [int(k) for k, _ in lines] == [1, 2, 3] and lines[-1][1] == "100"


def test_parallel_evaluate_counts_the_workers_episodes():
    cmd = [sys.executable, "-m", "agents.cli", "evaluate", "--policy", "scripted", "--episodes", "3", "--jobs", "2"]
    res = subprocess.run(
        [*cmd, "--json"], capture_output=True, text=True, timeout=300, env=_env(PINGPONG_PROGRESS_INTERVAL="0.2")
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["episodes"] == 3
    done = [int(m.group(1)) for m in map(LINE.match, res.stderr.splitlines()) if m]
    assert done and done[-1] == 3 and done == sorted(done)


def test_evaluate_on_a_terminal_draws_a_bar():
    """stderr on a pseudo-terminal: tqdm's bar (carriage returns, ``k/3``), no plain lines; stdout still JSON."""
    cmd = [sys.executable, "-m", "agents.cli", "evaluate", "--policy", "scripted", "--episodes", "3", "--json"]
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 24 x 100, as a terminal has
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave, env=_env(PINGPONG_PROGRESS_INTERVAL="0"))
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 300)
        if not ready:
            break
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed its end
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    stdout = proc.stdout.read()
    assert proc.wait(60) == 0
    tty = b"".join(chunks).decode(errors="replace")
    assert "\r" in tty and re.search(r"evaluate: +\d+%\|.*\| \d/3 \[.*episodes/s\]", tty), tty[-500:]
    assert not any(LINE.match(line) for line in tty.splitlines())
    assert json.loads(stdout)["episodes"] == 3


def test_train_to_a_pipe_writes_progress_lines_and_takes_task_settings(tmp_path):
    """train writes progress lines when stderr is not a terminal (bash scripts/main.sh > log 2>&1); --set reaches
    the env's config over the YAML's (here --hp env_kwargs=...)."""
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "agents.cli",
        "train",
        "--episodes",
        "6",
        "--eval-episodes",
        "0",
        "--hp",
        "learning_starts=2",
        "--hp",
        "policy_kwargs={net_arch: [8]}",
        "--hp",
        "env_kwargs={config: {camera: {rate_hz: 60}}}",
        "--set",
        "camera.noise_std=0.001",
        "--serve",
        "rally",
        "--out",
        str(run),
        "--json",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=_env(PINGPONG_PROGRESS_INTERVAL="0"))
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["episodes"] == 6
    done = [int(m.group(1)) for m in re.finditer(r"^train sac PingPong-v0: (\d+)/6 episodes", res.stderr, re.M)]
    assert done and done[-1] == 6
    from agents.training import load_run_config

    cfg = load_run_config(run)
    assert cfg.serve == "rally"
    assert cfg.make_env_kwargs()["config"] == {"camera": {"rate_hz": 60}, "camera.noise_std": 0.001}


def test_sweep_progress_goes_to_stderr_with_a_status_line_between_trials(monkeypatch, capsys):
    """ablate (Ray Tune's callback): a line per finished trial and, between them, a status line after the interval;
    all on stderr, so --json keeps stdout to itself."""
    from types import SimpleNamespace

    from agents import tune_progress

    monkeypatch.setenv("PINGPONG_PROGRESS_INTERVAL", "0")
    tune_progress.start(True, 4, 1, lambda c: f"{c['mode']}_s{c['seed']}")
    cb = tune_progress.TrialProgress()
    running = [SimpleNamespace(status="RUNNING"), SimpleNamespace(status="RUNNING"), SimpleNamespace(status="PENDING")]
    cb.on_step_end(0, running)
    done = SimpleNamespace(config={"mode": "oracle", "seed": 0}, last_result={"return_rate": 0.5})
    cb.on_trial_complete(1, running, done)
    cb.on_step_end(2, running[1:])
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert re.match(r"ablate: 1/4 trials \(25 %\), \d+:\d\d elapsed, 2 running$", lines[0])
    assert re.match(r"\[2/4\] oracle_s0: return rate 50.0 % \(\d+ s\)$", lines[1])
    assert re.match(r"ablate: 2/4 trials \(50 %\), \d+:\d\d elapsed, ~\d+:\d\d left, 1 running$", lines[2])
    monkeypatch.setenv("PINGPONG_PROGRESS_INTERVAL", "3600")
    cb.on_step_end(3, running)
    assert capsys.readouterr().err == ""  # within the interval: no status line
