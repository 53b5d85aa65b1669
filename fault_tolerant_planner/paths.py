"""Where the package's data files are: the source tree's ``config/`` or the installed share."""

from pathlib import Path

PACKAGE = 'fault_tolerant_planner'


def config_dir() -> Path:
    """Return ``config/``: beside the sources if present, else ``share/<pkg>/config``."""
    source_tree = Path(__file__).resolve().parent.parent / 'config'
    if source_tree.is_dir():
        return source_tree
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(PACKAGE)) / 'config'


def config_file(name: str) -> Path:
    """Return a file of the ``config`` folder, or a path given by the user unchanged."""
    path = Path(name)
    if path.exists() or path.is_absolute() or len(path.parts) > 1:
        return path
    return config_dir() / name
