"""``pingpong simulate``: fly one serve in the ball world and print/plot it (see :mod:`agents.cli`)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

import numpy as np


def _simulate(args: argparse.Namespace):
    from pingpong_env.world.camera import Camera, CameraConfig
    from pingpong_env.world.flight import BallWorld, WorldConfig
    from pingpong_env.world.serves import PRESETS, Serve, ServeSampler

    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= 60):
        raise ValueError(f"--duration must be in (0, 60] s, got {args.duration}")
    if args.rate is not None and not (math.isfinite(args.rate) and 0 < args.rate <= 1e6):
        raise ValueError(f"--rate must be in (0, 1e6] Hz, got {args.rate}")
    if not (0 <= args.seed < 2**63):
        raise ValueError(f"--seed must be in [0, 2^63), got {args.seed}")
    rng = np.random.default_rng(args.seed)
    exact = args.pos is not None or args.vel is not None or args.spin is not None
    acceptance = None
    if exact:
        if args.serve is not None:
            raise ValueError("give either --serve PRESET or --pos/--vel/--spin, not both")
        if args.pos is None or args.vel is None:
            raise ValueError("an exact serve needs --pos x y z and --vel vx vy vz (--spin optional)")
        serve = Serve(np.array(args.pos), np.array(args.vel), np.array(args.spin or [0.0, 0.0, 0.0]))
        preset = None
    else:
        preset = args.serve or "paper"
        if preset not in PRESETS:
            raise ValueError(f"unknown serve preset {preset!r}; accepted: {list(PRESETS)}")
        sampler = ServeSampler(preset, rng)
        serve = sampler.sample()
        acceptance = sampler.acceptance_rate
    stop = "duration" if args.duration is not None and args.until_duration else "second_bounce"
    with BallWorld(WorldConfig()) as world:
        full = world.simulate(serve, duration=args.duration, stop=stop)
    frames = Camera(CameraConfig(), rng).observe(full)  # the camera sees the physics-rate flight
    traj = full.resample(args.rate) if args.rate is not None else full
    data = {
        "serve": serve.to_dict(),
        "preset": preset,
        "seed": args.seed,
        "acceptance_rate": acceptance,
        "trajectory": {
            "t": traj.t.tolist(),
            "pos": traj.pos.tolist(),
            "vel": traj.vel.tolist(),
            "spin": traj.spin.tolist(),
        },
        "events": [e.to_dict() for e in traj.events],
        "stop_reason": traj.stop_reason,
        "frames": {"t": frames.t.tolist(), "pos": frames.pos.tolist()},
    }
    lines = [
        f"serve pos {np.round(serve.pos, 3).tolist()} m, vel {np.round(serve.vel, 3).tolist()} m/s, "
        f"spin {np.round(serve.spin, 1).tolist()} rad/s" + (f" (preset {preset}, seed {args.seed})" if preset else "")
    ]
    for e in traj.events:
        lines.append(
            f"  {e.kind:6s} t={e.t:.4f} s pos={np.round(e.pos, 3).tolist()} "
            f"vel {np.round(e.vel_in, 2).tolist()} -> {np.round(e.vel_out, 2).tolist()}"
            + (f" ({e.side} half)" if e.side else "")
        )
    lines.append(
        f"{len(traj)} samples over {traj.duration:.3f} s, stop: {traj.stop_reason}; {len(frames)} camera frames"
    )
    if args.out:
        plot_trajectory(traj, frames, args.out)
        data["plot"] = args.out
        lines.append(f"plot written to {args.out}")
    return data, "\n".join(lines)


def plot_trajectory(traj, frames, path: str) -> None:
    """Side (x-z) and top (x-y) views of a flight with the table, net and camera frames, saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pingpong_env.world.scene import FLOOR_Z, HALF_WIDTH, NET_HALF_SPAN, NET_HEIGHT, ROBOT_END_X

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7))
    ax1.add_patch(plt.Rectangle((-ROBOT_END_X, FLOOR_Z), 2 * ROBOT_END_X, -FLOOR_Z, color="tab:blue", alpha=0.25))
    ax1.plot([-ROBOT_END_X, ROBOT_END_X], [0, 0], color="tab:blue", lw=4, label="table")
    x_lo = min(-ROBOT_END_X, float(traj.pos[:, 0].min())) - 0.2
    x_hi = max(ROBOT_END_X, float(traj.pos[:, 0].max())) + 0.2
    ax1.plot([x_lo, x_hi], [FLOOR_Z, FLOOR_Z], color="0.4", lw=2, label="floor")
    ax1.plot([0, 0], [0, NET_HEIGHT], color="k", lw=2, label="net")
    ax1.plot(traj.pos[:, 0], traj.pos[:, 2], color="tab:orange", label="ball centre")
    if len(frames):
        ax1.plot(frames.pos[:, 0], frames.pos[:, 2], ".", ms=3, color="tab:green", label="camera frames")
    for e in traj.events:
        ax1.plot(e.pos[0], e.pos[2], "rx")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("z [m]")
    ax1.set_title("side view")
    ax1.legend(fontsize=8)
    ax1.set_aspect("equal", adjustable="datalim")
    ax2.add_patch(
        plt.Rectangle((-ROBOT_END_X, -HALF_WIDTH), 2 * ROBOT_END_X, 2 * HALF_WIDTH, color="tab:blue", alpha=0.3)
    )
    ax2.plot([0, 0], [-NET_HALF_SPAN, NET_HALF_SPAN], color="k", lw=2)
    ax2.plot(traj.pos[:, 0], traj.pos[:, 1], color="tab:orange")
    if len(frames):
        ax2.plot(frames.pos[:, 0], frames.pos[:, 1], ".", ms=3, color="tab:green")
    for e in traj.events:
        ax2.plot(e.pos[0], e.pos[1], "rx")
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax2.set_title("top view")
    ax2.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add ``simulate``."""
    from pingpong_env.world.serves import PRESETS
    from predictor.compat import renamed_flag

    p = add("simulate", _simulate, "simulate one serve in the ball world (trajectory, contacts, camera frames)")
    p.add_argument(
        "--serve", metavar="PRESET", default=None, help=f"serve preset: {', '.join(PRESETS)} (default paper)"
    )
    p.add_argument("--pos", nargs=3, type=float, metavar=("X", "Y", "Z"), help="exact serve position [m]")
    p.add_argument("--vel", nargs=3, type=float, metavar=("VX", "VY", "VZ"), help="exact serve velocity [m/s]")
    p.add_argument("--spin", nargs=3, type=float, metavar=("WX", "WY", "WZ"), help="exact serve spin [rad/s]")
    p.add_argument("--seed", type=int, default=0, help="seed of the serve draw and the camera noise (default 0)")
    p.add_argument("--duration", type=float, default=None, help="flight time cap [s], in (0, 60] (default 3)")
    p.add_argument("--until-duration", action="store_true", help="fly the whole --duration, past the second bounce")
    p.add_argument("--rate", type=float, default=None, help="trajectory sample rate [Hz] (default the physics rate)")
    p.add_argument("--out", metavar="FILE.png", default=None, help="write the side and top views to this PNG")
    renamed_flag(p, "--plot", "--out")
