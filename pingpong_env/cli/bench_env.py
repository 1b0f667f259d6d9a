"""Environment throughput for ``pingpong bench``, and the pieces of its vector-env measurement.

``bench(quick) -> dict``: ``replan_episodes_per_s`` (``_cpu_s``): ``PingPongReplan-v0`` episodes per second on one
core with random actions at every camera frame, ``replan_decisions_per_episode`` their mean number of decisions;
``replan_every3_episodes_per_s`` (``_decisions_per_episode``): the same at every 3rd frame (the training configs');
each beside the same on the plain Python path measured in the same run (``*_plain``: ``PINGPONG_COMPILED=0``, the
stroke planner and the flight's RK4 uncompiled) and their ratio (``*_speedup``); ``onestep_episodes_per_s``
(``_plain``, ``_speedup``): ``PingPong-v0`` episodes with random actions; ``env_kf10_us``: the predictor's yardstick
(:func:`predictor.bench.kf10_us`) measured in this run, and ``replan_every3_episode_per_kf10``: an episode's time in
its units. The timed runs start after one untimed episode (the compiled kernels' first calls load them).

:func:`vec_speedup` (run by :func:`policies.bench.bench`, whose control env costs what a scripted episode costs):

- ``vec_episodes_per_s_1``, ``vec_episodes_per_s_2``, ``vec_speedup_2`` (``_min``, ``_max``), ``vec_pairs``:
  SubprocVecEnv with 1 and 2 pinned workers in paired chunks of steps: the medians and the median of the per-pair
  ratios (and their range); ``dummy_vec_episodes_per_s_1``: a DummyVecEnv of one env in the same pairs (no pipes,
  no other core);
- ``vec_worker_episode_ms_1``, ``vec_worker_episode_ms_2``, ``dummy_episode_ms_1``: what one episode (its step and
  the auto-reset after it) costs the env itself [ms], timed inside the 1-worker's process, inside each of the 2
  workers, and in this process for the DummyVecEnv (:class:`ComputeClock`); ``vec_worker_pair_max_ms_2``: the
  mean over steps of the slower of the 2 workers' episodes, a step's critical path [ms], and
  ``vec_pair_max_loss_2`` its excess over the workers' mean; ``constant_env_worker_episode_ms_{1,2}`` and
  ``vec_pair_max_loss_2_constant_env``: the same for the control env. The 2-worker speed-up is about
  2 (t1 + o1) / (t2 (1 + loss) + o2), with t the workers' episode cost, loss the pair-max loss and o the rest of a
  step (pipes, SB3, this loop); on a shared machine all three move with its load;
- ``cpu_parallel_speedup_2``: the machine's own ceiling for ``vec_speedup_2``: two independent pure-Python busy
  processes against one, median over the pairs;
- ``vec_speedup_2_constant_env``: the same pairs with :class:`ConstantCostEnv`, an env whose every episode costs
  a fixed amount of pure-Python work (``constant_env_episode_ms``): what this machine and SubprocVecEnv allow an
  env without any spread in its episodes' work.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np


def _pinned(build: Callable[[], gym.Env], rank: int | None = None, clock: bool = False):
    """An env constructor for a vector env: pins the worker to its core (``rank``; None: no pinning), then builds
    the env, wrapped in a :class:`ComputeClock` with ``clock``."""

    def thunk():
        from pingpong_env.vec import pin_worker

        if rank is not None:
            pin_worker(rank)
        env = build()
        return ComputeClock(env) if clock else env

    return thunk


def env_factory(env_id: str, serve: str, rank: int | None = None, clock: bool = False, **env_kwargs: Any):
    """A constructor of ``gym.make(env_id, serve=serve, **env_kwargs)`` for this process or a vector env's worker
    (pinned to core ``rank`` unless None; in a :class:`ComputeClock` with ``clock``)."""

    def build():
        import pingpong_env  # noqa: F401  (registers the env ids in a worker)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return gym.make(env_id, serve=serve, **env_kwargs)

    return _pinned(build, rank, clock)


class ComputeClock(gym.Wrapper):
    """Records the wall time [s] from each ``step`` to the end of the ``reset`` after it: with one-step episodes
    auto-reset by a vector env, what one vector step costs this env without the pipes. ``take()`` returns the
    times recorded since the last call. ``clock``: the time source [s] (default ``time.perf_counter``)."""

    def __init__(self, env: gym.Env, clock: Callable[[], float] = time.perf_counter) -> None:
        super().__init__(env)
        self._clock = clock
        self._t0: float | None = None
        self._times: list[float] = []

    def step(self, action):
        self._t0 = self._clock()
        return self.env.step(action)

    def reset(self, **kwargs):
        out = self.env.reset(**kwargs)
        if self._t0 is not None:
            self._times.append(self._clock() - self._t0)
            self._t0 = None
        return out

    def take(self) -> list[float]:
        times, self._times = self._times, []
        return times


class ConstantCostEnv(gym.Env):
    """Control for the 2-worker speed-up: a one-step-episode env whose step is a fixed amount of pure-Python work
    (``work`` loop iterations), with the spaces of ``PingPong-v0``. Its speed-up in the same harness is what this
    machine and SubprocVecEnv allow an env without any spread in its episode cost."""

    def __init__(self, work: int) -> None:
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (10,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)
        self.work = work

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return np.zeros(10, np.float32), {}

    def step(self, action):
        _busy(self.work)
        return np.zeros(10, np.float32), 0.0, True, False, {"outcome": "miss"}


def _make_constant(work: int, rank: int):
    return _pinned(lambda: ConstantCostEnv(work), rank, clock=True)


def replan_episodes(episodes: int, seed: int = 0, every: int = 1) -> tuple[float, float, float]:
    """(episodes per wall second, per CPU second, mean decisions per episode) of ``PingPongReplan-v0`` on
    ``paper`` serves with seeded random actions (a fresh command at every ``every``-th camera frame)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make("PingPongReplan-v0", serve="paper", replan={"every": every})
    rng = np.random.default_rng(seed)
    env.reset(seed=seed + 1_000_000)  # untimed: the compiled kernels' first calls load them
    done = False
    while not done:
        done = env.step(rng.uniform(-1.0, 1.0, 6).astype(np.float32))[2]
    decisions = 0
    c0, t0 = time.process_time(), time.perf_counter()
    for i in range(episodes):
        env.reset(seed=seed + i)
        done = False
        while not done:
            done = env.step(rng.uniform(-1.0, 1.0, 6).astype(np.float32))[2]
            decisions += 1
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    return episodes / dt, episodes / dc, decisions / episodes


