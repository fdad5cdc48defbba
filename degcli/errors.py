"""The error a user's input raises: one line naming the file, the key and what is wrong."""

from __future__ import annotations


class ConfigError(Exception):
    """A configuration that cannot be used; ``str()`` is the one-line message for the user.

    detail: the message without the name of the file it is about.
    """

    def __init__(self, message: str, detail: str | None = None):
        super().__init__(message)
        self.detail = message if detail is None else detail
