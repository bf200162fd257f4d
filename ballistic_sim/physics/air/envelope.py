"""What drag can do at most, provably, from a bomb's state: the envelope a broad phase needs, and the
test that tells whether a bomb needs drag at all ("model only what a scene needs").

Everything rests on bounds of the true trajectory (not of the numerical one), from the state alone.

Relative speed. With u = v - w(z) and the wind horizontal (u_z = v_z),
    du/dt = -g e_z - c u - w'(z) v_z,   c = kb rho_air Cd f >= 0,
so d|u|/dt <= g + S |u| (S: the profile's largest shear |dw/dz|): drag only ever slows a bomb relative
to the air. Hence |u(t0 + tau)| <= U(tau) = (|u0| + g tau) e^(S tau) (Gronwall), and the bomb climbs or
sinks at most Z(tau) = (|u0| tau + g tau^2 / 2) e^(S tau) (|v_z| <= |u|). Energy gives a second bound,
better over whole flights: E = |u|^2/2 + g (z - z_floor) obeys dE/dt = -c |u|^2 - (u . w') v_z <= 2 S E
while z >= z_floor, so |u| <= sqrt(|u0|^2 + 2 g (z0 - z_floor)) e^(S tau); a flight ends at the ground, so
z_floor = max(z0 - Z(tau), ground_z).

Drag acceleration. Over [t0, t0 + tau] the air lies within the altitude band the bomb can reach, where
density is largest at the bottom (rho falls with height in both ISA layers, as the lapse rate is below
g/R) and temperature, hence viscosity and sound speed, takes its extremes at the band's ends. Then
|a_drag| = kb f rho Cd |u|^2 <= A(tau) with, for the sphere curve (H_M <= 1; its Newton factor
q/(q + 42500 G_M) <= 1 where G_M > 0 (M < 0.89) and <= 1.446 where G_M >= -6e-4),
    rho Cd |u|^2 <= 24 mu_max U/D (1 + 0.15 Re_max^0.687) + 0.42 C_M(min(M_max, 1.5)) rho_max U^2 N,
each factor increasing in U; ``constant`` and ``table`` use their largest Cd up to M_max; the zone
factor is min(1, r_max^2/R^2) with r_max = r0 + Z + w_max tau.

Envelope. In the frame falling freely with gravity the bomb's local parabola (anchored at t0) is a
straight line, and the true trajectory leaves it by d(tau) with d'' = a_drag, d(0) = d'(0) = 0, so
|d(tau)| <= A(tau) tau^2 / 2 (``deviation_bound``): a parabola plus a growing radius, which the all-pairs and
cells broad phases take as they are, re-anchoring when the radius reaches a threshold (``reanchor_time``).
The numerical trajectory is within the tolerance of the true one, so a broad phase working on it adds the
tolerance to the radius.

Whether a bomb needs drag. From the launch state, with A the bound over the whole flight: the true
flight lands between the landing times T- and T+ of parabolas under gravity g + A and g - A (its height
differs from the vacuum parabola's by at most A t^2/2), so its landing point lies within
    B = A T+^2 / 2 + |v_h0| max(T_vac - T-, T+ - T_vac)
of the vacuum landing point, and it is never farther than A T+^2/2 from the vacuum parabola before that
(``landing_shift_bound``). Where B <= tolerance the bomb can fly as the exact parabola.
"""
from __future__ import annotations

import math

from numba.extending import register_jitable

from . import pieces
from .atmosphere import air_state, layer_of, sound_speed, viscosity
from .drag import RE_FLOOR, mach_terms
from .dynamics import ballistic_factor
from .flight import vacuum_time_to_ground as _landing_time
from .model import CONSTANT, SPHERE, SPHERE_MACH_BREAKS
from .wind import wind_at, wind_piece

# The sphere curve's Newton factor q/(q + 42500 G_M) at its largest where G_M < 0: q = 45^1.16 (its Re floor
# there), G_M = 2e-4 - 8e-4; rounded up by 1e-9 so that the rounding of the factor itself cannot undercut it.
_Q_FLOOR = RE_FLOOR ** 1.16
NEWTON_FACTOR_TRANSONIC = _Q_FLOOR / (_Q_FLOOR - 42500.0 * 6e-4) * (1.0 + 1e-9)


@register_jitable
def speed_bound(u0, g, shear, tau):
    """U(tau) >= |u| after ``tau`` from relative speed ``u0`` (Gronwall; see the module doc)."""
    return (u0 + g * tau) * math.exp(shear * tau)


@register_jitable
def climb_bound(u0, g, shear, tau):
    """Z(tau) >= |z - z0| after ``tau``: the integral of U, bounded by (u0 tau + g tau^2/2) e^(S tau)."""
    return (u0 * tau + 0.5 * g * tau * tau) * math.exp(shear * tau)


@register_jitable
def relative_speed(m, z, vx, vy, vz):
    wx, wy = wind_at(m, wind_piece(m, z + m.vent_altitude), z + m.vent_altitude)
    ux = vx - wx
    uy = vy - wy
    return math.sqrt((ux * ux + uy * uy) + vz * vz)


@register_jitable
def _air_at(m, z):
    rho, t = air_state(m, layer_of(m, z), z)
    return rho, t