def onestep_episodes(episodes: int, seed: int = 0) -> float:
    """Episodes per wall second of ``PingPong-v0`` on ``paper`` serves with seeded random actions (after one
    untimed episode)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make("PingPong-v0", serve="paper")
    rng = np.random.default_rng(seed)
    env.reset(seed=seed + 1_000_000)
    env.step(rng.uniform(-1.0, 1.0, 6).astype(np.float32))
    t0 = time.perf_counter()
    for i in range(episodes):
        env.reset(seed=seed + i)
        env.step(rng.uniform(-1.0, 1.0, 6).astype(np.float32))
    dt = time.perf_counter() - t0
    env.close()
    return episodes / dt


def plain(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)`` on the plain Python path (``PINGPONG_COMPILED=0`` while it runs)."""
    old = os.environ.get("PINGPONG_COMPILED")
    os.environ["PINGPONG_COMPILED"] = "0"
    try:
        return fn(*args, **kwargs)
    finally:
        if old is None:
            del os.environ["PINGPONG_COMPILED"]
        else:
            os.environ["PINGPONG_COMPILED"] = old


def vec_speedup(pairs: int, steps: int, env_id: str = "PingPong-v0", control_s: float = 0.0) -> dict[str, float]:
    """2-worker over 1-worker SubprocVecEnv throughput, measured in tightly paired chunks.

    Both vector envs (one process per worker, pinned to its own core by :func:`pingpong_env.vec.pin_worker`;
    one-step episodes auto-reset; fixed seeded random actions) stay open, and ``pairs`` times a chunk of
    ``steps`` steps runs on each, in alternating order, right after one another: each ratio is taken while the
    shared machine is in one state (a single worker's speed alone drifts with the machine's load). Idle
    workers block on their pipe and take no CPU. Returns the median episodes per second of each (and of a
    DummyVecEnv of one env in this process, ``dummy_vec_episodes_per_s_1``), the median of the per-pair ratios
    and their range, and two controls measured in the same pairs: the machine's ceiling
    for two busy processes (:func:`cpu_parallel_speedup`) and, with ``control_s`` > 0 [s], the speed-up of a
    :class:`ConstantCostEnv` whose episodes cost ``control_s`` of work each (``vec_speedup_2_constant_env``). Every
    env is wrapped in a :class:`ComputeClock`: the medians over the chunks of its own episode cost, per worker and
    for the slower worker of each step, are the ``*_episode_ms_*`` and ``*_pair_max_*`` keys."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    # name -> (vector env, its number of envs)
    vecs = {
        f"sub{n}": (
            SubprocVecEnv([env_factory(env_id, "paper", rank, clock=True) for rank in range(n)], start_method="fork"),
            n,
        )
        for n in (1, 2)
    }
    # the env in this process: no pipes, no other core
    vecs["dummy1"] = (DummyVecEnv([env_factory(env_id, "paper", clock=True)]), 1)
    if control_s > 0:
        work = _work_for(control_s)
        for n in (1, 2):
            fns = [_make_constant(work, rank) for rank in range(n)]
            vecs[f"const{n}"] = (SubprocVecEnv(fns, start_method="fork"), n)
    rng = np.random.default_rng(0)
    try:
        for vec, n in vecs.values():
            vec.seed(0)
            vec.reset()
            for _ in range(3):  # warm-up
                vec.step(rng.uniform(-0.3, 0.3, (n, 6)).astype(np.float32))
            vec.env_method("take")
        rates: dict[str, list[float]] = {name: [] for name in vecs}
        # per chunk: the mean over its steps of each worker's episode cost, and of the slower one's [s]
        costs: dict[str, list[np.ndarray]] = {name: [] for name in vecs}
        cpus = []
        for i in range(pairs):
            for name in list(vecs) if i % 2 == 0 else list(vecs)[::-1]:
                vec, n = vecs[name]
                acts = rng.uniform(-0.3, 0.3, (steps, n, 6)).astype(np.float32)
                t0 = time.perf_counter()
                for a in acts:
                    vec.step(a)
                rates[name].append(n * steps / (time.perf_counter() - t0))
                c = np.array(vec.env_method("take"))  # (n, steps)
                costs[name].append(np.append(c.mean(axis=1), c.max(axis=0).mean()))
            cpus.append(cpu_parallel_speedup(2_000_000))
    finally:
        for vec, _ in vecs.values():
            vec.close()
    ratios = np.array(rates["sub2"]) / np.array(rates["sub1"])
    ms = {name: 1e3 * np.median(np.array(c), axis=0) for name, c in costs.items()}  # per worker, then the max
    out = {
        "vec_episodes_per_s_1": float(np.median(rates["sub1"])),
        "vec_episodes_per_s_2": float(np.median(rates["sub2"])),
        "vec_speedup_2": float(np.median(ratios)),
        "vec_speedup_2_min": float(ratios.min()),
        "vec_speedup_2_max": float(ratios.max()),
        "vec_pairs": float(pairs),
        "dummy_vec_episodes_per_s_1": float(np.median(rates["dummy1"])),
        "cpu_parallel_speedup_2": float(np.median(cpus)),
        "vec_worker_episode_ms_1": float(ms["sub1"][0]),
        "vec_worker_episode_ms_2": float(ms["sub2"][:2].mean()),
        "vec_worker_pair_max_ms_2": float(ms["sub2"][2]),
        "vec_pair_max_loss_2": float(ms["sub2"][2] / ms["sub2"][:2].mean() - 1.0),
        "dummy_episode_ms_1": float(ms["dummy1"][0]),
    }
    if control_s > 0:
        out["vec_speedup_2_constant_env"] = float(np.median(np.array(rates["const2"]) / np.array(rates["const1"])))
        out["constant_env_episode_ms"] = 1e3 * control_s
        out["constant_env_worker_episode_ms_1"] = float(ms["const1"][0])
        out["constant_env_worker_episode_ms_2"] = float(ms["const2"][:2].mean())
        out["vec_pair_max_loss_2_constant_env"] = float(ms["const2"][2] / ms["const2"][:2].mean() - 1.0)
    return out


def _work_for(seconds: float) -> int:
    """Loop iterations of :func:`_busy` that take ``seconds`` on this core (best of 3 timings)."""
    n = 200_000
    best = min(_timed_busy(n) for _ in range(3))
    return max(1, int(n * seconds / best))


def _timed_busy(n: int) -> float:
    t0 = time.perf_counter()
    _busy(n)
    return time.perf_counter() - t0


def _busy(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def cpu_parallel_speedup(n: int = 5_000_000) -> float:
    """Wall time of two busy loops in a row over the same two in two processes (fork)."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    with ctx.Pool(2) as pool:
        pool.map(_busy, [1000, 1000])  # start the workers before timing
        t0 = time.perf_counter()
        _busy(n)
        _busy(n)
        serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        pool.map(_busy, [n, n], chunksize=1)
        parallel = time.perf_counter() - t0
    return serial / parallel


