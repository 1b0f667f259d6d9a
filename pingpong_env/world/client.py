"""The one owner of a PyBullet physics client: one per world / environment instance.

``PyBulletClient`` wraps :class:`pybullet_utils.bullet_client.BulletClient` so that several worlds can live
side by side in one process (each call carries its own ``physicsClientId``) and in subprocesses (create the
client inside the worker). Any pybullet function is available as an attribute: ``client.stepSimulation()``.

PyBullet's own prints stay out of the caller's output: its "pybullet build time" banner on import (stderr) and
its ``argv[0]=`` on connect (stdout). A GUI client first checks that a display can be opened
(:func:`require_display`): without one PyBullet's GUI waits for ever or ends the whole process.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


class DisplayUnavailableError(RuntimeError):
    """A GUI (``render_mode="human"``) was asked for where no display can be opened."""


@contextmanager
def _quiet_fd(stream: Any) -> Iterator[None]:
    """Silence C-level writes to ``stream``'s file descriptor (sys.stdout / sys.stderr) for the block."""
    try:
        stream.flush()
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # no real file behind it (e.g. captured): nothing to protect
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
        yield
    finally:
        try:
            ctypes.CDLL(None).fflush(None)  # C buffers written inside the block go to /dev/null, not after it
        except (OSError, AttributeError):  # pragma: no cover - no libc symbols (Windows)
            pass
        os.dup2(saved, fd)
        os.close(saved)


with _quiet_fd(sys.stderr):
    import pybullet
from pybullet_utils import bullet_client  # noqa: E402


def display_problem() -> str | None:
    """Why a GUI window cannot be opened here, or None if it can (or the platform is not checked: only X11
    platforms are, where PyBullet's GUI needs an X server)."""
    if not sys.platform.startswith(("linux", "freebsd")):
        return None
    display = os.environ.get("DISPLAY", "")
    if not display:
        return "no display is available (DISPLAY is not set)"
    lib = ctypes.util.find_library("X11")
    if lib is None:
        return f"DISPLAY is {display!r} but the X11 client library (libX11) is not installed"
    try:
        x11 = ctypes.CDLL(lib)
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        handle = x11.XOpenDisplay(display.encode())
    except OSError as exc:  # pragma: no cover - a broken library
        return f"DISPLAY is {display!r} but libX11 could not be loaded ({exc})"
    if not handle:
        return f"cannot connect to the X server of DISPLAY={display!r}"
    x11.XCloseDisplay(handle)
    return None


def require_display(what: str = "a PyBullet GUI") -> None:
    """Raise :class:`DisplayUnavailableError` (at once, in this process) where no display can be opened."""
    problem = display_problem()
    if problem is not None:
        raise DisplayUnavailableError(
            f"{what} needs a display, but {problem}. Headless alternatives: render_mode='rgb_array' "
            "(frames as arrays) or the `pingpong render --out episodes.mp4` command (GIF or MP4 files)."
        )


class PyBulletClient:
    """A PyBullet connection: DIRECT (headless) by default, GUI if ``gui=True`` (:class:`DisplayUnavailableError`
    without a display). Close with :meth:`close`."""

    def __init__(self, gui: bool = False) -> None:
        if gui:
            require_display()
        mode = pybullet.GUI if gui else pybullet.DIRECT
        with _quiet_fd(sys.stdout):
            self._bc: bullet_client.BulletClient | None = bullet_client.BulletClient(connection_mode=mode)
        self.gui = gui
        self.id: int = self._bc._client
        if gui:
            self._bc.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)

    @property
    def connected(self) -> bool:
        """True until :meth:`close`."""
        return self._bc is not None

    @property
    def bc(self) -> bullet_client.BulletClient:
        """The underlying BulletClient (raises after :meth:`close`)."""
        if self._bc is None:
            raise RuntimeError("PyBulletClient is closed")
        return self._bc

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.bc, name)

    def close(self) -> None:
        """Disconnect (idempotent)."""
        if self._bc is not None:
            try:
                self._bc.disconnect()
            except pybullet.error:
                pass
            self._bc = None

    def __enter__(self) -> PyBulletClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
