"""The one owner of a PyBullet physics client: one per world / environment instance.

``PyBulletClient`` wraps :class:`pybullet_utils.bullet_client.BulletClient` so that several worlds can live
side by side in one process (each call carries its own ``physicsClientId``) and in subprocesses (create the
client inside the worker). Any pybullet function is available as an attribute: ``client.stepSimulation()``.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from typing import Any, Iterator

import pybullet
from pybullet_utils import bullet_client


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout (pybullet prints ``argv[0]=`` on connect, which would corrupt ``--json`` output)."""
    try:
        sys.stdout.flush()
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured): nothing to protect
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


class PyBulletClient:
    """A PyBullet connection: DIRECT (headless) by default, GUI if ``gui=True``. Close with :meth:`close`."""

    def __init__(self, gui: bool = False) -> None:
        mode = pybullet.GUI if gui else pybullet.DIRECT
        with _quiet_stdout():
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

    def __enter__(self) -> "PyBulletClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
