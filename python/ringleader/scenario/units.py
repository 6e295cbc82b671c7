"""The one grammar of durations, for scenario files, command-line flags (``--latency``,
``--jitter``, ``--flush``) and the impairment spec of a control message (docs/scenarios.md,
"Durations").

A duration is a number of seconds (a TOML or JSON number) or a string of a number and a unit:
``"20ms"``, ``"20 ms"``, ``"1.5s"``, ``"250us"`` (or ``"250µs"``), ``"100ns"``. A string without
a unit (``"50"``, what a flag ``--latency 50`` gives) is refused rather than taken as seconds: in
a flag it is almost always milliseconds meant, and 50 s of latency would ruin the run without a
word.
"""

from __future__ import annotations

import math
import re

__all__ = ["DURATION_UNITS", "parse_duration"]

DURATION_UNITS = {"ns": 1e-9, "us": 1e-6, "µs": 1e-6, "ms": 1e-3, "s": 1.0}
_NUMBER = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_DURATION_RE = re.compile(r"\s*(" + _NUMBER + r")\s*(ns|us|µs|ms|s)\s*")
_BARE_RE = re.compile(r"\s*" + _NUMBER + r"\s*")
HINT = "(use e.g. \"20ms\", \"1s\" or a number of seconds)"


def _short(v, n: int = 40) -> str:
    r = repr(v) if not isinstance(v, int) or abs(v) < 10 ** 30 else "a huge integer"
    return r if len(r) <= n else r[:n] + "..."


def parse_duration(value, *, signed: bool = False) -> float:
    """Seconds from a number of seconds or a string with a unit (module docstring); with
    ``signed`` a negative value is allowed (a clock offset). ValueError saying what is wrong
    and what is allowed: not a duration, a string without a unit, negative, not finite."""
    if isinstance(value, str):
        m = _DURATION_RE.fullmatch(value)
        if m is None:
            if _BARE_RE.fullmatch(value):
                n = value.strip()
                raise ValueError(f"duration {_short(value)} has no unit (write \"{n}ms\" or "
                                 f"\"{n}s\"; a string needs one of ns, us, ms, s)")
            raise ValueError(f"not a duration: {_short(value)} {HINT}")
        f = float(m.group(1)) * DURATION_UNITS[m.group(2)]
        if not math.isfinite(f):
            raise ValueError(f"duration {_short(value)} is too large")
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError("must be a duration (a string such as \"20ms\" or a number of "
                         f"seconds), got {type(value).__name__}")
    else:
        try:
            f = float(value)
        except OverflowError:
            raise ValueError(f"duration {_short(value)} is too large") from None
        if not math.isfinite(f):
            raise ValueError(f"duration must be finite, got {value!r}")
    if not signed and not f >= 0.0:
        raise ValueError(f"a duration must be >= 0, got {_short(value)}")
    return f
