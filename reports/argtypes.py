"""argparse value types shared by the commands: each rejects a bad value with what it expected."""

from __future__ import annotations

import argparse
import math


def integer(lo: int, what: str, hi: int | None = None):
    """An integer in ``[lo, hi]`` (``hi`` None: no upper limit); ``what`` names it in the error (e.g.
    'number of wingbeats')."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = lo - 1
        if n < lo or (hi is not None and n > hi):
            within = f">= {lo}" if hi is None else f"from {lo} to {hi}"
            raise argparse.ArgumentTypeError(f"got {text!r}; expected an integer {what} {within}")
        return n

    return parse


def number(what: str, lo: float = -math.inf, hi: float = math.inf):
    """A finite number in the open interval (``lo``, ``hi``)."""

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if not (lo < x < hi):
            raise argparse.ArgumentTypeError(f"got {text!r}; expected {what}")
        return x

    return parse


def backend_option(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` for a backend constructor option; VALUE is a TOML value (``192``, ``0.5``,
    ``true``) or, when it is not one, a bare string (``inflow=uniform``)."""
    import tomllib

    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"got {text!r}; expected KEY=VALUE, e.g. inflow=uniform or n_time=192")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value
