"""The project's exception family: every error a user can cause or meet is one of these.

``cli/errors.py`` maps each family to a one-line message and an exit code, so a new command gets the mapping for
free. Code that catches errors catches these (or the precise OS error it expects), never ``Exception``.
"""

from __future__ import annotations


class RobotaskError(Exception):
    """The base of every error robotask reports to a person."""


class InvalidInput(RobotaskError, ValueError):
    """A value the user gave is out of range, malformed or contradictory (exit code 2)."""


class InvalidText(InvalidInput):
    """Text that cannot be read as text: invalid UTF-8 (a lone surrogate after decoding) or control bytes."""

    error_kind = "invalid_text"  # ErrorKind.INVALID_TEXT (errors.py sits below kinds.py)


class DataError(RobotaskError, ValueError):
    """A file robotask reads or writes is missing, corrupt, unreadable or unwritable (exit code 1)."""


class ArtifactError(DataError):
    """A model artifact that is missing, corrupt, tampered with or made for another world or schema."""


class DoorReaderError(ArtifactError):
    """A door reader's artifact that is wrong (retrained by ``robotask train doors``, not ``train values``)."""


class ProfileError(DataError, InvalidInput):
    """An unreadable, corrupt, unwritable or future-version profile, or a profile folder that cannot be used
    (reported with its path, left untouched). A profile is the user's own file, so this is bad input (exit 2)."""


class ProfileBusy(ProfileError):
    """Another robotask process holds the lock of a profile for longer than the timeout (exit code 1)."""


class NoAnswer(RobotaskError):
    """A question needed an answer and none was available (no --answer left, stdin closed)."""


class Interrupted(RobotaskError):
    """The user interrupted a long run (Ctrl-C); what was kept is in the message (exit code 130)."""


MAX_TEXT_CHARS = 1000
"""The longest instruction or answer robotask reads (a request is a sentence; a megabyte line is refused at once
instead of being read word by word)."""


def check_text(text: str, what: str = "the text") -> str:
    """Refuse text that is not valid Unicode text: lone surrogates (what invalid UTF-8 bytes in an argument or on
    stdin decode to under Python's ``surrogateescape``), NUL bytes, and text longer than :data:`MAX_TEXT_CHARS`.

    >>> check_text("pick up the ball")
    'pick up the ball'
    """
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise InvalidText(f"{what} is not valid UTF-8 text") from None
    if len(text) > MAX_TEXT_CHARS:
        raise InvalidText(f"{what} is {len(text):,} characters long; the limit is {MAX_TEXT_CHARS:,}")
    if "\x00" in text:
        raise InvalidText(f"{what} contains a NUL byte")
    return text
