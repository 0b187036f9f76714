"""docs/validation.md: the table of cases, the bands of the known limitations, and docs/validation.html.

Every case runs once (``stability.validation.run_validation``, the slow ones included: about 1.5
minutes, most of it the two uvlm phase sweeps).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable


@lru_cache(maxsize=1)
def results():
    from stability.validation import run_validation

    return tuple(run_validation())


def _cell(x) -> str:
    s = f"{x:.4g}" if isinstance(x, float) else str(x)
    return s.replace("|", "\\|")


def table() -> str:
    """The validation table (Markdown)."""
    rows = ["| id | source | quantity | paper | ours | tolerance | result |", "|---|---|---|---|---|---|---|"]
    for r in results():
        rows.append("| " + " | ".join(_cell(c) for c in (r.id, r.source, r.quantity, r.paper, r.ours, r.tolerance,
                                                           r.status)) + " |")
    from reports.commands.validate import summary

    return "\n".join(rows) + f"\n\n{summary(results())}.\n"


def bands() -> str:
    """The known limitations: the number each band applies to, its value now and the band."""
    rows = ["| id | number | now | band | result | why this width |", "|---|---|---|---|---|---|"]
    for r in results():
        if r.band is None:
            continue
        now = "-" if r.value is None else f"{r.value:.4g}"
        rows.append("| " + " | ".join(_cell(c) for c in (r.id, r.band.measure, now, f"{r.band.low:g} to {r.band.high:g}",
                                                           r.status, r.band.why)) + " |")
    return "\n".join(rows) + "\n"


def cases_of(prefixes) -> Callable:
    """A list of the cases whose source starts with one of ``prefixes``: paper, ours and verdict."""

    def run() -> str:
        lines = []
        for r in results():
            if r.source.startswith(prefixes):
                line = f"- `{r.id}` ({r.quantity}): paper {_cell(r.paper)}, ours {_cell(r.ours)}; {r.status}"
                if r.band is not None:
                    now = "-" if r.value is None else f"{r.value:.4g}"
                    line += f" ({r.band.measure} {now}, band {r.band.low:g} to {r.band.high:g})"
                lines.append(line + ".")
        return "\n".join(lines) + "\n"

    return run


def page() -> str:
    """docs/validation.html: the page of ``flapstab validate --html``."""
    from reports.validation_html import validation_html

    return validation_html(list(results()))


SECTIONS = {"validation-table": table, "validation-bands": bands,
            "validation-cases-004": cases_of(("004",)), "validation-cases-000": cases_of(("000",)),
            "validation-cases-001": cases_of(("001",)), "validation-cases-003": cases_of(("003",)),
            "validation-cases-sun-xiong": cases_of(("Sun & Xiong",)), "validation-cases-002": cases_of(("002",))}
FILES = {"validation.html": page}
