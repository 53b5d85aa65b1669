"""Command-line programs over the core."""
