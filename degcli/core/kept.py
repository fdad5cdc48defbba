"""A small bounded store of computed values by key, shared by a batch's threads: the newest few are kept."""

from __future__ import annotations

import threading


class Kept:
    """The last ``size`` values put, by key (the oldest go first)."""

    def __init__(self, size: int):
        self.size, self.items, self.lock = size, {}, threading.Lock()

    def get(self, key):
        with self.lock:
            return self.items.get(key)

    def put(self, key, value):
        with self.lock:
            self.items.pop(key, None)
            while len(self.items) >= self.size:
                self.items.pop(next(iter(self.items)))
            self.items[key] = value
        return value

    def clear(self):
        with self.lock:
            self.items.clear()

    def __getstate__(self):  # (a copy in another process starts empty: what is kept is only a cache)
        return {"size": self.size}

    def __setstate__(self, state):
        self.__init__(state["size"])
