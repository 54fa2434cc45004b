"""The monotonic clock inside compiled code: what ``time.perf_counter`` reads, readable from a numba function.

:func:`monotonic` calls the C library's ``clock_gettime`` on the clock of ``time.perf_counter``
(``CLOCK_MONOTONIC`` on Linux and macOS). It is an intrinsic, so functions that read it keep numba's on-disk
cache (a ``ctypes`` function pointer would not).
"""

from __future__ import annotations

import time

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .models.scratch import jit

#: The clock ``time.perf_counter`` reads, by this platform's id.
_CLOCK_ID = time.CLOCK_MONOTONIC
_NANOSECONDS = 1_000_000_000


@intrinsic
def _monotonic_ns(typingctx):  # type: ignore[no-untyped-def]
    """``clock_gettime(CLOCK_MONOTONIC)`` in nanoseconds (int64)."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i32, i64 = ir.IntType(32), ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])  # tv_sec, tv_nsec
        clock_gettime = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]), "clock_gettime")
        now = cgutils.alloca_once(builder, timespec)
        builder.call(clock_gettime, [ir.Constant(i32, _CLOCK_ID), now])
        seconds = builder.load(cgutils.gep_inbounds(builder, now, 0, 0))
        nanoseconds = builder.load(cgutils.gep_inbounds(builder, now, 0, 1))
        return builder.add(builder.mul(seconds, ir.Constant(i64, _NANOSECONDS)), nanoseconds)

    return types.int64(), codegen


@jit
def monotonic():
    """The monotonic clock [s], as ``time.perf_counter`` reads it."""
    return _monotonic_ns() * 1e-9
