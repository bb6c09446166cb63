"""The timing of bag playback and the type registry of recording, without ROS.

:class:`PlaybackClock` maps the bag's log time onto the player's clock at ``rate`` times the
recorded pace: a message logged ``d`` ns after the first is due ``d / rate`` ns after the start.
The node passes its clock readings in; nothing here reads a clock. :func:`recording_typestore` is
rosbags' ROS 2 Kilted typestore with this package's messages (``msg_defs/``) added, so a recorded
bag embeds the definitions of every topic it holds.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trc_monitor.base.errors import BagError, InputError
from trc_monitor.base.validate import positive

MSG_PACKAGE = 'trc_monitor_msgs'


@dataclass(frozen=True, kw_only=True)
class PlaybackClock:
    """Bag time <-> player time for one pass through the bag."""

    first_log_ns: int
    start_ns: int
    rate: float = 1.0

    def __post_init__(self) -> None:
        positive('rate', self.rate)

    def due_ns(self, log_ns: int) -> int:
        """The player-clock time at which the message logged at ``log_ns`` is published."""
        return self.start_ns + int(round((log_ns - self.first_log_ns) / self.rate))

    def bag_time_ns(self, now_ns: int) -> int:
        """The bag time that the player clock's ``now_ns`` stands for (the ``/clock`` value)."""
        return self.first_log_ns + int(round((now_ns - self.start_ns) * self.rate))


def msg_dirs() -> list[Path]:
    """Where this package's ``.msg`` files are: the checkout's msg_defs, then installs."""
    import os
    import sys
    here = Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg'
    prefixes = [sys.prefix] + [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(
        os.pathsep) if p]
    return [here] + [Path(p) / 'share' / MSG_PACKAGE / 'msg' for p in prefixes]


def recording_typestore() -> Any:
    """rosbags' Kilted typestore plus ``trc_monitor_msgs`` from the first folder that has them."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ts = get_typestore(Stores.ROS2_KILTED)
    for d in msg_dirs():
        files = sorted(d.glob('*.msg'))
        if files:
            types: dict[str, Any] = {}
            for f in files:
                types.update(get_types_from_msg(f.read_text(encoding='utf-8'),
                                                f'{MSG_PACKAGE}/msg/{f.stem}'))
            ts.register(types)
            return ts
    raise BagError('the trc_monitor_msgs definitions were not found in: '
                   + ', '.join(str(d) for d in msg_dirs()))


def parse_topics(text: list[str] | None) -> tuple[str, ...]:
    """``--topics a b`` or ``--topics a,b`` -> ('a', 'b'); names must start with '/'."""
    out: list[str] = []
    for part in text or []:
        out += [t for t in part.split(',') if t]
    for t in out:
        if not t.startswith('/') or ' ' in t:
            raise InputError(f'--topics: {t!r} is not an absolute topic name')
    return tuple(out)
