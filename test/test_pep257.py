# The ament lint tests of `ros2 pkg create --build-type ament_python` (Jazzy), run by `make test`;
# test_flake8.py says why there is no test_copyright.py.
"""Docstring conventions (ament_pep257, its 'ament' convention) over the whole package."""

from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
# Folders of the work tree that are not the package's sources (ament_pep257 already skips the
# ones whose name starts with '.' or '_', such as .venv).
NOT_SOURCES = ['.venv', 'build', 'install', 'log', 'runs', 'out']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(PACKAGE_ROOT)  # the template runs with the package root as cwd
    rc = main(argv=['.', 'test', '--exclude', *NOT_SOURCES])
    assert rc == 0, 'Found code style errors / warnings'
