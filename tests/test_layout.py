"""The test tree cannot shadow the packages it tests.

pytest's default import mode (``prepend``) puts ``tests/`` first on ``sys.path`` because of
``tests/conftest.py``; an editable install's import hook is asked only after the normal path search.
A folder ``tests/models`` would then be imported as a namespace package called ``models`` and every
``from models import ...`` of a bare ``pytest`` in a fresh virtual environment would fail.
"""

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOP_LEVEL = sorted({p.split(".")[0] for p in
                    tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]})


def test_no_test_folder_is_named_like_a_package():
    clashes = [name for name in TOP_LEVEL for folder in ROOT.joinpath("tests").rglob(name) if folder.is_dir()]
    assert clashes == []


def test_packages_import_from_the_project_with_tests_first_on_the_path(tmp_path):
    # the interpreter starts in an empty folder, so only tests/ and site-packages (the install) are
    # on the path, as for the `pytest` script of a virtual environment
    installed = subprocess.run([sys.executable, "-c", "import importlib.util, sys; "
                                "sys.exit(any(importlib.util.find_spec(n) is None for n in sys.argv[1:]))", *TOP_LEVEL],
                               cwd=tmp_path, capture_output=True)
    if installed.returncode != 0:  # the case is that of an installed project; without one it cannot arise
        pytest.skip("the project is not installed in this interpreter (pip install -e .)")
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import importlib; "
            "[print(importlib.import_module(n).__file__) for n in sys.argv[2:]]")
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT / "tests"), *TOP_LEVEL], cwd=tmp_path,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    files = proc.stdout.split()
    assert len(files) == len(TOP_LEVEL) and all(f != "None" for f in files), files
