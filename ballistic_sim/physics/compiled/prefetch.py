"""Software prefetch for the compiled engine (issue 18): a hint to the CPU, never a change of a result.

At 2e5 bombs the particle rows (F, I) and the bucket table no longer fit the caches, and the cell
gathers and pair tests read rows at random: each read is a cache miss that the CPU discovers only
when it reaches it. ``prefetch`` (a 1-D array element) and ``prefetch_row`` (element [i, j] of a 2-D
array) emit LLVM's ``llvm.prefetch`` (read, keep in all cache levels, data cache) for that address, so
that a miss known ahead (the next candidates' rows, the next chains' heads) starts early and
overlaps with the work in between. A prefetch does not fault and writes nothing; callers only ask
for elements inside the array (an address outside would be poison in LLVM's eyes).
"""
from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

_RW, _LOCALITY, _DATA = 0, 3, 1  # read, keep in every level (the row is used soon), data cache


def _emit(context, builder, aryty, ary_value, indices):
    ary = context.make_array(aryty)(context, builder, ary_value)
    ptr = cgutils.get_item_pointer(context, builder, aryty, ary, indices, wraparound=False)
    i8p = ir.IntType(8).as_pointer()
    i32 = ir.IntType(32)
    fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
    fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch")
    builder.call(fn, [builder.bitcast(ptr, i8p), i32(_RW), i32(_LOCALITY), i32(_DATA)])


def _intp(context, builder, value, ty):
    return context.cast(builder, value, ty, types.intp)


@intrinsic
def prefetch(typingctx, a, i):
    """Prefetch ``a[i]`` of a 1-D array."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        _emit(context, builder, signature.args[0], args[0], [_intp(context, builder, args[1], signature.args[1])])
        return context.get_dummy_value()

    return types.none(a, i), codegen


@intrinsic
def prefetch_row(typingctx, a, i, j):
    """Prefetch ``a[i, j]`` of a 2-D array (the cache line holding that field of row i)."""
    if not (isinstance(a, types.Array) and a.ndim == 2 and isinstance(i, types.Integer)
            and isinstance(j, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        idx = [_intp(context, builder, args[1], signature.args[1]), _intp(context, builder, args[2], signature.args[2])]
        _emit(context, builder, signature.args[0], args[0], idx)
        return context.get_dummy_value()

    return types.none(a, i, j), codegen
