"""The rules library: how a value from Python, a scenario's JSON or the command line is checked
against the type the C keeps it in, and how a refusal is said (docs/simulator.md, Every number).

A rule takes a value and returns it normalised, or raises Bad with the problem ("must be a
positive finite number, got -1"); checked(field, rule, value) turns Bad into a FieldError naming
the field. sim/world.py's RULES are built from these, one per World field; the scenario loader,
psc sim's options and the metrics use them too. A number of any size reaches a rule as the
number it is (from_text and integer read text, real converts) and is refused by its size;
show() quotes a value in at most about 200 characters.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import PscError
from . import layouts

U32_MAX = 0xFFFFFFFF
MAX_SECONDS = U32_MAX / 1e6     # periods, ticks, delays and timeouts are 32-bit microseconds in C
MAX_TIME_US = 1 << 53           # world time is uint64 microseconds, which sim/engine/clock.c computes in
MAX_TIME = MAX_TIME_US / 1e6    # doubles, exact below 2^53: 9.007e9 s (285 years) ends every run
F32_MAX = layouts.F32_MAX       # positions, ranges, speeds, headings are float32 in C


def microseconds(seconds: float) -> int:
    """Seconds as whole microseconds (the rules keep the C's 32-bit ones in range)."""
    return int(round(float(seconds) * 1e6))


class FieldError(PscError, ValueError):
    """A bad value for one field: `field` names it (a World field, or a scenario's run key),
    `problem` says what is wrong ("must be ..., got ..."); str(e) is both. For a list's item,
    `item` is its index and `detail` the problem of that item alone (psc names the option that
    gave it: simulate.blame)."""

    def __init__(self, field: str, problem: str, item: int | None = None, detail: str | None = None) -> None:
        super().__init__(field, problem)
        self.field, self.problem = field, problem
        self.item, self.detail = item, problem if detail is None else detail

    def __str__(self) -> str:
        return f"{self.field} {self.problem}"


class Bad(Exception):
    """A rule's refusal: the problem, without the field (checked() names the field); of a list's
    item, its index and that item's own problem as data (Bad.of_item)."""

    def __init__(self, problem: str, item: int | None = None, detail: str | None = None) -> None:
        super().__init__(problem)
        self.item, self.detail = item, problem if detail is None else detail

    @classmethod
    def of_item(cls, k: int, problem: Any) -> Bad:
        return cls(f"item {k} {problem}", k, str(problem))


Rule = Callable[[Any], Any]


def checked(field: str, rule: Rule, value: Any) -> Any:
    """rule(value), normalised, or a FieldError naming the field."""
    try:
        return rule(value)
    except Bad as e:
        raise FieldError(field, str(e), e.item, e.detail) from None


# values: each rule takes a value (Python's, a scenario's JSON or a parsed option) and returns it
# normalised, or raises Bad

SHOW_ITEMS = 6      # a message quotes at most this many items of a list, then says how many more
SHOW_CHARS = 60     # and at most about this many characters of a string
MAX_DIGITS = 10 ** 6  # an integer read from text keeps its digits up to this many (integer())


def show(v: Any) -> str:
    """A value as a message quotes it: JSON-like, short whatever its size (the first items of a
    long list and how many more, a long string cut, a huge integer by its digits, and the whole
    at most about 200 characters)."""
    text = _show(v, 0)
    return text if len(text) <= 200 else text[:160] + " ..."


def _show(v: Any, depth: int) -> str:
    if isinstance(v, str):
        cut = v if len(v) <= SHOW_CHARS else v[:SHOW_CHARS - 20]
        text = repr(cut) if depth == 0 else json.dumps(cut)
        return text if cut is v else f"{text}... ({len(v)} characters)"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        v = int(v)
        if v.bit_length() <= 64:
            return str(v)
        try:
            digits = len(str(abs(v)))
        except ValueError:  # more digits than str() makes (4300)
            digits = math.floor(v.bit_length() * math.log10(2)) + 1  # or one more than it has:
            digits -= digits <= MAX_DIGITS and abs(v) < 10 ** (digits - 1)
        if digits > MAX_DIGITS:
            return f"a{' negative' if v < 0 else ''} number of more than {MAX_DIGITS:,} digits"
        return f"a{' negative' if v < 0 else ''} {digits}-digit number"
    if isinstance(v, (float, np.floating)):
        return json.dumps(float(v)) if math.isfinite(v) else repr(float(v))
    if isinstance(v, range):
        return f"{_show(v.start, 1)}-{_show(v.stop - 1, 1)}" if v.start < v.stop else "[]"
    if isinstance(v, np.ndarray):
        if v.size > 8:
            return f"an array of shape {v.shape}"
        v = v.tolist()
    if isinstance(v, dict):
        if depth >= 4:
            return "{...}"
        shown = [f"{_show(str(k), 1)}: {_show(x, depth + 1)}" for k, x in list(v.items())[:SHOW_ITEMS]]
        return "{" + ", ".join(shown + [f"... and {len(v) - SHOW_ITEMS} more"] * (len(v) > SHOW_ITEMS)) + "}"
    if isinstance(v, (list, tuple)):
        if depth >= 4:
            return "[...]"
        shown = [_show(x, depth + 1) for x in v[:SHOW_ITEMS]]
        return "[" + ", ".join(shown + [f"... and {len(v) - SHOW_ITEMS} more"] * (len(v) > SHOW_ITEMS)) + "]"
    text = repr(v)
    return text if len(text) <= SHOW_CHARS else text[:SHOW_CHARS - 20] + f"... ({len(text)} characters)"


def cut(text: str) -> str:
    """Text a message repeats as it is (an option's, with its paths), cut when long: it may be megabytes."""
    return text if len(text) <= 200 else f"{text[:160]}... ({len(text)} characters)"


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def scalar(v: Any) -> Any:
    """A 0-d numpy array as the number it holds; anything else as it is."""
    return v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v


def real(v: Any) -> float:
    """A number as a float64: an integer too large for one is +-inf (so rules refuse it, as
    they refuse inf, rather than fail converting it)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def integer(text: str) -> int:
    """A decimal integer's text as an int, of any length: beyond Python's 4300 digits for str ->
    int, one of the same sign and number of digits (up to MAX_DIGITS; every rule refuses it, by
    its size). ValueError when the text is no integer."""
    try:
        return int(text, 10)
    except ValueError:
        t = text.strip()
        digits = t[1:] if t[:1] in "+-" else t
        if not (len(digits) > 4000 and digits.isascii() and digits.isdigit()):
            raise
        big = int(digits[:4000]) * 10 ** (min(len(digits), MAX_DIGITS + 1) - 4000)  # (more: slow, and refused)
        return -big if t.startswith("-") else big


def from_text(text: str) -> Any:
    """An option's text as the number it reads as (a whole number as an int, of any length),
    else the text itself, so the field's rule says what it expected."""
    try:
        return integer(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def float32_ok(x: Any) -> Any:
    """Where float64 values stay finite as float32 (what the C keeps): |x| up to F32_MAX."""
    with np.errstate(over="ignore", invalid="ignore"):
        return np.isfinite(np.asarray(x, np.float64).astype(np.float32))


def float_array(v: Any) -> np.ndarray | None:
    """A list or array of numbers (no bools, no text, no ranges) as float64, integers too large
    for one as +-inf; None when it is not one."""
    if isinstance(v, np.ndarray):
        return v.astype(np.float64) if v.dtype.kind in "iuf" else None
    if not isinstance(v, (list, tuple)) or not _numeric(v):  # (numpy would fill an array from a range)
        return None
    try:
        return np.array(v, dtype=np.float64)
    except OverflowError:  # a huge int somewhere: convert the leaves one by one
        return np.array(_reals(v), dtype=np.float64)
    except (TypeError, ValueError):  # ragged
        return None


def _reals(v: Any) -> Any:
    return [_reals(x) for x in v] if isinstance(v, (list, tuple)) else real(v) if is_number(v) else v


NUMBERS = (int, float, np.integer, np.floating)
BOOLS = (bool, np.bool_)


def _numeric(v: list | tuple) -> bool:
    """Whether a nested list holds numbers only (a bool, which numpy would take as 0 or 1, is none),
    at C speed per level: a million positions in about half a second."""
    types = set(map(type, v))
    lists = {t for t in types if t in (list, tuple)}
    for t in types - lists:
        if t is np.ndarray:
            if not all(x.dtype.kind in "iuf" for x in v if type(x) is np.ndarray):
                return False
        elif not issubclass(t, NUMBERS) or issubclass(t, BOOLS):
            return False
    return not lists or all(map(_numeric, v if types == lists else (x for x in v if type(x) in lists)))


@dataclass(frozen=True)
class Number:
    """A number that `ok` (vectorised over float64) accepts, described by `what`."""

    what: str
    ok: Callable[[Any], Any]

    def __call__(self, v: Any) -> float:
        v = scalar(v)
        if not (is_number(v) and self.ok(np.float64(real(v)))):
            raise Bad(f"must be {self.what}, got {show(v)}")
        return float(v)


def number(positive: bool = False, below: float | None = None, at_most: float | None = None) -> Number:
    """A number >= 0 (> 0 when positive) that the C's float32 holds, and < below or <= at_most
    when given."""
    kind = "positive" if positive else "non-negative"
    bound = (f" below {below:g}" if below is not None else f" at most {at_most:g}" if at_most is not None
             else f" up to {F32_MAX:.6g} (float32)")

    def ok(x: Any) -> Any:
        good = np.isfinite(x) & float32_ok(x) & ((x > 0) if positive else (x >= 0))
        if below is not None:
            good &= x < below
        if at_most is not None:
            good &= x <= at_most
        return good
    return Number(f"a {kind} finite number{bound}", ok)


def finite32(what: str = "a finite number") -> Number:
    """Any number the C's float32 holds (a heading, a coordinate)."""
    return Number(f"{what} up to {F32_MAX:.6g} in size (float32)", lambda x: np.isfinite(x) & float32_ok(x))


def seconds(positive: bool) -> Number:
    """A duration the C keeps in 32-bit microseconds: at least 1 µs when positive, at most MAX_SECONDS."""
    lo = 1 if positive else 0

    def ok(x: Any) -> Any:
        with np.errstate(invalid="ignore", over="ignore"):
            us = np.round(x * 1e6)
        return np.isfinite(x) & (x >= 0) & (us >= lo) & (us <= U32_MAX)
    return Number(f"a {'positive' if positive else 'non-negative'} finite number of seconds up to "
                  f"{MAX_SECONDS:.6g}", ok)


def time(positive: bool = False) -> Number:
    """A moment (or a span) of world time, which the C keeps in 64-bit microseconds and computes
    in doubles: at most MAX_TIME seconds."""
    def ok(x: Any) -> Any:
        return np.isfinite(x) & ((x > 0) if positive else (x >= 0)) & (x <= MAX_TIME)
    return Number(f"a {'positive' if positive else 'non-negative'} finite number of seconds up to "
                  f"{MAX_TIME:.6g}", ok)


def whole(lo: int, hi: int) -> Rule:
    """A whole number from lo to hi (the C type's range): an int, or a float with no fraction."""
    def rule(v: Any) -> int:
        v = scalar(v)
        whole_number = isinstance(v, (int, np.integer)) or (is_number(v) and float(v).is_integer())
        if not (is_number(v) and whole_number and lo <= v <= hi):
            raise Bad(f"must be a whole number from {lo} to {hi}, got {show(v)}")
        return int(v)
    return rule


def optional(rule: Rule) -> Rule:
    """None (the default the Swarm works out), or the rule's value."""
    return lambda v: None if v is None else rule(v)


def boolean(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise Bad(f"must be true or false, got {show(v)}")
    return bool(v)


def numbers(v: Any, counts: tuple[int, ...], what: str) -> list[float]:
    """A short list of numbers the C's float32 holds, of one of the counts."""
    v = scalar(v)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (list, tuple)) or len(v) not in counts or not all(
            is_number(x) and math.isfinite(real(x)) for x in v):
        raise Bad(f"must be {what}, got {show(v)}")
    if not float32_ok([real(x) for x in v]).all():
        raise Bad(f"must be {what}, each up to {F32_MAX:.6g} in size (float32), got {show(v)}")
    return [float(x) for x in v]


def listof(rule: Rule) -> Rule:
    """A list (or tuple) of items, each checked by rule: a tuple of the normalised items."""
    def check(v: Any) -> tuple[Any, ...]:
        if isinstance(v, np.ndarray) and v.ndim:
            v = list(v)
        if not isinstance(v, (list, tuple)):
            raise Bad(f"must be a list, got {show(v)}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(rule(x))
            except Bad as e:
                raise Bad.of_item(i, e) from None
        return tuple(out)
    return check


def per_robot(one: Rule, each: Number) -> Rule:
    """A field that is one value (`one`'s rule) or one number per robot (each by `each`): a
    float64 array then."""
    def rule(v: Any) -> Any:
        v = scalar(v)
        if isinstance(v, str) or is_number(v) or not isinstance(v, (list, tuple, np.ndarray)):
            return one(v)
        a = float_array(v)
        if a is None or a.ndim != 1 or not len(a):
            raise Bad(f"must be one value or a list of one number per robot, got {show(v)}")
        bad = np.flatnonzero(~each.ok(a))
        if len(bad):
            raise Bad.of_item(int(bad[0]), f"must be {each.what}, got {show(v[bad[0]])}")
        return a
    return rule


def one_of(names: tuple[str, ...]) -> Rule:
    def check(v: Any) -> str:
        if isinstance(v, str) and v in names:
            return v
        raise Bad(f"must be {' or '.join(names)}, got {show(v)}")
    return check


def named_or(names: tuple[str, ...], rule: Rule, what: str) -> Rule:
    def check(v: Any) -> Any:
        if isinstance(v, str) and v in names:
            return v
        try:
            return rule(v)
        except Bad:
            raise Bad(f"must be {what}, got {show(v)}") from None
    return check
