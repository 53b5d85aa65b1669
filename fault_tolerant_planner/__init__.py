"""Joint-lock tolerant resolved-rate planning with velocity-jump compensation."""

__version__ = '0.1.0'
