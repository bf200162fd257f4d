"""Hard-sphere contacts whatever the flight model: the restitution response (eq. 7–8), the contact
tolerance, and the one dot product every engine computation uses.

When two bombs touch is the flight model's question (``flight/``: for parabolas, eq. 3–6).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis (length 3) as ``(a0*b0 + a1*b1) + a2*b2``, element by element.

    Not ``einsum``/``@``/``np.dot``: their SIMD and BLAS kernels sum in an order that depends on the
    CPU (OpenBLAS's ddot differs between Intel and AMD cores), and the compiled engine must round the
    same way as this one on any machine. Element-wise products and sums are IEEE-exact everywhere.
    """
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2]


#: Overlaps shallower than this fraction of the contact distance are rounding at a contact and are
#: resolved as a collision now; deeper ones can only come from ejection (see docs/engine.md, "overlap policy").
CONTACT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Impulse:
    """Outcome of one collision."""

    v1: np.ndarray
    v2: np.ndarray
    normal_speed: float  # approach speed along the line of centres, > 0
    energy_lost: float
    restitution: float  # the C_R actually applied (1 when the collapse guard made it elastic)


def respond(v1, v2, m1: float, m2: float, normal, restitution: float, elastic_below: float) -> Impulse | None:
    """Post-collision velocities by eq. 7–8, written with mass fractions.

    ``normal`` points from particle 1 to particle 2. ``m2/(m1+m2)`` and ``m1/(m1+m2)`` neither overflow
    nor cancel at mass ratios of 1e-9..1e9, and the two impulses are equal and opposite by construction.
    Returns None when the pair is not approaching (a grazing touch decided the other way by rounding).
    Collapse guard: approach speeds below ``elastic_below`` are treated as elastic (as DynamO does), so
    an inelastic cluster cannot shed its relative speed geometrically into an infinite event sequence.
    """
    u = float(dot3(v1 - v2, normal))
    if not u > 0.0:
        return None
    cr = restitution if u >= elastic_below else 1.0
    total = m1 + m2
    f1, f2 = m2 / total, m1 / total
    j = (1.0 + cr) * u
    reduced_mass = m1 * f1
    return Impulse(
        v1=v1 - (j * f1) * normal,
        v2=v2 + (j * f2) * normal,
        normal_speed=u,
        energy_lost=0.5 * reduced_mass * (1.0 - cr * cr) * u * u,
        restitution=cr,
    )
