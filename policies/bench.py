"""The scripted controller's figures for ``pingpong bench``, and the vector-env speed-up measured against them.

``bench(quick) -> dict``:

- ``stroke_episodes_per_s``: full episodes (serve -> decision -> stroke -> landing) per second on one core,
  ``PingPong-v0`` on ``paper`` serves with the scripted controller's strokes, the environment's time alone
  (``stroke_episodes_per_cpu_s``: the same per CPU second of this process, less sensitive to other load on the
  machine); ``scripted_act_ms``: the spin-aware scripted controller's own CPU time per decision [ms];
- ``scripted_replan_act_ms``: the scripted controller's CPU ms per decision in ``PingPongReplan-v0`` on ``mixed``
  serves at every 3rd frame (the spin task's residual base);
- the vector-env figures of :func:`pingpong_env.cli.bench_env.vec_speedup` (30 paired chunks of 40 steps; 4 of 15
  with ``quick``), its control env costing what one ``PingPong-v0`` episode above cost;
- ``scripted_return_rate_{paper,mixed}`` (adaptive predictor) and ``scripted_return_rate_{paper,mixed}_oracle``
  (the true state): the scripted controller's return rate over 200 seeded episodes (40 with ``quick``);
- the compiled kernels (:mod:`pingpong_env.robot.kernels`, :mod:`policies.scripted_kernels`, the flight's RK4):
  ``scripted_act_ms_plain`` (``scripted_replan_act_ms_plain``): the same decisions on the plain Python path
  (``PINGPONG_COMPILED=0``), measured in the same run beside the compiled figure, and ``scripted_act_speedup``
  (``scripted_replan_act_speedup``) the ratio; ``kernels_compile_s`` (``_cpu_s``: its CPU time): a fresh
  process's first compile of the kernels an environment uses (:func:`compile_seconds`, ``NUMBA_CACHE_DIR`` a new
  empty folder), ``kernels_cached_load_s`` the next process's load of them from that cache,
  ``kernels_compile_all_s`` (``_cpu_s``) with the arm's own entry points too (all without ``quick``);
  ``scripted_replan_episodes_per_s``: whole re-planning episodes per wall second with the scripted controller
  deciding at every 3rd frame (its time counted).

The timed runs start after one untimed episode (a process's first call of a compiled kernel loads it from numba's
cache, or compiles it: ``kernels_*_s``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import warnings
from typing import Any

from pingpong_env.cli.bench_env import env_factory, plain, vec_speedup


def scripted_return_rate(
    env_id: str, serve: str, episodes: int, seed: int = 0, **env_kwargs: Any
) -> tuple[float, float, float, float]:
    """(return rate, episodes per wall second, episodes per CPU second, the controller's CPU ms per decision) of
    the scripted controller on ``env_id`` made with ``env_kwargs`` (a re-planning env decides many times an
    episode: each decision aims the stroke anew from the arm's state on its current plan); the episode rates count
    the environment alone (reset + steps), not the controller."""
    from policies.scripted import ScriptedController

    env = env_factory(env_id, serve, **env_kwargs)()
    ctl = ScriptedController(env)
    obs, _ = env.reset(seed=seed + 1_000_000)  # untimed: the compiled kernels' first calls load them
    done = False
    while not done:
        obs, _, done, _, _ = env.step(ctl.act(obs))
    returns = decisions = 0
    dt = dc = act = 0.0
    for i in range(episodes):
        c0, t0 = time.process_time(), time.perf_counter()
        obs, _ = env.reset(seed=seed + i)
        dt += time.perf_counter() - t0
        dc += time.process_time() - c0
        done = False
        while not done:
            c1 = time.process_time()
            a = ctl.act(obs)
            c2, t2 = time.process_time(), time.perf_counter()
            obs, _, done, _, info = env.step(a)
            dt += time.perf_counter() - t2
            dc += time.process_time() - c2
            act += c2 - c1
            decisions += 1
        returns += info["outcome"] == "return"
    env.close()
    return returns / episodes, episodes / dt, episodes / dc, 1e3 * act / decisions


def scripted_episodes_per_s(env_id: str, serve: str, episodes: int, seed: int = 0, **env_kwargs: Any) -> float:
    """Whole episodes per wall second of the scripted controller on ``env_id`` (reset, its decisions and the env's
    steps all counted), after one untimed episode."""
    from policies.scripted import ScriptedController

    env = env_factory(env_id, serve, **env_kwargs)()
    ctl = ScriptedController(env)
    t0 = 0.0
    for i in range(-1, episodes):
        if i == 0:
            t0 = time.perf_counter()
        obs, _ = env.reset(seed=seed + (i if i >= 0 else 1_000_000))
        done = False
        while not done:
            obs, _, done, _, _ = env.step(ctl.act(obs))
    dt = time.perf_counter() - t0
    env.close()
    return episodes / dt


_PROBE = (
    "import sys, time\n"
    "from pingpong_env.robot.arm import Kinematics\n"
    "kin = Kinematics()\n"
    "t1, c1 = time.perf_counter(), time.process_time()\n"
    "from pingpong_env.robot.stroke import warm_up_kernels\n"
    "from policies import scripted_kernels\n"
    "warm_up_kernels(kin, entries=sys.argv[1] == 'all')\n"
    "scripted_kernels.warm_up()\n"
    "print(time.perf_counter() - t1, time.process_time() - c1)\n"
)


def compile_seconds(cache_dir: str | None = None, timeout: float = 600.0, entries: bool = False) -> tuple[float, float]:
    """(wall, CPU) seconds a new Python process takes to compile (or load from ``cache_dir``'s numba cache) every
    compiled kernel of the stroke planner, the flight and the scripted controller
    (:func:`pingpong_env.robot.stroke.warm_up_kernels`, :func:`policies.scripted_kernels.warm_up`), the imports of
    numba and the kernels' modules included; the process runs with ``NUMBA_CACHE_DIR=cache_dir`` (default a new empty
    folder: the first start's compile). What an environment's process compiles: the stroke planner's kernel, the
    flight's RK4 and the scripted controller's; ``entries``: also the arm's own entry points (``Kinematics.ik``,
    ``fastest_pose``, ``joint_velocity``), which the environments do not call."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir or tmp, PINGPONG_COMPILED="1")
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
        out = subprocess.run(
            [sys.executable, "-c", _PROBE, "all" if entries else "env"],
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=True,
        )
    wall, cpu = out.stdout.strip().splitlines()[-1].split()
    return float(wall), float(cpu)


def bench(quick: bool = False) -> dict[str, float]:
    """Measure; the keys are the module docstring's."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        n_rate = 40 if quick else 200
        out: dict[str, float] = {}
        _, eps, eps_cpu, act_ms = scripted_return_rate("PingPong-v0", "paper", 30 if quick else 150, seed=10_000)
        out["stroke_episodes_per_s"] = eps
        out["stroke_episodes_per_cpu_s"] = eps_cpu
        out["scripted_act_ms"] = act_ms
        out["scripted_act_ms_plain"] = plain(
            scripted_return_rate, "PingPong-v0", "paper", 30 if quick else 150, seed=10_000
        )[3]
        out["scripted_act_speedup"] = out["scripted_act_ms_plain"] / act_ms
        # the spin task's residual base (agents/configs/sac_residual_spin.yaml: mixed serves, every 3rd frame)
        replan = ("PingPongReplan-v0", "mixed", 3 if quick else 20)
        out["scripted_replan_act_ms"] = scripted_return_rate(*replan, seed=10_000, replan={"every": 3})[3]
        out["scripted_replan_act_ms_plain"] = plain(scripted_return_rate, *replan, seed=10_000, replan={"every": 3})[3]
        out["scripted_replan_act_speedup"] = out["scripted_replan_act_ms_plain"] / out["scripted_replan_act_ms"]
        out["scripted_replan_episodes_per_s"] = scripted_episodes_per_s(*replan, seed=10_000, replan={"every": 3})
        if not quick:  # a fresh compile takes tens of seconds
            with tempfile.TemporaryDirectory() as cache:
                out["kernels_compile_s"], out["kernels_compile_cpu_s"] = compile_seconds(cache)
                out["kernels_cached_load_s"] = compile_seconds(cache)[0]
            with tempfile.TemporaryDirectory() as cache:
                out["kernels_compile_all_s"], out["kernels_compile_all_cpu_s"] = compile_seconds(cache, entries=True)
        # the control env costs what one episode of PingPong-v0 costs on one core (measured just above)
        out.update(vec_speedup(*((4, 15) if quick else (30, 40)), control_s=1.0 / eps))
        for serve in ("paper", "mixed"):
            out[f"scripted_return_rate_{serve}"] = scripted_return_rate("PingPong-v0", serve, n_rate)[0]
            out[f"scripted_return_rate_{serve}_oracle"] = scripted_return_rate(
                "PingPong-v0", serve, n_rate, obs_mode="oracle"
            )[0]
    return out
