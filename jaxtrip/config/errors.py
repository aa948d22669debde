"""The errors of the config layer: :class:`ConfigError` (a ``ValueError`` whose ``str()`` is one
line naming the key and the offending value), :class:`UnknownKeyError` (with a suggestion) and
:class:`InputFileError` (a file named by a config key); :func:`format_value` writes a value in
a message as it would be written in TOML.
"""
from __future__ import annotations

import os
from typing import Any

import numpy as np

from .tomlwrite import _toml_value

__all__ = ["format_value", "ConfigError", "UnknownKeyError", "InputFileError"]


def format_value(value: Any, limit: int = 60) -> str:
    """A value as it would be written in TOML (strings quoted, ``true``/``nan``), shortened."""
    try:
        if isinstance(value, np.ndarray) or (hasattr(value, "shape") and getattr(value, "shape", ()) != ()):
            text = np.array2string(np.asarray(value), threshold=6, separator=", ")
            text = " ".join(text.split())
        else:
            if hasattr(value, "item") and not isinstance(value, (str, bytes)):
                value = value.item()
            text = _toml_value(value)
    except (TypeError, ValueError, OverflowError, RecursionError):
        # no TOML spelling (None, an object: TypeError), an array that is not one value or a
        # ragged list (ValueError), a number too large for a float, a list that holds itself:
        # a message must never fail to format, so the value is shown as its repr
        text = repr(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


class ConfigError(ValueError):
    """An invalid run configuration. ``str()`` is one line naming the key and the value.

    ``key`` is the dotted name (``None`` for file-level problems such as a TOML syntax error),
    ``value`` the offending value, ``message`` what is wrong with it.
    """

    def __init__(self, key: str | None, value: Any, message: str):
        super().__init__(key, value, message)
        self.key = key
        self.value = value
        self.message = message

    def __str__(self) -> str:
        if self.key is None:
            return self.message
        return f"'{self.key}' = {_shown(self.value)}: {self.message}"


def _shown(value: Any) -> str:
    """A value in a message: shortened to 60 characters, except strings and paths (file
    names, up to 400), which the message must name in full."""
    return format_value(value, 400 if isinstance(value, (str, os.PathLike)) else 60)


class UnknownKeyError(ConfigError):
    """A key that names no parameter or option; ``message`` holds the suggestion."""

    def __str__(self) -> str:
        return f"unknown key '{self.key}' = {_shown(self.value)}; {self.message}"


class InputFileError(ConfigError):
    """An input file named by a config key is missing, unreadable or malformed; ``str()`` is
    one line naming the key and the path (``value``)."""
