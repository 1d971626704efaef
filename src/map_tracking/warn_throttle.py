"""Warnings throttled per kind of problem, not per line of code (the Python twin of map_tracking/ros/warn_throttle.h).

rospy.logwarn_throttle keeps one timer per call site, so a site that reports many reasons shows only the first of
each period. Here each kind has its own period, and the warning let through says how many of its kind were held
back. ROS-free: the caller passes the time.
"""
import re
from typing import Dict, List, Optional

MAX_KINDS = 64   # kinds with a throttle of their own; all further kinds share one more
_OTHER = '(other kinds)'


def reason_kind(reason: str) -> str:
    """The kind of a reason text: every run of digits replaced by '#' ("track 17: ..." and "track 4: ..." are one)."""
    return re.sub(r'\d+', '#', reason)


class WarnThrottle:
    def __init__(self, period: float):
        self.period = period
        self._last: Dict[str, float] = {}
        self._held: Dict[str, int] = {}

    def allow(self, kind: str, now: float) -> Optional[int]:
        """None when a warning of `kind` is held back at time `now` (s); else how many of its kind were held back
        since the last one let through."""
        if kind not in self._last and len(self._last) >= MAX_KINDS:
            kind = _OTHER
        last = self._last.get(kind)
        if last is not None and now - last < self.period:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last[kind] = now
        return self._held.pop(kind, 0)

    def filter(self, reasons: List[str], now: float) -> List[str]:
        """The reasons to log now, each with the number of its kind held back appended when there were some."""
        out = []
        for reason in reasons:
            held = self.allow(reason_kind(reason), now)
            if held is not None:
                out.append(reason + (f' ({held} more of this kind since the last such warning)' if held else ''))
        return out
