"""Check that the README marks ``COMMAND`` with ``<!-- ci: NAME ... -->`` (the indented line after the marker).

``.ci/run`` runs the README's set-up and test commands word for word; this check makes it fail the
moment the README's text and the commands CI runs differ.

Usage: ``python3 .ci/readme_command.py NAME COMMAND`` (exit 1 with both texts when they differ).
"""

import re
import sys
from pathlib import Path

name, command = sys.argv[1], sys.argv[2]
text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
match = re.search(r"<!-- ci: " + re.escape(name) + r"\b[^>]*-->\s*\n\n    (\S[^\n]*)\n", text)
if match is None:
    sys.exit(f"README.md has no '<!-- ci: {name} -->' marker followed by an indented command")
if match.group(1) != command:
    sys.exit(f"README.md's {name} command is {match.group(1)!r}; .ci/run runs {command!r}: make them the same")
