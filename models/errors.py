"""Exception hierarchy of flapstab.

Every error the toolbox raises on purpose derives from :class:`FlapstabError` and from the builtin
exception a caller would expect (pint/hapsira style), so ``except ValueError`` keeps working.
"""

from __future__ import annotations


class FlapstabError(Exception):
    """Root of all flapstab errors."""


#: at most this many problems are listed in one message (the rest are counted)
MAX_LISTED_PROBLEMS = 20
#: a value echoed in a message is cut to about this many characters
_MAX_VALUE_CHARS = 80
_MAX_ITEMS = 6


def plain(value, limit: int = _MAX_VALUE_CHARS) -> str:
    """A value as messages show it: numbers plainly (``0.0``, never ``np.float64(0.0)``), strings
    quoted with control characters escaped (they never reach a terminal raw), long integers,
    strings, lists and tables shortened to about ``limit`` characters.

    Parameters
    ----------
    value : object
        What a file or caller gave.
    limit : int
        Approximate length of the result [characters].

    Returns
    -------
    str
    """
    return _plain(value, limit, 0)


def _plain(value, limit: int, depth: int) -> str:
    if type(value).__module__ == "numpy" and hasattr(value, "item") and getattr(value, "ndim", 1) == 0:
        value = value.item()  # a numpy scalar: its Python value, never the numpy repr
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        # str() of an integer beyond sys.get_int_max_str_digits() raises; beyond 20 digits give the
        # size (bit_length bounds the digit count to within one)
        if abs(value) < 10 ** 20:
            return str(value)
        digits = int(value.bit_length() * 0.30102999566398) + 1  # exact, or one too many
        if abs(value) < 10 ** (digits - 1):
            digits -= 1
        return f"{'-' if value < 0 else ''}an integer of {digits} digits"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        r = repr(value if len(value) <= limit else value[:limit])  # repr escapes control characters
        return r if len(value) <= limit else r[:-1] + f"...{r[-1]} ({len(value)} characters)"
    if isinstance(value, (list, tuple)) or (type(value).__module__ == "numpy" and hasattr(value, "tolist")):
        seq = list(value.tolist() if hasattr(value, "tolist") else value)
        if depth >= 3:
            return f"[... {len(seq)} items]"
        parts, size = [], 2
        for x in seq[:_MAX_ITEMS]:
            parts.append(_plain(x, max(limit // 2, 12), depth + 1))
            size += len(parts[-1]) + 2
            if size > limit:
                break
        more = f", ... ({len(seq)} items)" if len(parts) < len(seq) else ""
        return "[" + ", ".join(parts) + more + "]"
    if isinstance(value, dict):
        keys = list(value)
        shown = ", ".join(_plain(k, 24, depth + 1) for k in keys[:_MAX_ITEMS])
        return "{table with keys " + shown + (", ..." if len(keys) > _MAX_ITEMS else "") + "}"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


class ModelFileError(ValueError, FlapstabError):
    """A model file or derivative table is malformed: names the file, the key, the value and what
    was expected (with its unit).

    Several problems of one file are reported together: ``problems`` holds one ModelFileError per
    problem; the message starts with a one-line summary and lists them one per line. ``key`` is then
    the first problem's key and ``keys`` all of them.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None, problems=()):
        self.file = file
        self.key = key
        self.detail = message  # the message without the file and key prefix
        self.problems = tuple(problems)
        self.keys = tuple(p.key for p in self.problems if p.key) if self.problems else ((key,) if key else ())
        where = []
        if file:
            where.append(str(file))
        if key and not self.problems:
            where.append(f"key '{key}'")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)

    @classmethod
    def combine(cls, problems, file: str | None = None) -> "ModelFileError":
        """One error for the ``problems`` (ModelFileErrors) of ``file``: the problem itself when there is
        one, else a summary line naming the keys followed by one line per problem."""
        problems = list(problems)
        if len(problems) == 1:
            p = problems[0]
            return p if p.file == file else cls(p.detail, file=file, key=p.key)
        keys = [p.key for p in problems if p.key]
        listed = problems[:MAX_LISTED_PROBLEMS]
        summary = f"{len(problems)} problems" + (f" (keys {', '.join(repr(k) for k in keys[:MAX_LISTED_PROBLEMS])}"
                                                 + (", ..." if len(keys) > MAX_LISTED_PROBLEMS else "") + ")"
                                                 if keys else "")
        lines = [summary] + [f"  {'key ' + repr(p.key) + ': ' if p.key else ''}{p.detail}" for p in listed]
        if len(problems) > len(listed):
            lines.append(f"  ... and {len(problems) - len(listed)} more")
        return cls("\n".join(lines), file=file, key=keys[0] if keys else None, problems=problems)


class BackendOptionError(ValueError, FlapstabError):
    """A backend option the backend refuses for the flyer it is asked to evaluate (e.g. a grid whose
    real number of points, known only with the flyer, exceeds the memory limit): bad input, not a
    failed analysis."""


class BackendError(RuntimeError, FlapstabError):
    """An aerodynamic backend failed or returned non-finite loads."""


class TrimError(RuntimeError, FlapstabError):
    """Trim did not converge; carries the last controls [rad, Hz for frequency], the residuals [N, N m],
    the iterations, why it stopped (``reason``) and the last control-effectiveness matrix, if any."""

    def __init__(self, message: str, *, controls=None, residual=None, iterations=None, reason: str = "",
                 effectiveness=None):
        self.controls = controls
        self.residual = residual
        self.iterations = iterations
        self.reason = reason
        self.effectiveness = effectiveness
        super().__init__(message)


class AnalysisError(RuntimeError, FlapstabError):
    """The derivative estimation or modal analysis could not be completed."""
