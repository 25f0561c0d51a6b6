"""What the text-format parsers (shape file, contact dump) share: an error that names the
file and the line, number fields checked with such errors, and reading the file."""

from __future__ import annotations

import math

__all__ = ["TextFormatError", "TextSource", "read_text"]


class TextFormatError(ValueError):
    """A malformed text file; the message starts with ``file:line:``.

    Attributes: ``path`` (None for text without a file), ``line`` (1-based or None),
    ``reason`` (the message without the location), ``value`` (the offending token or None).
    """

    #: the file's name in the message when the text has no path
    unnamed = "<text>"

    def __init__(self, path, line, message, value=None):
        self.path = None if path is None else str(path)
        self.line = line
        self.value = value
        self.reason = message
        where = self.path or self.unnamed
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {message}")


class TextSource:
    """The text being parsed: its path and the error class its errors are raised as."""

    def __init__(self, path, error=TextFormatError):
        self.path = path
        self.error_class = error

    def err(self, line, message, value=None) -> TextFormatError:
        """The error (to raise) at ``line``."""
        return self.error_class(self.path, line, message, value)

    def number(self, line, tok, what) -> float:
        """``tok`` as a finite float, else the error ``what: not a (finite) number``."""
        try:
            v = float(tok)
        except ValueError:
            raise self.err(line, f"{what}: not a number: {tok!r}", tok) from None
        if not math.isfinite(v):
            raise self.err(line, f"{what}: not a finite number: {tok!r}", tok)
        return v

    def integer(self, line, tok, what) -> int:
        """``tok`` as an int, else the error ``what: not an integer``."""
        try:
            return int(tok)
        except ValueError:
            raise self.err(line, f"{what}: not an integer: {tok!r}", tok) from None


def read_text(path, error=TextFormatError) -> str:
    """The UTF-8 text of ``path``; an unreadable or binary file raises ``error``."""
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except OSError as exc:
        raise error(path, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise error(path, None, f"not a text file ({exc.reason})") from None
