"""Reusable image buffers, handed out only while nobody else holds them.

Decoding a 640 x 480 frame into a fresh array costs more than the decode itself on the
development machines (each new array's pages are faulted in again: bench/wire.py measures it),
so decoders write into buffers kept here. A buffer is lent again only once its reference count
says that no frame, view or queue refers to it any more (a numpy view keeps its base alive), so
a consumer that keeps a frame for as long as it likes never sees it overwritten.
"""

from __future__ import annotations

import sys
import threading

import numpy as np



def _refs(buffers: list, i: int) -> int:
    return sys.getrefcount(buffers[i])


# What _refs() says of a buffer only the pool's list holds (measured: it depends on the interpreter).
_FREE_REFS = _refs([np.empty(0)], 0)


class BufferPool:
    """Arrays of one shape and dtype, at most ``limit`` of them kept for reuse."""

    def __init__(self, shape: tuple[int, ...], dtype: np.dtype | type, *, limit: int = 16) -> None:
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self._limit = limit
        self._buffers: list[np.ndarray] = []
        self._lock = threading.Lock()
        self.allocated = 0

    def take(self) -> np.ndarray:
        """A buffer nobody else refers to (its contents are stale); a new one when all are in use."""
        with self._lock:
            for i in range(len(self._buffers)):
                if _refs(self._buffers, i) <= _FREE_REFS:
                    return self._buffers[i]
            buf = np.empty(self.shape, self.dtype)
            self.allocated += 1
            if len(self._buffers) < self._limit:
                self._buffers.append(buf)
            return buf
