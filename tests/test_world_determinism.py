"""Determinism: same seed -> bit-identical trajectory, in two worlds side by side and in two processes."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from pingpong_env.world.camera import Camera, CameraConfig
from pingpong_env.world.flight import BallWorld
from pingpong_env.world.serves import ServeSampler

ROOT = Path(__file__).resolve().parents[1]
SNIPPET = """
import sys, numpy as np, hashlib
from pingpong_env.world.serves import ServeSampler
from pingpong_env.world.flight import BallWorld
from pingpong_env.world.camera import Camera, CameraConfig
rng = np.random.default_rng(11)
s = ServeSampler('mixed', rng).sample()
with BallWorld() as w:
    tr = w.simulate(s)
fr = Camera(CameraConfig(dropout=0.1, jitter_std=1e-3, outlier_prob=0.05), rng).observe(tr)
arrays = [tr.t, tr.pos.ravel(), tr.vel.ravel(), tr.spin.ravel(), fr.t, fr.pos.ravel()]
h = hashlib.sha256(np.concatenate(arrays).tobytes())
sys.stdout.write(h.hexdigest())
"""


def _run_here():
    import hashlib

    rng = np.random.default_rng(11)
    s = ServeSampler("mixed", rng).sample()
    with BallWorld() as w:
        tr = w.simulate(s)
    fr = Camera(CameraConfig(dropout=0.1, jitter_std=1e-3, outlier_prob=0.05), rng).observe(tr)
    return hashlib.sha256(
        np.concatenate([tr.t, tr.pos.ravel(), tr.vel.ravel(), tr.spin.ravel(), fr.t, fr.pos.ravel()]).tobytes()
    ).hexdigest()


def test_two_worlds_side_by_side_bit_identical():
    s = ServeSampler("topspin", np.random.default_rng(5)).sample()
    with BallWorld() as a, BallWorld() as b:
        assert a.client.id != b.client.id
        ta = a.simulate(s)
        tb = b.simulate(s)
        # lock-step path in world b (PyBullet stepped every step) gives the same ball flight
        tc, _ = b.fly(ta.state(0), 0.0, 3.0, ("second_bounce",), on_step=lambda *args: None)
    for k in ("t", "pos", "vel", "spin"):
        assert np.array_equal(getattr(ta, k), getattr(tb, k))
        assert np.array_equal(getattr(ta, k), getattr(tc, k))
    assert [e.to_dict() for e in ta.events] == [e.to_dict() for e in tc.events]


def test_two_processes_bit_identical():
    here = _run_here()
    outs = [
        subprocess.run(
            [sys.executable, "-c", SNIPPET], cwd=ROOT, capture_output=True, text=True, check=True, timeout=120
        ).stdout.strip()
        for _ in range(2)
    ]
    assert outs[0] == outs[1] == here
