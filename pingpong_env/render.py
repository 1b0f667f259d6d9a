"""What a person sees of an episode: PyBullet's headless camera image with the predictor's answer drawn over it.

Each ``rgb_array`` frame (and ``pingpong render``'s GIF / MP4) is PyBullet's TinyRenderer image of the scene from
a fixed side camera (:class:`RenderConfig`), with, unless ``markers=False``:

* the ball's trail: its path since the serve (red line);
* the predicted bounce point (cyan ring) and hit point (magenta square) that the observation encodes (the
  predictor's answer at the decision time; in ``oracle`` mode the truth; none in ``raw`` mode);
* the landing target (yellow cross) and, once the returned ball has come down, where it landed (green dot);
* a legend in the top-left corner (images at least 320 px wide).

The markers are projected with the same view and projection matrices as the image (:func:`project`), so they
sit where the 3-D points are; they are drawn over the scene (not hidden behind the table or the arm). In
``render_mode="human"`` the same markers are PyBullet debug items in the GUI window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TRAIL_COLOUR = (235, 40, 20)
BOUNCE_COLOUR = (0, 220, 255)
HIT_COLOUR = (255, 0, 200)
TARGET_COLOUR = (255, 220, 0)
LANDING_COLOUR = (0, 230, 60)


@dataclass(frozen=True)
class RenderConfig:
    """Image size (width, height) [px], whether to draw the markers, and the camera: eye and target [m, world
    frame], vertical field of view [deg]."""

    size: tuple[int, int] = (640, 480)
    markers: bool = True
    eye: tuple[float, float, float] = (0.3, -3.4, 1.4)
    target: tuple[float, float, float] = (0.3, 0.0, 0.0)
    fov_deg: float = 50.0

    def __post_init__(self) -> None:
        w, h = self.size
        if not (
            isinstance(w, (int, np.integer))
            and isinstance(h, (int, np.integer))
            and 16 <= w <= 4096
            and 16 <= h <= 4096
        ):
            raise ValueError(f"render size must be two integers (width, height) in [16, 4096] px, got {self.size!r}")
        if not (10.0 <= self.fov_deg <= 120.0):
            raise ValueError(f"render fov_deg must be in [10, 120] deg, got {self.fov_deg}")


@dataclass
class Markers:
    """The points drawn over a frame [m, world frame]; None where there is nothing to show."""

    trail: np.ndarray  # (N, 3) the ball's path so far
    bounce: np.ndarray | None = None
    hit: np.ndarray | None = None
    target: np.ndarray | None = None
    landing: np.ndarray | None = None


class Camera:
    """The render camera of a PyBullet client: :meth:`image` is the RGB frame, :meth:`project` maps world
    points to its pixels."""

    def __init__(self, client, config: RenderConfig) -> None:
        self.client = client
        self.config = config
        w, h = config.size
        self.view = client.computeViewMatrix(
            cameraEyePosition=list(config.eye), cameraTargetPosition=list(config.target), cameraUpVector=[0, 0, 1]
        )
        self.proj = client.computeProjectionMatrixFOV(fov=config.fov_deg, aspect=w / h, nearVal=0.05, farVal=12.0)
        # column-major 4x4 lists (OpenGL) -> one row-major matrix world -> clip
        self._clip = np.asarray(self.proj, float).reshape(4, 4).T @ np.asarray(self.view, float).reshape(4, 4).T

    def image(self) -> np.ndarray:
        """The scene as an (h, w, 3) uint8 array (TinyRenderer: no display needed)."""
        w, h = self.config.size
        img = self.client.getCameraImage(w, h, self.view, self.proj, renderer=self.client.ER_TINY_RENDERER)
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[:, :, :3].copy()

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) (x right, y down) of world points (N, 3), and whether each lies in front of
        the camera."""
        p = np.atleast_2d(np.asarray(points, float))
        clip = np.column_stack([p, np.ones(len(p))]) @ self._clip.T
        wc = clip[:, 3]
        front = wc > 1e-6
        ndc = clip[:, :2] / np.where(front, wc, 1.0)[:, None]
        w, h = self.config.size
        px = np.column_stack([(ndc[:, 0] + 1.0) * 0.5 * w, (1.0 - ndc[:, 1]) * 0.5 * h])
        return px, front


