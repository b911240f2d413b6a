"""A compiled (numba) encoder of long ``diagnostic_msgs/KeyValue[]`` runs, for :mod:`.cdr`.

The ``virtual_kc/row`` status of every step carries the CSV row as about 140 KeyValues: in
Python, their CDR encoding costs about 0.5 us a KeyValue (a key looked up, a value encoded, its
length packed, four appends), 70 us a step in the recorder and twice that in the rig, which
encodes each step for its topics and its bag. Here the keys come as one block made once per set
of keys, the values as one ASCII buffer, and one compiled loop writes the
bytes: the same bytes as :func:`.cdr._key_values` (tests/test_cdr.py compares them). The values
come joined, each ended by a NUL (no lengths to gather in Python).

Without numba, :data:`AVAILABLE` is False and :mod:`.cdr` encodes in Python. Self-contained, so
numba's on-disk cache (keyed by this file's content) is never stale.
"""
from __future__ import annotations

try:  # pragma: no cover - exercised by whichever environment runs the tests
    import numpy as np
    from numba import njit
    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

if AVAILABLE:

    @njit(cache=True, nogil=True)
    def key_values_kernel(key_blob, key_offsets, text):
        """The KeyValue elements (from a multiple of 4; no padding after the last value) of
        keys ``key_blob[key_offsets[i]:key_offsets[i + 1]]`` (each key's CDR string and its
        padding) and values ``text`` (uint8: the values, each ended by a NUL, ASCII)."""
        n = key_offsets.shape[0] - 1
        total = key_blob.shape[0]
        m = 1
        last = 0
        for c in text:
            if c == 0:  # a value's end: its length m with the NUL, its padding
                total += 4 + m + ((4 - (m & 3)) & 3)
                last = m
                m = 1
            else:
                m += 1
        if n:
            total -= (4 - (last & 3)) & 3  # nothing is aligned after the last value
        out = np.zeros(total, np.uint8)  # the padding bytes stay zero
        p = 0
        v = 0
        for i in range(n):
            for j in range(key_offsets[i], key_offsets[i + 1]):
                out[p] = key_blob[j]
                p += 1
            e = v
            while text[e] != 0:
                e += 1
            m = e - v + 1
            out[p] = m & 255
            out[p + 1] = (m >> 8) & 255
            out[p + 2] = (m >> 16) & 255
            out[p + 3] = (m >> 24) & 255
            p += 4
            for j in range(v, e):
                out[p] = text[j]
                p += 1
            v = e + 1
            p += 1 + ((4 - (m & 3)) & 3)  # the NUL and the padding (zeros already)
        return out


__all__ = ["AVAILABLE", "key_values_kernel"]
