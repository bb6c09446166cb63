"""QoS of recorded topics: what ``trc record`` requests, stores, and ``trc play`` offers again.

As rosbag2 does:

* **Record.** The subscription adapts to the publishers' offered QoS: BEST_EFFORT as soon as one
  publisher is best effort (a reliable request matches no best-effort publisher), else
  RELIABLE; TRANSIENT_LOCAL only when every publisher is transient local (so the latched
  messages already sent are received), else VOLATILE.
* **Store.** Every publisher's offered profile goes into ``offered_qos_profiles`` of
  metadata.yaml, in rosbag2's version-9 form (``reliability: best_effort``, ...), written by
  rosbags' Writer.
* **Play.** The publisher offers what the recording had: reliable only if every recorded
  profile was, transient local only if every one was. A bag without profiles plays reliable and
  volatile.

History and depth are not part of what DDS discovery reports; recording and playback keep the
last ``DEPTH`` messages.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DEPTH = 1000


def _name(policy: Any) -> str:
    return str(getattr(policy, 'name', policy)).upper()


def request_for(offered: Sequence[Any]) -> QoSProfile:
    """The subscription QoS that matches every offered profile (rclpy QoSProfile or Qos)."""
    best_effort = any(_name(q.reliability) == 'BEST_EFFORT' for q in offered)
    latched = bool(offered) and all(_name(q.durability) == 'TRANSIENT_LOCAL' for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def playback_qos(recorded: Sequence[Any]) -> QoSProfile:
    """The publisher QoS that offers what the recorded profiles had."""
    reliable = all(_name(q.reliability) != 'BEST_EFFORT' for q in recorded)
    latched = bool(recorded) and all(_name(q.durability) == 'TRANSIENT_LOCAL'
                                     for q in recorded)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _time(d: Duration | Any) -> Any:
    from rosbags.interfaces import QosTime
    ns = int(d.nanoseconds) if isinstance(d, Duration) else int(d)
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def to_bag_qos(q: QoSProfile) -> Any:
    """An offered rclpy profile as rosbags' ``Qos`` record (what metadata.yaml stores)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
    )

    def member(enum: Any, policy: Any) -> Any:
        return enum.__members__.get(_name(policy), enum.UNKNOWN)
    return Qos(history=member(QosHistory, q.history), depth=int(q.depth),
               reliability=member(QosReliability, q.reliability),
               durability=member(QosDurability, q.durability),
               deadline=_time(q.deadline), lifespan=_time(q.lifespan),
               liveliness=member(QosLiveliness, q.liveliness),
               liveliness_lease_duration=_time(q.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))
