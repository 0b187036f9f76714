"""The docs stand alone (every relative link resolves, anchors included) and the generator of their
numbers (docs/generate.py) finds, rewrites and checks its regions correctly."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
MARKDOWN = sorted(DOCS.glob("*.md")) + [ROOT / "README.md"]

_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")


def _load_generator():
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


gen = _load_generator()


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"(?m)^#+\s+(.*)$", text)}


def _links(path: Path):
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    for m in _LINK.finditer(text):
        target = m.group(1) or m.group(2)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        yield target


def test_slug():
    assert _slug("## Modes (`stability.modes`)".lstrip("# ")) == "modes-stabilitymodes"
    assert _slug("`flapstab sweep`: how it changes") == "flapstab-sweep-how-it-changes"


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: p.name)
def test_every_relative_link_resolves(path):
    bad = []
    for target in _links(path):
        file, _, anchor = target.partition("#")
        dest = path if not file else (path.parent / file).resolve()
        if not dest.exists():
            bad.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(target)
    assert not bad, f"{path.name}: links that resolve to nothing: {bad}"


def test_the_link_check_can_fail(tmp_path):
    (tmp_path / "a.md").write_text("# Top\n[ok](b.md) [anchor](b.md#there) [missing](c.md) [bad anchor](b.md#nowhere)\n"
                                   "`[code](d.md)` [web](https://example.org/x.md)\n", encoding="utf-8")
    (tmp_path / "b.md").write_text("# B\n## There\n", encoding="utf-8")
    links = list(_links(tmp_path / "a.md"))
    assert links == ["b.md", "b.md#there", "c.md", "b.md#nowhere"]
    assert "there" in _anchors(tmp_path / "b.md") and "nowhere" not in _anchors(tmp_path / "b.md")


def test_docs_name_no_design_files_outside_the_repository():
    for path in MARKDOWN:
        text = path.read_text(encoding="utf-8")
        assert "the design's" not in text and "of the design" not in text, path.name


# -- the generator ----------------------------------------------------------------------------------

DOC = """# Title
text before
<!-- generated: one -->
old one
<!-- end generated: one -->
middle 3.14 stays
<!--generated:two-->
<!-- end generated: two -->
after
"""


def test_regions_are_found_with_their_content():
    found = gen.regions(DOC)
    assert [n for n, *_ in found] == ["one", "two"]
    name, start, end = found[0]
    assert DOC[start:end] == "old one\n"
    assert DOC[found[1][1]:found[1][2]] == ""


def test_rewrite_replaces_only_the_regions():
    new, names = gen.rewrite(DOC, {"one": lambda: "| a |\n|---|\n| 1 |", "two": lambda: "two lines\nhere\n"})
    assert names == ["one", "two"]
    assert "old one" not in new and "| 1 |\n<!-- end generated: one -->" in new
    assert "middle 3.14 stays" in new and new.startswith("# Title\ntext before\n") and new.endswith("after\n")
    assert "<!--generated:two-->\ntwo lines\nhere\n<!-- end generated: two -->" in new
    again, _ = gen.rewrite(new, {"one": lambda: "| a |\n|---|\n| 1 |", "two": lambda: "two lines\nhere\n"})
    assert again == new  # idempotent


def test_rewrite_only_some_regions():
    new, _ = gen.rewrite(DOC, {"one": lambda: "NEW", "two": lambda: 1 / 0}, only={"one"})
    assert "NEW\n" in new and new.count("<!--generated:two-->\n<!-- end generated: two -->") == 1


@pytest.mark.parametrize("text, message", [
    ("<!-- generated: a -->\nx\n", "not closed"),
    ("<!-- end generated: a -->\n", "without its opening"),
    ("<!-- generated: a -->\n<!-- generated: b -->\n<!-- end generated: b -->\n<!-- end generated: a -->\n", "inside"),
    ("<!-- generated: a -->\n<!-- end generated: b -->\n", "without its opening"),
    ("<!-- generated: a -->\n<!-- end generated: a -->\n<!-- generated: a -->\n<!-- end generated: a -->\n",
     "more than once"),
    ("<!-- generated: a --> x <!-- end generated: a -->\n", "line of its own"),
])
def test_bad_markers_are_errors(text, message):
    with pytest.raises(gen.MarkerError, match=message):
        gen.rewrite(text, {"a": lambda: "", "b": lambda: ""})


def test_a_region_without_a_section_is_an_error():
    with pytest.raises(gen.MarkerError, match="no section"):
        gen.rewrite(DOC, {"one": lambda: ""})


def test_sections_are_collected_from_every_script(tmp_path):
    (tmp_path / "a.py").write_text("SECTIONS = {'x': lambda: 'X'}\nFILES = {'f.html': lambda: 'F'}\n", encoding="utf-8")
    (tmp_path / "b.py").write_text("SECTIONS = {'y': lambda: 'Y'}\nSLOW_SECTIONS = {'z': lambda: 'Z'}\n", encoding="utf-8")
    (tmp_path / "_helper.py").write_text("raise RuntimeError('not a script')\n", encoding="utf-8")
    sections, files, slow = gen.collect(tmp_path)
    assert set(sections) == {"x", "y", "z"} and set(files) == {"f.html"} and slow == {"z"}
    (tmp_path / "c.py").write_text("SECTIONS = {'x': lambda: 'again'}\n", encoding="utf-8")
    with pytest.raises(gen.MarkerError, match="twice"):
        gen.collect(tmp_path)


def test_every_region_in_the_docs_has_a_section():
    sections, files, _ = gen.collect()
    for path in gen.markdown_files():
        for name, *_ in gen.regions(path.read_text(encoding="utf-8"), file=path.name):
            assert name in sections, (path.name, name)


def test_check_of_a_cheap_section_passes_on_the_committed_docs():
    """``--check`` of the sections that cost nothing: the committed docs are what they generate."""
    r = subprocess.run([sys.executable, str(DOCS / "generate.py"), "--check", "--quiet", "--only", "cli-commands",
                        "--only", "exit-statuses", "--only", "json-documents", "--only", "mode-criteria",
                        "--only", "planform-r2"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_write_atomic_leaves_no_temporary_file(tmp_path):
    p = tmp_path / "x.md"
    gen.write_atomic(p, "text\n")
    assert p.read_text() == "text\n" and [q.name for q in tmp_path.iterdir()] == ["x.md"]


def test_every_section_has_a_region_in_the_docs():
    sections, _, _ = gen.collect()
    used = {n for path in gen.markdown_files() for n, *_ in gen.regions(path.read_text(encoding="utf-8"))}
    assert set(sections) <= used, sorted(set(sections) - used)


def test_only_an_unknown_name_is_an_error_naming_the_known_sections():
    r = subprocess.run([sys.executable, str(DOCS / "generate.py"), "--check", "--quiet", "--only", "no-such-section"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and "no-such-section" in r.stderr and "cli-commands" in r.stderr


def _section(module: str, name: str):
    spec = importlib.util.spec_from_file_location(f"_docs_{module}", DOCS / "scripts" / f"{module}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.SECTIONS[name]


def test_the_command_list_names_each_command_s_own_options():
    text = _section("formats", "cli-commands")()
    block = {m.group(1): m.group(2) for m in re.finditer(r"(?ms)^- \*\*`flapstab (\w+)`\*\*(.*?)(?=^- \*\*|\Z)", text)}
    assert {"analyze", "trim", "models", "sweep", "validate", "cases", "ingest"} <= set(block)
    for opt in ("--backend", "--json", "--output", "--resolution-study"):
        assert opt in block["analyze"], opt
    assert "--max-points" in block["sweep"] and "--set" in block["sweep"]
    assert "--html" in block["validate"] and "--case" in block["validate"]


def test_the_exit_statuses_are_those_of_the_command_line():
    from reports import cli

    text = _section("formats", "exit-statuses")()
    for k, v in vars(cli).items():
        if k.startswith("EXIT_"):
            assert f"| {v} |" in text, k
