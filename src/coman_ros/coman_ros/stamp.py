"""Stamps (builtin_interfaces/Time, or coman_ros.cdr's TimeView) as seconds: the one conversion of the project."""
from __future__ import annotations


def stamp_seconds(stamp) -> float:
    """`stamp` (sec, nanosec) in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def header_seconds(msg) -> float:
    """The stamp of a stamped message's header, in seconds."""
    return stamp_seconds(msg.header.stamp)
