"""docs/interfaces.md, docs/conventions.md and docs/model-format.md: the command list (from the
command line's parser), the JSON documents (from reports/schemas), the mode criteria (from
stability.modes) and the planforms' r2 (from models.planform). Under a second."""

from __future__ import annotations

import json
from importlib import resources


def _subcommands():
    from reports.cli import _parser

    p = _parser()
    action = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    helps = {c.dest: c.help for c in action._choices_actions}
    return [(name, helps.get(name, ""), sub) for name, sub in action.choices.items()]


def commands() -> str:
    """The commands with their usage lines, as ``flapstab COMMAND --help`` prints them."""
    rows = []
    for name, help_, sub in sorted(_subcommands()):
        usage = " ".join(sub.format_usage().split())
        usage = usage.removeprefix("usage: ")
        rows.append(f"- **`flapstab {name}`**: {help_}.\n\n  ```\n  {usage}\n  ```")
    return "\n".join(rows) + "\n"


def _schemas():
    root = resources.files("reports") / "schemas"
    for p in sorted(root.iterdir(), key=lambda p: p.name):
        if p.name.endswith(".schema.json"):
            yield p.name, json.loads(p.read_text(encoding="utf-8"))


def _type(s: dict) -> str:
    if "const" in s:
        return f"`{json.dumps(s['const'])}`"
    if "enum" in s:
        return " \\| ".join(f"`{json.dumps(e)}`" for e in s["enum"])
    t = s.get("type", "any")
    t = t if isinstance(t, list) else [t]
    return " or ".join(t)


def documents() -> str:
    """One table per JSON document: its top-level fields, their types and whether they are required."""
    out = []
    for name, s in _schemas():
        req = set(s.get("required", []))
        out.append(f"### {s['title']}\n\nSchema: [`reports/schemas/{name}`](../reports/schemas/{name}).\n")
        out.append("| field | type | required |\n|---|---|---|")
        for k, v in s.get("properties", {}).items():
            out.append(f"| `{k}` | {_type(v)} | {'yes' if k in req else 'no'} |")
        out.append("")
    return "\n".join(out)


def mode_criteria() -> str:
    """The tolerances that name the modes and flag a fast one (stability.modes)."""
    from stability import modes

    return (f"- A root with `|lambda+| <= {modes.NEUTRAL_TOLERANCE:g}` per wingbeat (a complex pair: `|Re| <= "
            f"{modes.NEUTRAL_TOLERANCE:g}`) is `neutral`.\n"
            f"- A root whose `|Im| <= {modes.REAL_TOLERANCE:g} |lambda|` counts as real.\n"
            f"- A mode with `|lambda+| / (2 pi) > {modes.SLOW_MODE_RATIO:g}` is flagged as not slow against the "
            "wingbeat (`slow_against_wingbeat: false`, a warning in the reports).\n")


def planforms() -> str:
    """r2/R of the named planforms (models.planform)."""
    from models.planform import Planform

    return ", ".join(f"`\"{k}\"`: r2/R = {Planform(k).r2:.3f}" for k in ("ellipse", "rectangle")) + "\n"


SECTIONS = {"cli-commands": commands, "json-documents": documents, "mode-criteria": mode_criteria,
            "planform-r2": planforms}
