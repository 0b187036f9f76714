"""Print the README command marked ``<!-- ci: NAME ... -->`` (the indented line after the marker).

CI runs the README's set-up and test commands word for word from here, so a README command that
fails on a fresh machine fails CI.
"""

import re
import sys
from pathlib import Path

name = sys.argv[1]
text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
match = re.search(r"<!-- ci: " + re.escape(name) + r"\b[^>]*-->\s*\n\n    (\S[^\n]*)\n", text)
if match is None:
    sys.exit(f"README.md has no '<!-- ci: {name} -->' marker followed by an indented command")
print(match.group(1))