def bench(quick: bool = False) -> dict[str, float]:
    """The re-planning environment's throughput with random actions (see the module docstring); the figures with
    the scripted controller, and the vector envs' speed-up whose control env costs what its episodes cost, are
    :func:`policies.bench.bench`'s."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        from predictor.bench import kf10_us

        out: dict[str, float] = {}
        n = 5 if quick else 30
        k0 = kf10_us(2, 500)
        r_eps, r_eps_cpu, r_dec = replan_episodes(n)
        out["replan_episodes_per_s"], out["replan_episodes_per_cpu_s"] = r_eps, r_eps_cpu
        out["replan_decisions_per_episode"] = r_dec
        out["replan_episodes_per_s_plain"] = plain(replan_episodes, n)[0]
        out["replan_speedup"] = r_eps / out["replan_episodes_per_s_plain"]
        # the training configs' setting (agents/configs: replan every 3rd frame)
        out["replan_every3_episodes_per_s"], _, out["replan_every3_decisions_per_episode"] = replan_episodes(n, every=3)
        out["replan_every3_episodes_per_s_plain"] = plain(replan_episodes, n, every=3)[0]
        out["replan_every3_speedup"] = out["replan_every3_episodes_per_s"] / out["replan_every3_episodes_per_s_plain"]
        m = 30 if quick else 150
        out["onestep_episodes_per_s"] = onestep_episodes(m)
        out["onestep_episodes_per_s_plain"] = plain(onestep_episodes, m)
        out["onestep_speedup"] = out["onestep_episodes_per_s"] / out["onestep_episodes_per_s_plain"]
        k = min(k0, kf10_us(2, 500))  # on both sides of the runs
        out["env_kf10_us"] = k
        out["replan_every3_episode_per_kf10"] = 1e6 / out["replan_every3_episodes_per_s"] / k
    return out
