"""Run ``python -m fault_tolerant_planner``: the ``ftplanner`` command line."""

import sys

from fault_tolerant_planner.tools.cli import main

sys.exit(main())
