"""The compiled engine's two seams, the flight model and the ground, chosen at compile time by type.

The state bundle (``state.State``) carries the run's flight model and ground as the very objects of
``physics/flight`` and ``physics/ground`` (``Parabola(gravity)``, ``FlatGround(z)``: NamedTuples, which
numba types by their class). The handlers and broad phases ask every question about trajectories
through the functions below; each is a numba ``overload`` that looks the object's class up in a table
and compiles that model's kernel in place (inlined: no run-time cost, the loop is specialised per
model and stays cacheable). States are ``(x, y, z, vx, vy, vz)`` tuples, ``i``/``j`` bomb ids. The engine
asks only about a bomb's current trajectory: ``s`` handed to ``advance``, ``landing_time`` and
``frame_line`` is always the bomb's anchor (the state of its last event), and the states of a contact
question are those anchors advanced by ``ei``/``ej`` (a numeric model reads its stored flight there:
``drag.py``).

Adding a flight model: a kernel module with the flight functions below (as ``parabola.py``), one line in
``FLIGHT``, and its landing solvers in ``LANDING`` (or, as ``drag.py``, the module adds them when
imported); adding a ground: a module with ``height``,
``normal`` and ``rest`` (as ``flat_ground.py``), one line in ``GROUND``, and its pairs in ``LANDING``. Landing is a
double dispatch (see ``physics/landing.py``): the table is tried with the ground's own class, then
with ``Ground`` (a solver that works over any ground). The event loop, the handlers and the broad
phases do not change.
"""
from __future__ import annotations

from numba.extending import overload

from ...terrain.ground import DemGround
from ..flight.parabola import Parabola
from ..ground import FlatGround, Ground
from . import dem_ground, flat_ground, parabola

# Drag (compiled/drag.py) adds its own lines when it is imported, as the engine does only for a scene
# with air: a vacuum run imports none of the air code.
FLIGHT = {Parabola: parabola}  # class -> kernels: advance, contact_time, contact_possible, meets_again,
#                                resting_bounce, frame_line, line_ends, reline
GROUND = {FlatGround: flat_ground, DemGround: dem_ground}  # class -> kernels: height, normal, rest
LANDING = {(Parabola, FlatGround): parabola.landing_on_plane,  # (flight, ground) -> kernel
           (Parabola, DemGround): dem_ground.landing_on_dem}


# -- the interface (called only from compiled code) ---------------------------------------------------
def advance(flight, i, s, dt):
    """State of bomb i ``dt`` after the state ``s``."""


def contact_time(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """From the states of bombs i and j at one instant, ``ei`` and ``ej`` after their anchors: the time
    until their surfaces (centre distance ``sigma``) first touch while approaching; inf if never (or, at
    the model's choice, if beyond ``horizon``, the earlier of their landings)."""


def contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """False only where ``contact_time`` is inf; cheap and branch-free (the all-pairs pass's filter)."""


def meets_again(flight):
    """The flight model's ``meets_again`` (physics/flight): whether a pair that just collided can touch
    again, so that it is searched too (a compile-time constant)."""


def resting_bounce(flight, dist, sigma):
    """Whether a contact at centre distance ``dist`` (``sigma`` at contact) is a resting pair's
    re-contact, which bounces elastically (physics/flight: ``resting_bounce``)."""


def frame_line(flight, i, t0, s, T):
    """``(a, w)``: the straight line ``a + w (t - t0)`` that bomb i, anchored at ``(t0, s)``, follows in the
    cells' frame of reference time T (the cells broad phase's bound on displacement): exactly, or, for a
    model whose trajectories only stay near such lines, within the model's ``skin`` until ``line_ends``."""


def line_ends(flight, i, s):
    """The time after the anchor ``s`` until which bomb i stays within the model's skin of its current
    ``frame_line`` (inf where the line is exact)."""


def reline(flight, i, s, e):
    """Start bomb i's ``frame_line`` afresh from its state ``e`` after its anchor ``s`` (a no-op where
    the line is exact)."""


def landing_time(flight, ground, i, s):
    """``(tau, where)``: the time after the state ``s`` at which bomb i's centre first reaches the
    ground, and the ground's integer label of the contact (``physics/ground.py``)."""


def height(ground, x, y):
    """Height of the ground under (x, y)."""


def normal(ground, x, y):
    """Unit upward normal of the ground at (x, y)."""


def rest(ground, where, x, y, z):
    """The height a deposited bomb's centre is put at, having met the ground at ``where`` arriving at
    (x, y, z)."""


# -- dispatch (each typer gets numba types and returns the kernel, as a Python function, to compile) --
def _kernel(table, model_type, name: str):
    cls = getattr(model_type, "instance_class", None)
    if cls not in table:
        raise TypeError(f"the compiled engine has no {name} for {model_type}: see compiled/models.py")
    return getattr(table[cls], name).py_func


@overload(advance, inline="always")
def _advance(flight, i, s, dt):
    return _kernel(FLIGHT, flight, "advance")


@overload(contact_time, inline="always")
def _contact_time(flight, i, si, ei, j, sj, ej, sigma, horizon):
    return _kernel(FLIGHT, flight, "contact_time")


@overload(contact_possible, inline="always")
def _contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
    return _kernel(FLIGHT, flight, "contact_possible")


@overload(meets_again, inline="always")
def _meets_again(flight):
    return _kernel(FLIGHT, flight, "meets_again")


@overload(resting_bounce, inline="always")
def _resting_bounce(flight, dist, sigma):
    return _kernel(FLIGHT, flight, "resting_bounce")


@overload(frame_line, inline="always")
def _frame_line(flight, i, t0, s, T):
    return _kernel(FLIGHT, flight, "frame_line")


@overload(line_ends, inline="always")
def _line_ends(flight, i, s):
    return _kernel(FLIGHT, flight, "line_ends")


@overload(reline, inline="always")
def _reline(flight, i, s, e):
    return _kernel(FLIGHT, flight, "reline")


@overload(height, inline="always")
def _height(ground, x, y):
    return _kernel(GROUND, ground, "height")


@overload(normal, inline="always")
def _normal(ground, x, y):
    return _kernel(GROUND, ground, "normal")


@overload(rest, inline="always")
def _rest(ground, where, x, y, z):
    return _kernel(GROUND, ground, "rest")


@overload(landing_time, inline="always")
def _landing_time(flight, ground, i, s):
    pair = getattr(flight, "instance_class", None), getattr(ground, "instance_class", None)
    solver = LANDING.get(pair) or LANDING.get((pair[0], Ground))
    if solver is None:
        raise TypeError(f"the compiled engine has no landing solver for {flight} over {ground}: "
                        "see compiled/models.py")
    return solver.py_func
