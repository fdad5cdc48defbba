"""The error a user's input raises: one line naming the file, the key and what is wrong."""

from __future__ import annotations


class ConfigError(Exception):
    """A configuration that cannot be used; ``str()`` is the one-line message for the user.

    detail: the message without the name of the file it is about.
    """

    def __init__(self, message: str, detail: str | None = None):
        super().__init__(message)
        self.detail = message if detail is None else detail


class Interrupted(BaseException):
    """The process was told to stop (SIGINT or SIGTERM, as the command line maps them): like
    KeyboardInterrupt, not an error of the program. ``signal_name`` says which; ``exit_code`` is 128 + its
    number (130, 143)."""

    def __init__(self, signal_name: str = "SIGINT", exit_code: int = 130):
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.exit_code = exit_code


def keyword(name: str) -> str:
    """A parameter as the library words it: its keyword name (``start2``, an axis's own: "start of axis 2")."""
    base = name.rstrip("0123456789")
    return name if base == name else f"{base} of axis {name[len(base):]}"


#: the mark around a parameter's name in a message, until a naming words it (a control character no message holds)
_MARK = "\x1f"


def _marked(name: str) -> str:
    return f"{_MARK}{name}{_MARK}"


def _render(marked: str, name) -> str:
    parts = marked.split(_MARK)
    return "".join(name(part) if k % 2 else part for k, part in enumerate(parts))


class Words(str):
    """A message that names parameters of a call. As a str it words them as the library's keyword names;
    ``worded(name)`` words them as a caller's own (the command line: its options). Built from a function of
    the naming: ``Words(lambda p: f"{p('steps')}: need at least 2 points, got {n}")``. The function is called
    once, when the message is made (with the parameters' names marked): a value that changes afterwards does
    not change the message, and every wording of it survives pickling."""

    def __new__(cls, words):
        marked = words(_marked)
        self = super().__new__(cls, _render(marked, keyword))
        self._marked = marked
        return self

    def worded(self, name=keyword) -> str:
        return _render(self._marked, name)

    def __reduce__(self):  # across processes (dask): both wordings
        return (_words_from_marked, (self._marked,))


def _words_from_marked(marked: str) -> Words:
    return Words(lambda p: _render(marked, p))


class ParameterError(ConfigError):
    """A bad argument of a library call, its message :class:`Words` naming the parameters it is about (the
    command line words them as its options, ``worded``)."""

    def __init__(self, words):
        message = words if isinstance(words, Words) else Words(words)
        super().__init__(message)
        self.words = message

    def worded(self, name=keyword) -> str:
        return self.words.worded(name)

    def renamed(self, rename) -> "ParameterError":
        """The same message about other parameters: ``rename(p, name)`` words each parameter it names, ``p``
        the caller's naming (a function that takes a value in for another, as ``dead_load``'s ``load``)."""
        return ParameterError(lambda p, w=self.words: w.worded(lambda name: rename(p, name)))

    def __reduce__(self):  # a subclass's attributes too (``path``, ...)
        return (_rebuilt, (type(self), self.words, self.__dict__))


def _rebuilt(cls, words, state):
    error = ParameterError.__new__(cls)
    ParameterError.__init__(error, words)
    error.__dict__.update(state)
    return error


class OutputExists(ParameterError):
    """An output that would replace an existing file (``path``): refused unless the call says ``force``."""

    def __init__(self, words, path=None):
        super().__init__(words)
        self.path = path


def worded(message, name=keyword) -> str:
    """A message (a str, :class:`Words` or an exception) with its parameters worded by ``name``."""
    if hasattr(message, "worded"):
        return message.worded(name)
    return str(message)
