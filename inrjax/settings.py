"""Range checks for settings: one error that names the key, the value and what is allowed.

Each stage's dataclass calls these in ``__post_init__``, so a bad value is refused when the
config is built (before anything is simulated, fitted or written), whichever entry point built it.
"""

from __future__ import annotations

from typing import Any, Iterable


class SettingError(ValueError):
    """A setting is out of its allowed range; the message names the key, the value and the range."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _refuse(key: str, value: Any, allowed: str) -> None:
    raise SettingError(f"{key}={value!r} is out of range: must be {allowed}")


def integer_at_least(key: str, value: Any, minimum: int) -> None:
    """``value`` is an integer ``>= minimum`` (a float with an integer value counts)."""
    if not _is_number(value) or int(value) != value or value < minimum:
        _refuse(key, value, f"an integer >= {minimum}")


def positive(key: str, value: Any) -> None:
    """``value`` is a finite number ``> 0``."""
    if not _is_number(value) or not 0 < value < float("inf"):
        _refuse(key, value, "a finite number > 0")


def at_least(key: str, value: Any, minimum: float) -> None:
    """``value`` is a finite number ``>= minimum``."""
    if not _is_number(value) or not minimum <= value < float("inf"):
        _refuse(key, value, f"a finite number >= {minimum}")


def open_interval(key: str, value: Any, lo: float, hi: float) -> None:
    """``lo < value < hi``."""
    if not _is_number(value) or not lo < value < hi:
        _refuse(key, value, f"in ({lo}, {hi})")


def one_of(key: str, value: Any, options: Iterable[Any]) -> None:
    options = tuple(options)
    if value not in options:
        _refuse(key, value, "one of " + ", ".join(repr(o) for o in options))
