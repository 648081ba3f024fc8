"""The host's share of this VM's CPU time (steal, /proc/stat): what the realtime verdicts of the suite and the
proof runs of bench/suite.py read to tell a slow machine from a slow product. Standard library only, so a
script can import it without the product."""
from __future__ import annotations


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs so far (/proc/stat; (0, 0) where there is none): the host's share of
    this VM's time is the difference of two readings (steal_share)."""
    try:
        with open("/proc/stat") as fh:
            fields = [int(v) for v in fh.readline().split()[1:9]]
    except OSError:
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields)


def steal_share(since: tuple[int, int], until: tuple[int, int] | None = None) -> float:
    """The steal share of the CPU time from the cpu_times() reading `since` to `until` (default now); nan if no
    CPU time passed between them."""
    steal, total = (b - a for b, a in zip(until if until is not None else cpu_times(), since))
    return steal / total if total > 0 else float("nan")
