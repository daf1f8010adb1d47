"""Stage progress of the long commands on stderr (tqdm), the same for every command.

Three modes, chosen from the stream, never from the command:

* a terminal (``stream.isatty()``): one live tqdm line, redrawn twice a second
  (elapsed time keeps moving during a long stage, the width follows the
  terminal when it is resized) and erased when the command ends, so an error
  or the table starts on a clean line;
* anything else (a pipe, a log file, CI): one plain line per stage as it
  starts, ``fprlog calibrate: [4/9] fit: ...``, no carriage returns, no
  redraws;
* ``quiet``: nothing.

A stage may say what it is doing and how far along it is with
:meth:`StageProgress.detail` (the fit's robust rounds, the UKF's fraction of
flight filtered); on a terminal that updates the live line, elsewhere it is not
printed (one line per stage). :func:`kernels_need_compiling` tells whether the
fit will compile the model kernel (about 10 s on a small machine, once per
installation and kernel source: :mod:`fprlog.jit`), so the fit stage can say so.
"""

from __future__ import annotations

import os
import shutil
import sys
import threading
import time
from typing import IO, Sequence

__all__ = ["StageProgress", "kernels_need_compiling", "COMPILING"]

#: what the fit stage says when numba has no cached kernels yet
COMPILING = "compiling the model kernel, first run only (about 10 s)"

#: what each calibration stage does, as the progress line says it
STAGE_TEXT = {
    "read": "reading the log",
    "prepare": "cleaning time stamps, GPS to NED, fault detection",
    "segments": "finding maneuver segments",
    "noise": "IMU noise: Allan deviation of the rest windows",
    "fit": "output-error fit",
    "identifiability": "identifiability check, refit with held parameters",
    "imus": "every further IMU against the same flight",
    "rest": "rest windows: the gyro bias at standstill",
    "ukf": "UKF + RTS smoother baseline",
    "onboard": "onboard estimator's biases",
    "compass": "compass calibration against the reconstructed attitude",
    "report": "building the report",
}


def kernels_need_compiling() -> bool:
    """True when the model kernel is neither compiled in this process nor in fprlog's
    on-disk cache (:mod:`fprlog.jit`): the first run after an install, a change of the
    kernel's source or a cleared cache. False when that cannot be told."""
    try:
        from fprlog.model.kernels import sweep_is_cached
    except Exception:  # noqa: BLE001 - a hint only
        return False
    return not sweep_is_cached()


class StageProgress:
    """Progress over named stages; call it with each stage name as the stage starts.

    Parameters
    ----------
    command : str
        Shown first (``fprlog calibrate``).
    stages : sequence of str
        All stage names, in order (for ``k/n``).
    quiet : bool
        Print nothing.
    stream : file, optional
        Default ``sys.stderr``.
    live : bool, optional
        Force the live (terminal) or the line mode; default ``stream.isatty()``.
    """

    def __init__(self, command: str, stages: Sequence[str], *, quiet: bool = False,
                 stream: IO[str] | None = None, live: bool | None = None) -> None:
        self.command = command
        self.stages = list(stages)
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        if live is None:
            try:
                live = bool(self.stream.isatty())
            except (AttributeError, ValueError):
                live = False
        self.live = live and not quiet
        self.stage: str | None = None
        self.k = 0
        self._text = self._note = self._detail = ""
        self._bar = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self._redirect = None
        if self.live:
            from tqdm import tqdm

            self._bar = tqdm(total=len(self.stages), file=self.stream, leave=False,
                             dynamic_ncols=True, mininterval=0.2, unit="stage",
                             bar_format="{desc}", desc=command)
            self._t_stage = time.perf_counter()
            self._detail = ""
            # log records (warnings on stderr) go above the live line, not into it
            from tqdm.contrib.logging import logging_redirect_tqdm

            self._redirect = logging_redirect_tqdm()
            self._redirect.__enter__()
            self._ticker = threading.Thread(target=self._tick, daemon=True,
                                            name="fprlog-progress")
            self._ticker.start()

    # ------------------------------------------------------------ protocol
    def __call__(self, stage: str) -> None:
        """A stage starts."""
        self.stage = stage
        self.k = self.stages.index(stage) + 1 if stage in self.stages else self.k + 1
        text = STAGE_TEXT.get(stage, "")
        self._note = COMPILING if stage == "fit" and kernels_need_compiling() else ""
        if self._note:
            text = f"{text}: {COMPILING}" if text else COMPILING
        self._text = STAGE_TEXT.get(stage, "")
        if self.quiet:
            return
        if self.live:
            with self._lock:
                self._bar.n = self.k - 1
                self._t_stage = time.perf_counter()
                self._detail = ""
                self._show()
        else:
            line = f"{self.command}: [{self.k}/{len(self.stages)}] {stage}"
            self.stream.write(f"{line}: {text}\n" if text else f"{line}\n")
            self.stream.flush()

    def detail(self, text: str) -> None:
        """What the running stage is doing now / how far along it is (live line only)."""
        if self.live:
            with self._lock:
                self._detail = text
                self._show()

    def close(self) -> None:
        """Erase the live line (the next output starts on a clean line)."""
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)
            self._ticker = None
        if self._redirect is not None:
            self._redirect.__exit__(None, None, None)
            self._redirect = None
        if self._bar is not None:
            with self._lock:
                self._bar.close()
                self._bar = None
                self.stream.write("\r\x1b[K")
                self.stream.flush()

    def __enter__(self) -> "StageProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ internals
    def _width(self) -> int:
        try:
            return os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            return shutil.get_terminal_size((80, 24)).columns

    def _show(self) -> None:
        from tqdm import tqdm

        took = tqdm.format_interval(time.perf_counter() - self._t_stage)
        parts = [p for p in (self._note, self._detail, self._text) if p]
        line = (f"{self.command} [{self.k}/{len(self.stages)}] {self.stage} {took}"
                + (f": {'; '.join(parts)}" if parts else ""))
        width = max(self._width() - 1, 10)        # never wrap: \r must reach the line start
        if len(line) > width:
            line = line[:width - 3] + "..."
        self._bar.set_description_str(line, refresh=True)

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            with self._lock:
                if self._bar is not None and self.stage is not None:
                    self._show()
