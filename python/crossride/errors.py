"""The exceptions crossride raises.

Every one carries the library's message (``str(e)``, also ``e.message``), the
file it is about (``e.path``) and the place in that file (``e.position``:
``"line 12"``, ``"byte 4096"``, ``"line 3, column 7"``,
``"feature 2 (id C3), property tracks"``) where the library's error names
them, else ``None``.

- :class:`CaptureError`: a capture that cannot be read (no such file, not a
  capture, a malformed CSV row, an MCAP file whose structure is unreadable).
  A capture that is *damaged* but readable is not an error: what could be
  read is returned and the damage ledger (``Capture.damage``) says what was
  lost.
- :class:`CatalogError`: a catalogue that cannot be read or breaks a rule.
- :class:`InputError` (also a :class:`ValueError`): a bad argument, or input
  that cannot support the computation (too few usable passes to calibrate,
  a record shorter than the weighting's band, an unreadable calibration
  file).
- :class:`CrossrideError`: the base class; raised itself for a failure that
  is not the input's (the CLI's exit code 1).

These classes are pure Python so that they have a constructor, pickle and
carry attributes under CPython's stable ABI; the native module raises them.
"""

from typing import Optional

__all__ = ["CrossrideError", "CaptureError", "CatalogError", "InputError", "CrossrideWarning"]


class CrossrideError(Exception):
    """Base of every crossride exception: the message, the file and the place."""

    message: str
    path: Optional[str]
    position: Optional[str]

    def __init__(
        self, message: str, path: Optional[str] = None, position: Optional[str] = None
    ) -> None:
        super().__init__(message, path, position)
        self.message = message
        self.path = path
        self.position = position

    def __str__(self) -> str:
        return self.message


class CaptureError(CrossrideError):
    """A capture that cannot be read: ``path`` is the file, ``position`` the
    line or byte where the reader stopped (``None`` when the file as a whole
    is refused, e.g. it does not exist or is not a capture)."""


class CatalogError(CrossrideError):
    """A catalogue that cannot be used: ``path`` is the file, ``position`` the
    JSON line and column or the feature and property at fault."""


class InputError(CrossrideError, ValueError):
    """A bad argument, or input the computation cannot use."""


class CrossrideWarning(UserWarning):
    """Something the result does not show by itself: a capture whose passes
    could not be searched, a damaged capture (its passes are flagged
    ``damaged_input``), a survey that is not complete. The CLI prints these
    on stderr and exits 3; the Python functions return the result and warn."""
