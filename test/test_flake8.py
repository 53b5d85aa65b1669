# The ament lint tests of `ros2 pkg create --build-type ament_python` (Jazzy), run by `make test`.
# The template's third one, test_copyright.py (ament_copyright), is left out: ament_copyright is
# not on PyPI, and the package's sources carry no copyright header for it to check.
"""flake8 with ament's configuration (ament_flake8) over the whole package."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
# Folders of the work tree that are not the package's sources (ament_flake8 already skips the
# ones whose name starts with '.' or '_', such as .venv).
NOT_SOURCES = ['.venv', 'build', 'install', 'log', 'runs', 'out']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    monkeypatch.chdir(PACKAGE_ROOT)  # the template runs with the package root as cwd
    rc, errors = main_with_errors(argv=['--exclude', *NOT_SOURCES])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
