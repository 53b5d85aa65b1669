"""
How a c(t) is made (:class:`Method`) and what the direct fit minimises (:class:`Objective`).

Both are :class:`enum.StrEnum`: a member equals the word written in c(t) files (``method:``,
``fit.objective``) and given on the command line (``--method``, ``--objective``), so files and
flags keep their format. This module imports nothing heavy, so that the CLI's parser can use it.
"""

from enum import StrEnum


class Method(StrEnum):
    """How a c(t) is made (the ``method`` field of a c(t) file and of a goal plan)."""

    PAPER = 'paper'
    """Sample optimal constants and fit the polynomial of eq. (31) (Section 3.3)."""
    DIRECT = 'direct'
    """Optimise c(t) itself for the jumps of eq. (30) (:mod:`direct_fit`, :mod:`fast_fit`)."""
    NONE = 'none'
    """c = 0: no c(t) was found that beats it (goal plans only; never in a file)."""


FILE_METHODS = (Method.PAPER, Method.DIRECT)
"""The methods a c(t) file can hold (and ``precompute --method`` can make)."""


class Objective(StrEnum):
    """What the direct fit minimises over the lock steps (eq. 27/30)."""

    MEAN = 'mean'
    """The mean (weighted) jump."""
    MAX = 'max'
    """The worst (weighted) jump, through a smooth maximum."""
