"""Progress of the long commands on stderr: a tqdm bar on a terminal, otherwise a plain line every 30 s.

:func:`progress` is the one helper every long command uses (``train``, ``evaluate``, ``ablate``, ``collect``,
``returnable``). On a terminal it draws a tqdm bar; when stderr is a file or a pipe (``bash scripts/main.sh > log
2>&1``) it writes a line such as ``train: 1200/5000 episodes (24 %), 2:31 elapsed, ~8:00 left`` at most every
:data:`DEFAULT_INTERVAL_S` seconds, and a last one when it closes (if it wrote any). Progress never goes to stdout,
so a command's ``--json`` output stays one JSON object.

Environment: ``PINGPONG_PROGRESS_INTERVAL`` (seconds between plain lines, default 30), ``PINGPONG_PROGRESS=0``
(no progress at all).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import IO, Any

#: Seconds between two plain progress lines (``PINGPONG_PROGRESS_INTERVAL`` overrides it).
DEFAULT_INTERVAL_S = 30.0


def interval_s() -> float:
    """Seconds between plain lines: ``PINGPONG_PROGRESS_INTERVAL`` if set (a number >= 0), else 30."""
    text = os.environ.get("PINGPONG_PROGRESS_INTERVAL")
    if text is None or not text.strip():
        return DEFAULT_INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"PINGPONG_PROGRESS_INTERVAL must be a number of seconds >= 0, got {text!r}") from None
    if math.isnan(value) or value < 0:
        raise ValueError(f"PINGPONG_PROGRESS_INTERVAL must be a number of seconds >= 0, got {text!r}")
    return value


def enabled() -> bool:
    """False when ``PINGPONG_PROGRESS`` is ``0``, ``false``, ``no`` or ``off``."""
    return os.environ.get("PINGPONG_PROGRESS", "1").strip().lower() not in ("0", "false", "no", "off")


def format_duration(seconds: float) -> str:
    """``75`` -> ``1:15``, ``3725`` -> ``1:02:05`` (h:mm:ss from one hour on)."""
    s = int(round(max(0.0, seconds)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def progress_line(desc: str, done: float, total: float | None, unit: str, elapsed_s: float, postfix: str = "") -> str:
    """One plain progress line: ``desc: done/total unit (P %), M:SS elapsed, ~M:SS left[, postfix]``."""
    parts = [f"{desc}: {done:g}/{total:g} {unit}" if total else f"{desc}: {done:g} {unit}"]
    if total:
        parts[0] += f" ({100.0 * done / total:.0f} %)"
    parts.append(f"{format_duration(elapsed_s)} elapsed")
    if total and 0 < done < total:
        parts.append(f"~{format_duration(elapsed_s * (total - done) / done)} left")
    if postfix:
        parts.append(postfix)
    return ", ".join(parts)


class Progress:
    """Counts work done (:meth:`update`) and shows it: a tqdm bar when ``file`` is a terminal, else plain lines.

    ``total``: the work expected (None: unknown); ``unit``: what is counted, plural (``"episodes"``); ``every_s``:
    seconds between plain lines (default :func:`interval_s`); ``disable``: show nothing. Also a context manager,
    and an iterator over ``iterable`` when one is given (one update per item).
    """

    def __init__(
        self,
        iterable: Iterable[Any] | None = None,
        total: float | None = None,
        desc: str = "",
        unit: str = "items",
        initial: float = 0,
        every_s: float | None = None,
        file: IO[str] | None = None,
        disable: bool = False,
    ) -> None:
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)  # type: ignore[arg-type]
        self.iterable, self.total, self.desc, self.unit = iterable, total, desc, unit
        self.n = initial
        self.file = file if file is not None else sys.stderr
        self.every_s = interval_s() if every_s is None else float(every_s)
        self.disabled = disable or not enabled()
        self.postfix = ""
        self.lines = 0  # plain lines written
        self.t0 = time.monotonic()
        self._last = self.t0
        self._last_n = initial  # the count in the last plain line
        self._bar = None
        self._closed = False
        if not self.disabled and _isatty(self.file):
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=total,
                initial=initial,
                desc=desc,
                unit=" " + unit,
                dynamic_ncols=True,
                file=self.file,
                leave=False,
            )

    @property
    def is_bar(self) -> bool:
        """True when a tqdm bar is drawn (a terminal), False for plain lines or when disabled."""
        return self._bar is not None

    def update(self, n: float = 1) -> None:
        """Count ``n`` more units done; a plain line if ``every_s`` has passed since the last one."""
        self.n += n
        if self.disabled:
            return
        if self._bar is not None:
            self._bar.update(n)
            return
        now = time.monotonic()
        if now - self._last >= self.every_s:
            self._write(now)

    def set_postfix(self, text: str) -> None:
        """Text shown after the counts (``return rate 43 %``)."""
        self.postfix = text
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def line(self) -> str:
        """The plain line for the progress so far."""
        return progress_line(self.desc, self.n, self.total, self.unit, time.monotonic() - self.t0, self.postfix)

    def _write(self, now: float) -> None:
        self._last, self._last_n = now, self.n
        self.lines += 1
        print(self.line(), file=self.file, flush=True)

    def close(self) -> None:
        """Close the bar, or write the last plain line (when lines were written and the count moved since)."""
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif not self.disabled and self.lines and self.n != self._last_n:
            self._write(time.monotonic())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __iter__(self) -> Iterator[Any]:
        if self.iterable is None:
            raise TypeError("Progress without an iterable is not iterable: call update()")
        try:
            for item in self.iterable:
                yield item
                self.update(1)
        finally:
            self.close()


def progress(
    iterable: Iterable[Any] | None = None,
    desc: str = "",
    total: float | None = None,
    unit: str = "items",
    **kw: Any,
) -> Progress:
    """A :class:`Progress` over ``iterable`` (``for x in progress(seeds, "returnable", unit="episodes")``) or of
    ``total`` units (``with progress(total=n, desc="collect", unit="serves") as bar: ... bar.update()``)."""
    return Progress(iterable, total=total, desc=desc, unit=unit, **kw)


def _isatty(file: Any) -> bool:
    try:
        return bool(file.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed file
        return False
