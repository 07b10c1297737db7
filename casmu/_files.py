"""Output folders (internal): create, and prove writable before any work is done."""

import os
from pathlib import Path

__all__ = ["writable_dir"]


def writable_dir(path, name):
    """Create ``path`` if needed and check that a file can be written there; returns a Path.

    Raises
    ------
    ValueError
        Naming ``name`` (the argument or option) and the reason.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{name} {str(p)!r} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".casmu-write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"{name} {str(p)!r}: cannot write to this directory ({exc.strerror or exc})") from None
    return p
