"""Exit codes of the package's executables and commands: their one home."""

import os

EXIT_OK = 0
"""Done, or stopped by SIGINT/SIGTERM."""

EXIT_CONFIG = 2
"""Refused to start: a bad argument, parameter or file (one line on stderr names it)."""

EXIT_RECORDING_FAILED = os.EX_IOERR
"""74: the recorder stopped recording after a write failure (full disk, I/O error)."""

EXIT_INFEASIBLE = 3
"""precompute: no c(t) passes the checks, or the scenario's c = 0 path already fails them."""

EXIT_NO_GAIN = 4
"""precompute: the c(t) passes the checks but does not beat c = 0 (nothing written)."""

EXIT_NOT_CONVERGED = 5
"""precompute: the direct method did not converge (nothing written)."""

EXIT_NODE_FAILED = 6
"""demo: a node of the run exited with an error; the summary is written, stderr names the node
and its log."""
