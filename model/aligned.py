"""Arrays at a fixed address alignment, for OpenCV calls whose results must not depend on where
the heap put their buffers.

Some of OpenCV's SIMD loops (its precise distance transform, its float Gaussian blur) handle a
row's unaligned head apart from its aligned body, so the last bits of a result depend on the
input's and output's addresses: the same polygon's feather differed between two analyzers built
in one process, and with it the folded projections and the states (by up to 1e-4 on the demo's
and the photographed face's CSVs, run to run). With every buffer at ALIGNMENT, the same shapes
give the same bits in every run.
"""
from __future__ import annotations

import numpy as np

ALIGNMENT = 64   # bytes: a cache line, and more than any SIMD register


def aligned_empty(shape: tuple[int, ...], dtype) -> np.ndarray:
    """An uninitialised C-contiguous array whose data starts at a multiple of ALIGNMENT."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(nbytes + ALIGNMENT, np.uint8)
    start = -raw.ctypes.data % ALIGNMENT
    return raw[start:start + nbytes].view(dtype).reshape(shape)

