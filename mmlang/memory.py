"""The memory a process owns, at its peak: what a run needs of a machine's RAM.

``getrusage``'s peak resident size counts every page mapped into the process, the pages of the
memory-mapped datasets it reads included; those belong to the page cache, which the kernel
drops when memory is short (a large run reading its 7.8 GB of pixels once records 14.5 GiB
there while about 1 GiB is its own). The owned memory is the anonymous and shared-memory part
(``RssAnon`` + ``RssShmem`` of ``/proc/self/status``), whose peak a daemon thread samples.
"""

from __future__ import annotations

import resource
import threading
from pathlib import Path

STATUS = Path("/proc/self/status")
OWNED_FIELDS = ("RssAnon", "RssShmem")


def owned_bytes() -> int | None:
    """The memory this process owns now (None where ``/proc/self/status`` has no such fields)."""
    try:
        fields = dict(line.split(":", 1) for line in STATUS.read_text().splitlines() if ":" in line)
        return sum(int(fields[name].split()[0]) * 1024 for name in OWNED_FIELDS)
    except (OSError, KeyError, ValueError):
        return None


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and of its child processes that have ended: with
    wall time, how much of the machine a run or a benchmark had."""
    return sum(u.ru_utime + u.ru_stime for u in map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)))


def peak_resident_bytes() -> int:
    """``getrusage``'s peak resident size (mapped file pages included), in bytes (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class OwnedMemoryPeak:
    """Samples ``owned_bytes`` every ``interval`` seconds from its creation until ``stop``;
    ``peak`` is the largest sample (None where the system cannot tell)."""

    def __init__(self, interval: float = 0.25) -> None:
        self.peak = owned_bytes()
        self._interval, self._stopped = interval, threading.Event()
        if self.peak is not None:
            threading.Thread(target=self._sample, name="owned-memory-peak", daemon=True).start()

    def _sample(self) -> None:
        while not self._stopped.wait(self._interval):
            now = owned_bytes()
            if now is not None and (self.peak is None or now > self.peak):
                self.peak = now

    def stop(self) -> int | None:
        """Stop sampling (after one last sample); the peak."""
        self._stopped.set()
        now = owned_bytes()
        if now is not None and (self.peak is None or now > self.peak):
            self.peak = now
        return self.peak
