"""An attempt's process lives no longer than the solving process that forked it, however that
ends (SIGKILL included): the race's children (redundancy.schemes.costate.race) call
:func:`die_with_parent` first."""

from __future__ import annotations

import os
import signal
import threading
import time

__all__ = ["die_with_parent", "WATCHDOG_PERIOD"]

#: s between an attempt's process's looks at whether the solving process is still there
WATCHDOG_PERIOD = 0.2


def die_with_parent(parent: int) -> None:
    """End this process when process ``parent`` ends: Linux's parent-death signal where it has
    one, and everywhere a watchdog thread that exits once the parent is gone (the process is
    re-parented: its parent pid changes)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # it died before the signal was asked for
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(WATCHDOG_PERIOD)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="parent-watchdog").start()