def draw_markers(img: np.ndarray, camera: Camera, m: Markers) -> np.ndarray:
    """``img`` with the trail, markers and legend drawn over it (see the module docstring)."""
    from PIL import Image, ImageDraw

    pil = Image.fromarray(img)
    d = ImageDraw.Draw(pil)
    scale = max(1.0, camera.config.size[1] / 240.0)
    r = int(round(5 * scale))
    lw = max(1, int(round(scale)))
    if len(m.trail) >= 2:
        px, front = camera.project(m.trail)
        pts = [tuple(p) for p, f in zip(px.tolist(), front) if f]
        if len(pts) >= 2:
            d.line(pts, fill=TRAIL_COLOUR, width=lw)

    def at(p: np.ndarray | None) -> tuple[float, float] | None:
        if p is None:
            return None
        px, front = camera.project(np.asarray(p, float)[None])
        return (float(px[0, 0]), float(px[0, 1])) if front[0] else None

    legend = []
    if (q := at(m.bounce)) is not None:
        d.ellipse([q[0] - r, q[1] - r, q[0] + r, q[1] + r], outline=BOUNCE_COLOUR, width=2 * lw)
        legend.append(("predicted bounce", BOUNCE_COLOUR))
    if (q := at(m.hit)) is not None:
        d.rectangle([q[0] - r, q[1] - r, q[0] + r, q[1] + r], outline=HIT_COLOUR, width=2 * lw)
        legend.append(("predicted hit", HIT_COLOUR))
    if (q := at(m.target)) is not None:
        d.line([q[0] - r, q[1] - r, q[0] + r, q[1] + r], fill=TARGET_COLOUR, width=2 * lw)
        d.line([q[0] - r, q[1] + r, q[0] + r, q[1] - r], fill=TARGET_COLOUR, width=2 * lw)
        legend.append(("target", TARGET_COLOUR))
    if (q := at(m.landing)) is not None:
        d.ellipse([q[0] - r, q[1] - r, q[0] + r, q[1] + r], fill=LANDING_COLOUR)
        legend.append(("landing", LANDING_COLOUR))
    if len(m.trail) >= 2:
        legend.insert(0, ("trail", TRAIL_COLOUR))
    if legend and camera.config.size[0] >= 320:  # (a legend would hide a small image)
        d.rectangle([2, 2, 118, 6 + 13 * len(legend)], fill=(30, 30, 30))
    y = 4
    for text, colour in legend if camera.config.size[0] >= 320 else ():
        d.rectangle([6, y + 2, 14, y + 10], fill=colour)
        d.text((18, y), text, fill=(255, 255, 255))
        y += 13
    return np.asarray(pil)


def gui_markers(client, m: Markers) -> list[int]:
    """The markers as PyBullet GUI debug items (``render_mode="human"``); returns their ids."""
    ids = []
    for p, colour in (
        (m.bounce, BOUNCE_COLOUR),
        (m.hit, HIT_COLOUR),
        (m.target, TARGET_COLOUR),
        (m.landing, LANDING_COLOUR),
    ):
        if p is not None and all(math.isfinite(v) for v in np.ravel(p)):
            ids.append(client.addUserDebugPoints([list(map(float, p))], [[c / 255 for c in colour]], pointSize=12))
    return ids


def write_video(path: Path, frames: list[np.ndarray], fps: int) -> None:
    """Write RGB frames to ``path``: GIF (Pillow) or MP4 (H.264 through imageio-ffmpeg's bundled ffmpeg)."""
    import imageio.v2 as imageio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"video file must end in .gif or .mp4, got {path.name!r}")
    if not frames:
        raise ValueError("no frames to write (was the environment made with render_mode='rgb_array'?)")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        import imageio.v3 as iio

        iio.imwrite(path, frames, duration=1000.0 / fps, loop=0)  # Pillow's GIF writer: ms per frame
    else:  # macro_block_size 1: any frame size (no silent resize to a multiple of 16)
        imageio.mimsave(path, frames, fps=fps, codec="libx264", macro_block_size=1, pixelformat="yuv420p")
