"""Every LCM message in and out, as an LCM log file (lcm-logplayer replays it; lcm.EventLog reads it)."""

from __future__ import annotations

import time as time_module
from collections.abc import Callable
from pathlib import Path

import lcm
from pydrake.lcm import DrakeLcm


class MessageLog:
    """Writes each message on `drake_lcm` (all channels: what the controller receives and what it sends, which
    LCM delivers to its own subscribers too) to an LCM log at `path`.

    Messages are written when LCM hands them over, i.e. while a Simulator takes in its messages. `clock` gives each
    event's time in s (default: the wall clock, as lcm-logger stamps them; a dry run faster than real time passes
    its Simulator's time).
    """

    def __init__(self, drake_lcm: DrakeLcm, path: str | Path, clock: Callable[[], float] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._log: lcm.EventLog | None = lcm.EventLog(str(self.path), "w", overwrite=True)
        self._clock = clock if clock is not None else time_module.time
        self.count = 0
        drake_lcm.SubscribeAllChannels(self.write)

    def write(self, channel: str, data: bytes) -> None:
        """Logs one message (LCM calls this for each one it hands over; call it for one sent past a Simulator)."""
        if self._log is None:
            return
        self._log.write_event(int(round(self._clock() * 1e6)), channel, bytes(data))
        self.count += 1

    def close(self) -> None:
        """Closes the file; messages LCM hands over later are not logged (DrakeLcm has no unsubscribe for all
        channels, and a closed lcm.EventLog raises)."""
        if self._log is not None:
            self._log.close()
            self._log = None
