"""Scalar physics kernels, compiled, in the exact floating-point operation order of the numpy engine.

The reference engine (``physics/engine.py``) computes with numpy, and the compiled engine must give
the same numbers bit for bit. So every formula of the compiled engine (here, and the flight models'
and grounds' kernels, ``parabola.py``, ``flat_ground.py``) repeats the reference's rounding sequence,
and the reference uses only element-wise operations (IEEE-exact on every CPU), never a reduction whose
order depends on the machine (einsum's SIMD loops, OpenBLAS's ddot: Intel and AMD cores differ):

- dot products are ``(x0*y0 + x1*y1) + x2*y2`` (``collide.dot3``): ``dot3``;
- ``np.cross`` is ``(a1*b2 - a2*b1, a2*b0 - a0*b2, a0*b1 - a1*b0)``;
- the parabola's ``advance`` adds ``v0*dt`` first and then subtracts ``((0.5*g)*dt)*dt`` from z.

numba does not contract ``a*b + c`` into a fused multiply-add (no fast-math), so these round as
numpy's element-wise operations do (tests/test_compiled_engine.py checks them on random vectors).
Functions use ``error_model="numpy"``: IEEE results (inf, NaN) for divisions by zero, as numpy
gives, instead of Python exceptions.
"""
from __future__ import annotations

from numba import njit

JIT = dict(cache=True, error_model="numpy")
INLINE = dict(JIT, inline="always")  # small hot helpers: no call overhead, no refcounting of arguments
# Helpers that only index arrays they are given: no NRT, so no atomic reference counting of their array
# arguments (that counting was half of the run time); they must not allocate (the heap does not grow
# inside them, see queue.py).
FLAT = dict(JIT, _nrt=False)
# FLAT functions compiled into each caller: the hot path of a cell crossing, which would otherwise pass
# the whole state bundle (numba passes a tuple as its ~160 flattened fields) at every step (measured:
# the cells mode 5-12% slower than with positional arrays, 15% faster inlined). A FLAT function that takes
# the bundle is inlined or not by LLVM's own threshold, which the bundle's size moves: two more arrays in
# state.State once made cells.cross a real call and a crossing's relink 5x dearer (issue 18,
# benchmarks/results/rows_space_order.txt), so profile (benchmarks/profile_cells.py) after changing it.
HOT = dict(FLAT, inline="always")


@njit(**INLINE)
def maximum0(x):
    """``np.maximum(x, 0.0)``: keeps x (and NaN, and -0.0) unless x < 0."""
    return x if (x >= 0.0 or x != x) else 0.0


@njit(**INLINE)
def dot3(ax, ay, az, bx, by, bz):
    """``collide.dot3`` of two 3-vectors."""
    return (ax * bx + ay * by) + az * bz


@njit(**INLINE)
def respond(wx, wy, wz, m1, m2, nx, ny, nz, restitution, elastic_below):
    """``collide.respond`` given ``w = v1 - v2`` and the unit normal (1 -> 2).

    Returns ``(u, C_R applied, energy lost, k1, k2)`` with the new velocities ``v1 - k1*n`` and
    ``v2 + k2*n``; ``u <= 0`` (or NaN) means a no-op contact and the rest is meaningless.
    """
    u = dot3(wx, wy, wz, nx, ny, nz)
    if not u > 0.0:
        return u, 0.0, 0.0, 0.0, 0.0
    cr = restitution if u >= elastic_below else 1.0
    total = m1 + m2
    f1, f2 = m2 / total, m1 / total
    j = (1.0 + cr) * u
    reduced_mass = m1 * f1
    energy = 0.5 * reduced_mass * (1.0 - cr * cr) * u * u
    return u, cr, energy, j * f1, j * f2
