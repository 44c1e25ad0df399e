"""The one error type a user sees: a one-line message naming the file, the key and what was expected."""


class ScenarioError(Exception):
    """A user's mistake in a scenario, an override or an option; its message is one line."""
