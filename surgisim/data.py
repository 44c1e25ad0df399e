"""Where the bundled data (robots/, phantoms/, scenarios/) lies, and how a scenario's file paths resolve.

In a checkout (an editable install included) the data are the repository's top-level folders; a
wheel ships copies of them as the package folder surgisim/data (a path rewrite in pyproject.toml).
A relative path in a scenario file is looked up in the scenario's own folder, then in the bundled
data; a relative path given with --set, in the current directory, then in the bundled data.
"""
import functools
from importlib.resources import files
from pathlib import Path


@functools.cache
def root() -> Path:
    """The folder holding robots/, phantoms/ and scenarios/: surgisim/data in an installed wheel,
    the repository root in a checkout."""
    package = Path(str(files("surgisim")))
    bundled = package / "data"
    return bundled if (bundled / "scenarios").is_dir() else package.parent


def candidates(relative: str, base: Path | None = None) -> list[Path]:
    """Where a path value is looked for, in order: itself if absolute; else base (when given),
    then the bundled data."""
    try:
        p = Path(relative).expanduser()
    except RuntimeError:     # "~user/..." of no such user: the path as written
        p = Path(relative)
    if p.is_absolute():
        return [p]
    return ([base / p] if base is not None else []) + [root() / p]


def find_file(relative: str, base: Path | None = None) -> Path | None:
    """The first existing file among candidates(relative, base), absolute; None if there is none."""
    return next((p.absolute() for p in candidates(relative, base) if p.is_file()), None)
