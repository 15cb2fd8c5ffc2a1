"""Teleoperation of the IK's Cartesian tasks, without ROS: twist checks and scaling, task switching, the key map.

The node (coman_bringup.teleop_node) is a thin adapter around three things defined here:
  - `Relay`: what to publish for each incoming /cmd_vel twist and each task switch (one zero twist to the old
    task when it was moving; consecutive zero twists forwarded once, so a joystick idling at zero does not
    override a pose reference sent by someone else);
  - `handle_key`: the keyboard map as a pure function (key, state) -> (new state, action);
  - `KeyHold`: a held key seen through terminal key repeat (press, repeats, inferred release) at a fixed rate.
`RawTerminal` puts a terminal in cbreak mode (no echo, no line buffering) and always restores it.

Twists are 6-vectors [vx, vy, vz, wx, wy, wz] (m/s, rad/s) in the frame they are expressed in.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace

from coman_description import load_description

TASKS = ("l_wrist", "r_wrist", "l_sole", "r_sole", "com")
ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------- checks, scaling
def check_task(task: str) -> str | None:
    """None if `task` is a teleoperable task, else the reason."""
    if task not in TASKS:
        return f"unknown task {task!r} (one of {', '.join(TASKS)})"
    return None


def check_frame(frame: str) -> str | None:
    """None if `frame` is `world` or a frame of the URDF (what the IK accepts as frame_id), else the reason."""
    if frame == "world" or frame in load_description().frames:
        return None
    return f"unknown frame {frame!r} (world or a frame of the URDF, e.g. Waist, r_wrist)"


def check_twist(twist) -> str | None:
    """None if the 6 values are finite numbers, else the reason."""
    if len(twist) != 6:
        return f"a twist has 6 values, got {len(twist)}"
    if not all(math.isfinite(v) for v in twist):
        return "twist contains NaN or inf"
    return None


def scale_twist(twist, linear_scale: float, angular_scale: float) -> tuple:
    """[v * linear_scale, w * angular_scale] as floats."""
    return tuple(float(v) * linear_scale for v in twist[:3]) + tuple(float(w) * angular_scale for w in twist[3:])


def is_zero(twist) -> bool:
    return all(v == 0.0 for v in twist)


# ---------------------------------------------------------------------------------------------- the relay
class Relay:
    """Decides what the node publishes: a list of (task, twist) per input, in publishing order.

    `twist(raw)`: a /cmd_vel twist -> [(task, scaled twist)], or [] if it is a repeated zero; raises ValueError
    (with the reason) on a bad twist. `select(task)`: switch the task -> [(old task, zero twist)] if the old
    task was last sent a non-zero twist (it stops at once and holds), else []. Raises ValueError on an unknown
    task.
    """

    def __init__(self, task: str = "r_wrist", linear_scale: float = 1.0, angular_scale: float = 1.0):
        reason = check_task(task)
        if reason:
            raise ValueError(reason)
        self.task = task
        self.linear_scale = linear_scale
        self.angular_scale = angular_scale
        self._last_sent: dict[str, tuple] = {}  # task -> last twist published to it

    def moving(self, task: str) -> bool:
        return not is_zero(self._last_sent.get(task, ZERO))

    def twist(self, raw) -> list:
        reason = check_twist(raw)
        if reason:
            raise ValueError(reason)
        out = scale_twist(raw, self.linear_scale, self.angular_scale)
        if check_twist(out):  # finite, but beyond the float range once scaled
            raise ValueError(f"twist overflows once scaled ({self.linear_scale:g}, {self.angular_scale:g}): {out}")
        if is_zero(out) and self.task in self._last_sent and not self.moving(self.task):
            return []  # already stopped: a stream of zeros must not keep overriding other references
        self._last_sent[self.task] = out
        return [(self.task, out)]

    def select(self, task: str) -> list:
        reason = check_task(task)
        if reason:
            raise ValueError(reason)
        old, self.task = self.task, task
        if old == task or not self.moving(old):
            return []
        self._last_sent[old] = ZERO
        return [(old, ZERO)]

    def stop(self) -> list:
        """A zero twist to the selected task if it is moving (space in keyboard mode)."""
        if not self.moving(self.task):
            return []
        self._last_sent[self.task] = ZERO
        return [(self.task, ZERO)]


# ---------------------------------------------------------------------------------------------- keyboard
# motion keys -> (axis of the twist, sign); axes 0-2 linear x y z, 3-5 angular about x y z
MOTION_KEYS = {
    "w": (0, +1), "s": (0, -1), "up": (0, +1), "down": (0, -1),
    "a": (1, +1), "d": (1, -1), "left": (1, +1), "right": (1, -1),
    "r": (2, +1), "f": (2, -1),
    "u": (3, +1), "j": (3, -1),  # roll
    "i": (4, +1), "k": (4, -1),  # pitch
    "o": (5, +1), "l": (5, -1),  # yaw
}
TASK_KEYS = {str(k + 1): task for k, task in enumerate(TASKS)}
SPEED_FACTOR = 1.25

HELP = ("move: w/s x+-  a/d y+-  r/f z+-  (arrows x, y)   rotate: u/j roll+-  i/k pitch+-  o/l yaw+-\n"
        "space stop   task: " + " ".join(f"{k} {t}" for k, t in TASK_KEYS.items()) + ", tab/shift-tab next/prev\n"
        "+/- speed   h help   q quit")

_ESCAPES = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left", "\x1b[Z": "backtab",
            "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left"}
_NAMED = {"\t": "tab", " ": "space", "\x03": "quit", "\x04": "quit", "\x1b": "escape", "\r": "enter",
          "\n": "enter", "?": "h"}


def parse_keys(data: bytes | str) -> list[str]:
    """Bytes read from a terminal -> key names: letters as themselves (lower case), 'up'/'down'/'left'/'right',
    'tab', 'backtab' (shift-tab), 'space', 'quit' (Ctrl-C, Ctrl-D), 'escape'; unknown escape sequences dropped."""
    text = data.decode("utf-8", "replace") if isinstance(data, bytes) else data
    keys, i = [], 0
    while i < len(text):
        if text[i] == "\x1b" and i + 1 < len(text) and text[i + 1] in "[O":
            j = i + 2
            while j < len(text) and not (text[j].isalpha() or text[j] == "~"):
                j += 1
            seq = text[i:j + 1]
            if seq in _ESCAPES:
                keys.append(_ESCAPES[seq])
            i = j + 1
            continue
        ch = text[i]
        keys.append(_NAMED.get(ch, ch.lower()))
        i += 1
    return keys


@dataclass(frozen=True)
class KeyState:
    task: str = "r_wrist"
    linear_speed: float = 0.05  # m/s of a motion key
    angular_speed: float = 0.2  # rad/s


@dataclass(frozen=True)
class KeyAction:
    """What a key asks for: at most one of twist / select / stop / quit / help (none: key ignored)."""
    twist: tuple | None = None  # a motion key: the twist to publish while it is held
    select: str | None = None  # switch to this task
    stop: bool = False
    quit: bool = False
    help: bool = False
    speed_changed: bool = False


def handle_key(key: str, state: KeyState) -> tuple[KeyState, KeyAction]:
    """The key map, as a pure function of the key name (see `parse_keys`) and the state."""
    if key in MOTION_KEYS:
        axis, sign = MOTION_KEYS[key]
        twist = [0.0] * 6
        twist[axis] = sign * (state.linear_speed if axis < 3 else state.angular_speed)
        return state, KeyAction(twist=tuple(twist))
    if key in TASK_KEYS:
        task = TASK_KEYS[key]
        return replace(state, task=task), KeyAction(select=task)
    if key in ("tab", "backtab"):
        k = TASKS.index(state.task) + (1 if key == "tab" else -1)
        task = TASKS[k % len(TASKS)]
        return replace(state, task=task), KeyAction(select=task)
    if key == "space":
        return state, KeyAction(stop=True)
    if key in ("+", "=", "-", "_"):
        f = SPEED_FACTOR if key in ("+", "=") else 1.0 / SPEED_FACTOR
        new = replace(state, linear_speed=min(max(state.linear_speed * f, 0.001), 0.2),
                      angular_speed=min(max(state.angular_speed * f, 0.005), 1.0))
        return new, KeyAction(speed_changed=True)
    if key in ("q", "quit", "escape"):
        return state, KeyAction(quit=True)
    if key == "h":
        return state, KeyAction(help=True)
    return state, KeyAction()


class KeyHold:
    """A motion key held down, seen through terminal key repeat (no key-release events in a terminal).

    `press(twist, now)` on every key event; `tick(now)` at the publishing rate returns the twist to publish
    while the key counts as held, one ZERO when it counts as released (no repeat for `repeat_timeout_s` once
    repeats have been seen, or for `first_timeout_s` after a single press, which covers the terminal's initial
    repeat delay), then None. `release()` (space, task switch) stops at once: the next tick returns None.
    """

    def __init__(self, rate_hz: float = 30.0, first_timeout_s: float = 0.6, repeat_timeout_s: float = 0.15):
        self.period = 1.0 / rate_hz
        self.first_timeout_s = first_timeout_s
        self.repeat_timeout_s = repeat_timeout_s
        self.twist: tuple | None = None
        self._last_press = 0.0
        self._repeats = 0
        self._next = 0.0

    @property
    def held(self) -> bool:
        return self.twist is not None

    def press(self, twist: tuple, now: float) -> None:
        if self.twist == twist:
            self._repeats += 1
        else:
            self.twist, self._repeats, self._next = tuple(twist), 0, now  # a new key publishes at once
        self._last_press = now

    def release(self) -> None:
        self.twist, self._repeats = None, 0

    def tick(self, now: float) -> tuple | None:
        if self.twist is None:
            return None
        timeout = self.repeat_timeout_s if self._repeats else self.first_timeout_s
        if now - self._last_press > timeout:
            self.release()
            return ZERO
        if now < self._next - 0.5 * self.period:  # half a period of slack: a timer's jitter skips no beat
            return None
        self._next = max(self._next + self.period, now + 0.5 * self.period)  # no bursts after a stall
        return self.twist


# ---------------------------------------------------------------------------------------------- terminal
class RawTerminal:
    """cbreak mode (keys arrive one by one, no echo) on `fd` for the duration of a `with`; restored on exit,
    also on exceptions. Not a terminal: `active` is False and nothing is changed."""

    def __init__(self, fd: int):
        self.fd = fd
        self.active = False
        self._saved = None

    def __enter__(self) -> "RawTerminal":
        import termios
        import tty

        if not os.isatty(self.fd):
            return self
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd, termios.TCSANOW)
        self.active = True
        return self

    def __exit__(self, *exc) -> None:
        self.restore()

    def restore(self) -> None:
        if self._saved is not None:
            import termios

            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None
        self.active = False

    def read(self, timeout_s: float = 0.0) -> bytes:
        """What the terminal has (b'' if nothing within `timeout_s`)."""
        import select

        ready, _, _ = select.select([self.fd], [], [], timeout_s)
        if not ready:
            return b""
        data = os.read(self.fd, 64)
        if data == b"":
            return b"\x04"  # end of input: quit
        return data


def status_line(state: KeyState, frame: str, twist: tuple | None) -> str:
    moving = "stopped" if twist is None or is_zero(twist) else \
        "moving " + " ".join(f"{v:+.3f}" for v in twist)
    return (f"task {state.task:8s} frame {frame}  speed {state.linear_speed:.3f} m/s "
            f"{state.angular_speed:.2f} rad/s  {moving}")
