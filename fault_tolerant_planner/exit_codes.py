"""Exit codes of the package's executables and commands: their one home."""

import os

EXIT_OK = 0
"""Done, or stopped by SIGINT/SIGTERM."""

EXIT_CONFIG = 2
"""Refused to start: a bad argument, parameter or file (one line on stderr names it)."""

EXIT_RECORDING_FAILED = os.EX_IOERR
"""74: the recorder stopped recording after a write failure (full disk, I/O error)."""
