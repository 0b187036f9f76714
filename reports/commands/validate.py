"""``flapstab validate [--json] [--case ID] [--fast] [--html FILE]``: the validation suite against the
source papers."""

from __future__ import annotations

import json
import sys

NAME = "validate"


def add_parser(sub):
    p = sub.add_parser(NAME, help="run the validation cases against the source papers (000-004)")
    p.add_argument("--json", action="store_true", help="print the flapstab-validation/1 document")
    p.add_argument("--case", action="append", metavar="ID", help="run only this case (repeatable)")
    p.add_argument("--fast", action="store_true", help="only the fast cases (those the test suite runs)")
    p.add_argument("--output", metavar="FILE", help="write the report to FILE (atomically)")
    p.add_argument("--html", metavar="FILE",
                   help="also write an HTML page with a figure of paper against ours for every case (atomically)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def band_text(r) -> str:
    """``"ours / paper 0.609, band 0.55-0.7"`` for a known limitation, else ``""``."""
    if r.band is None:
        return ""
    value = "not a number" if r.value is None else f"{r.value:.4g}"
    return f"{r.band.measure} {value}, band {r.band.low:g} to {r.band.high:g}"


def summary(results) -> str:
    """One line: how many cases have each verdict."""
    from stability.validation import STATUSES

    counts = {s: sum(r.status == s for r in results) for s in STATUSES}
    names = {"pass": "passed", "FAIL": "failed", "known limitation": "known limitations within their bands",
             "newly passing": "known limitations newly passing"}
    return ", ".join(f"{counts[s]} {names[s]}" for s in ("pass", "FAIL", "known limitation", "newly passing")) + (
        f" (of {len(results)} cases)")


def table(results) -> str:
    """The validation table as text."""
    rows = [("id", "source", "quantity", "paper", "ours", "tolerance", "result")]
    for r in results:
        rows.append((r.id, r.source, r.quantity, _fmt(r.paper), _fmt(r.ours), r.tolerance, r.status))
    widths = [min(max(len(row[i]) for row in rows), 48) for i in range(len(rows[0]))]
    lines = []
    for k, row in enumerate(rows):
        lines.append("  ".join(cell[:48].ljust(w) for cell, w in zip(row, widths)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    lines += ["", summary(results)]
    notes = []
    for r in results:
        note = f"- {r.id}: {r.note}"
        if r.known_limitation:
            note += f" [known limitation ({band_text(r)}): {r.known_limitation}]"
            if r.status == "FAIL":
                note += " OUTSIDE ITS BAND"
            elif r.status == "newly passing":
                note += " NOW PASSES: the label can be removed"
        note += "".join(f" [warning: {w}]" for w in r.warnings)
        notes.append(note)
    return "\n".join(lines + ["", "Notes"] + notes) + "\n"


def run(args) -> int:
    from models.errors import ModelFileError
    from stability.validation import VALIDATION_FORMAT, run_validation

    from ..cli import EXIT_FAILED, EXIT_OK
    from ..documents import json_ready

    # the output paths (--output, --html) were checked by reports.cli before this runs
    progress = None
    if not args.quiet and sys.stderr.isatty():
        progress = lambda cid: print(f"flapstab validate: {cid} ...", file=sys.stderr)  # noqa: E731
    try:
        results = run_validation(args.case, fast_only=args.fast, progress=progress)
    except KeyError as exc:
        raise ModelFileError(str(exc.args[0]), key="--case") from None
    for r in results:
        for w in r.warnings:
            print(f"flapstab: warning: {r.id}: {w}", file=sys.stderr)
    if args.json:
        out = json.dumps(json_ready({"format": VALIDATION_FORMAT, "summary": summary(results),
                                  "cases": [r.as_dict() for r in results]}), indent=2, allow_nan=False) + "\n"
    else:
        out = table(results)
    files = {}
    if args.html:
        from ..validation_html import validation_html

        files[args.html] = validation_html(results)
    if args.output:
        files[args.output] = out
    if files:  # written as one unit: a failure writes neither
        from ..io import write_all_atomic

        write_all_atomic(files)
    if not args.output:
        sys.stdout.write(out)
    # a failed case is a failed analysis, the status every command exits with then
    return EXIT_FAILED if any(r.failed for r in results) else EXIT_OK
