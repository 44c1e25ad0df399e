"""The one error type a user sees: a one-line message naming the file, the key and what was expected."""
import contextlib


class ScenarioError(Exception):
    """A user's mistake in a scenario, an override or an option; its message is one line."""


def shown(name: str) -> str:
    """A name the user wrote (a key, a table, a file path) as a message shows it: as written, or
    quoted with escapes when it is empty or has a character that does not print (a newline in a
    quoted TOML key would break the message's one line)."""
    return name if name and name.isprintable() else repr(name)


@contextlib.contextmanager
def loading(source: str, key: str):
    """Turn a file that exists but does not load (bad URDF, bad mesh) into a one-line error naming
    the scenario and its key. Scene and FulcrumHolder raise ValueError; Pinocchio's URDF parser
    raises ValueError or RuntimeError."""
    try:
        yield
    except (ValueError, RuntimeError) as exc:
        first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ScenarioError(f"{source}: {key}: {first_line}") from None