@register_jitable
def force_bound(m, diameter, speed, z_lo, z_hi):
    """>= rho Cd |u|^2 for every relative speed up to ``speed`` and altitude in [z_lo, z_hi] (drag
    force per unit frontal area, times 2, without the zone factor)."""
    rho_max, t_lo = _air_at(m, z_lo)
    rho_min, t_hi = _air_at(m, z_hi)
    t_max = t_lo if t_lo > t_hi else t_hi
    t_min = t_hi if t_lo > t_hi else t_lo
    mach_max = speed / sound_speed(m, t_min)
    if m.drag == CONSTANT:
        return rho_max * m.cd * speed * speed
    if m.drag == SPHERE:
        mu_max = viscosity(t_max)
        mu_min = viscosity(t_min)
        re_max = rho_max * speed * diameter / mu_min
        viscous = 24.0 * mu_max * speed / diameter * (1.0 + 0.15 * re_max ** 0.687)
        top = mach_max if mach_max < 1.5 else 1.5
        c, g = mach_terms(0 if top <= SPHERE_MACH_BREAKS[1] else 2, top)
        newton = 0.42 * c * rho_max * speed * speed
        if mach_max >= SPHERE_MACH_BREAKS[0]:
            newton *= NEWTON_FACTOR_TRANSONIC
        return viscous + newton
    cd = m.table_cd[0]
    for k in range(len(m.table_mach)):  # the rows up to M_max, and the line's value at M_max
        if m.table_mach[k] <= mach_max and m.table_cd[k] > cd:
            cd = m.table_cd[k]
    at = pieces.value(m.table_mach, m.table_cd, pieces.segment(m.mach_breaks, mach_max), mach_max)
    if at > cd:
        cd = at
    return rho_max * cd * speed * speed


@register_jitable
def _zone_bound(m, r_max):
    if m.reduced_radius == 0.0 or r_max >= m.reduced_radius:
        return 1.0
    q = r_max / m.reduced_radius
    return q * q


@register_jitable
def drag_bound(m, diameter, density, x, y, z, vx, vy, vz, tau, ground_z):
    """A >= |drag acceleration| over the next ``tau`` of the true trajectory from this state, which
    ends at the ground ``ground_z`` (m/s^2)."""
    g = m.gravity
    u0 = relative_speed(m, z, vx, vy, vz)
    climb = climb_bound(u0, g, m.shear, tau)
    z_floor = z - climb
    if z_floor < ground_z:
        z_floor = ground_z
    grow = math.exp(m.shear * tau)
    energy = u0 * u0 + 2.0 * g * (z - z_floor)
    speed = speed_bound(u0, g, m.shear, tau)
    by_energy = math.sqrt(energy) * grow
    if by_energy < speed:
        speed = by_energy
    z_top = z + climb
    by_energy = z_floor + 0.5 * energy * grow * grow / g
    if by_energy < z_top:
        z_top = by_energy
    r0 = math.sqrt((x * x + y * y) + z * z)
    zone = _zone_bound(m, r0 + climb + m.wind_max * tau)
    return ballistic_factor(density, diameter) * zone * force_bound(m, diameter, speed, z_floor, z_top)


@register_jitable
def deviation_bound(m, diameter, density, x, y, z, vx, vy, vz, tau, ground_z):
    """>= the distance, ``tau`` after this state, between the true trajectory and the parabola through
    this state (the radius of the envelope): A(tau) tau^2 / 2."""
    return 0.5 * drag_bound(m, diameter, density, x, y, z, vx, vy, vz, tau, ground_z) * tau * tau


@register_jitable
def reanchor_time(m, diameter, density, x, y, z, vx, vy, vz, radius, ground_z, tau_max):
    """The longest tau <= ``tau_max`` over which the envelope's radius stays within ``radius`` (the radius
    grows with tau, so bisection finds it to 1e-9 relative)."""
    if deviation_bound(m, diameter, density, x, y, z, vx, vy, vz, tau_max, ground_z) <= radius:
        return tau_max
    lo = 0.0
    hi = tau_max
    for _ in range(60):
        if hi - lo <= 1e-9 * hi:
            break
        mid = 0.5 * (lo + hi)
        if deviation_bound(m, diameter, density, x, y, z, vx, vy, vz, mid, ground_z) <= radius:
            lo = mid
        else:
            hi = mid
    return lo


@register_jitable
def landing_shift_bound(m, diameter, density, x, y, z, vx, vy, vz, ground_z):
    """B >= the distance between the landing points with and without air, from the launch state; the
    true flight also stays within B of the vacuum parabola until it lands. inf where drag may rival
    gravity (A >= g), where no bound follows."""
    g = m.gravity
    t_vac = _landing_time(z, vz, ground_z, g)
    t_plus = t_vac
    for _ in range(30):  # A depends on the flight time through the shear: find a consistent T+
        a = drag_bound(m, diameter, density, x, y, z, vx, vy, vz, t_plus, ground_z)
        if not a < g:
            return math.inf
        t_next = _landing_time(z, vz, ground_z, g - a)
        if t_next <= t_plus:  # a holds over [0, t_plus], so the flight lands by t_next: bound with t_next
            t_minus = _landing_time(z, vz, ground_z, g + a)
            late = t_next - t_vac
            early = t_vac - t_minus
            return 0.5 * a * t_next * t_next + math.sqrt(vx * vx + vy * vy) * (late if late > early else early)
        t_plus = 1.05 * t_next
    return math.inf


@register_jitable
def needs_drag(m, diameter, density, x, y, z, vx, vy, vz, ground_z, tolerance):
    """Whether drag can move this bomb by more than ``tolerance``; if not it flies as the exact parabola."""
    return not landing_shift_bound(m, diameter, density, x, y, z, vx, vy, vz, ground_z) <= tolerance
