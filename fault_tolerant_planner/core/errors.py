"""
The package's exception hierarchy, rooted in :class:`PlannerError`.

Each layer derives its errors from it: :class:`ConfigError` here,
``recording.bag_writer.RecordingError``, ``tools.log_reader.LogReadError``, ...
"""


class PlannerError(Exception):
    """Base class of every error the package raises."""


class ConfigError(PlannerError, ValueError):
    """A configuration value (arm model, scenario, c(t) file) is missing or invalid."""

    def __init__(self, field: str, problem: str, *, source: str | None = None) -> None:
        self.field = field
        self.problem = problem
        self.source = source
        where = f'{source}: ' if source else ''
        super().__init__(f'{where}{field}: {problem}')


class InfeasibleScenarioError(ConfigError):
    """A scenario no c(t) can fix: target out of reach, or its c = 0 path over a limit."""
