"""Column layout of the compiled engine's arrays (one module, so the others agree on it).

Particle state is two 2-D arrays, one row per particle: ``F`` (float64, 80 B: two cache lines) and ``I``
(int32, padded to 64 B and aligned: one line, so a gather's walk and a relink touch one line per bomb;
issue 18). The loop and its helpers take them, with every other array of the
run, in one bundle (``state.State``); they are compiled without NRT (kernels.FLAT), so passing arrays
costs no reference counting.
"""
from ..versions import BURST, COLLISION, DEPOSIT  # noqa: F401 (the kinds, as the reference engine numbers them)

# F columns: anchor (time on the engine clock, position, velocity), radius, mass, landing time
T0, PX, PY, PZ, VX, VY, VZ, RAD, MASS, TLAND = range(10)
F_COLUMNS = 10
F_FIELDS = F_COLUMNS  # the fields mirrored in FA
# FA (all-pairs broad phase): the F columns of the airborne particles, one column per place in the
# airborne list (contiguous per field, for vector loops), and a scratch row: 0 where a contact is possible
HIT_T = F_FIELDS
FA_ROWS = F_FIELDS + 1
# I columns: version (validates deposits and contacts), status, partner of the last collision (-1 if the
# anchor is not a collision), crossing version, booked cell, bucket list links and slot, place in the
# airborne list, a scratch mark, collisions so far
VER, STATUS, PARTNER, CVER, CX, CY, CZ, NXT, PRV, SLOT, AIRPOS, DONE, NCOLL = range(13)
I_COLUMNS = 16  # 13 used; int32 and padded: a row is one 64-byte cache line (state.aligned_zeros)
I_TYPE = 'int32'  # ids, versions and slots stay far below 2**31; cell coordinates are guarded (CELL_RANGE)
# float parameters (pf): restitution, collapse guard, clock origin, frame rebuild interval, frame
# reference time, cell sizes, adaptive cells (cells.adapt_cells): bounds of the cell size and
# THETA / sqrt(cell size) (0: THETA fixed); HORIZON: the loop pauses before an event after it (engine
# clock; inf: run to the end); size classes (cells.py): R_SPLIT: bombs of a larger radius are booked in
# the large cells (inf: none is; set at each rebuild), SPLIT_AT: the scene's split (inf: one class),
# ONE_CLASS: the cell size from which every contact fits the small cells (the classes are off); FRAME_U:
# the grid's velocity in the flight model's frame (3 floats, cells.grid_line). Gravity and the ground are
# the flight model's and the ground's own (state.State.flight, .ground).
(RESTITUTION, ELASTIC_BELOW, ORIGIN, THETA, FRAME_T, CELL_X, CELL_Y, CELL_Z, CELL_MIN, CELL_MAX, THETA_K, ADAPT_K,
 HORIZON, R_SPLIT, SPLIT_AT, ONE_CLASS, FRAME_U) = range(17)
PF_SIZE = FRAME_U + 3
# integer parameters (pi): ADAPT: resize the cells at each rebuild; FOLLOW: move the grid with the plume
# (FRAME_U: the airborne bombs' mean frame velocity, set at each rebuild; else FRAME_U stays as given);
# MASK, MASK_LARGE: bucket masks of the small and the large cells' tables (the large one from LARGE_BASE
# in the same array); LARGE_ON: the classes are on (some bomb is large, R_SPLIT < inf)
COLLISIONS_ON, CELLS, MAX_EVENTS, MASK, ADAPT, FOLLOW, MASK_LARGE, LARGE_ON, LARGE_BASE = range(9)
PI_SIZE = 9
# counters (cnt)
# (N_ROWS, N_LOG: collision rows and log entries written so far, so that the loop can pause and resume)
PROCESSED, STALE, GUARDED, CROSSINGS, STALE_CROSSINGS, REBUILDS, N_AIR, PAIR_TESTS, DUPLICATES = range(9)
N_ROWS, N_LOG = 9, 10
# (MARK_CROSSINGS, MARK_TESTS: CROSSINGS and PAIR_TESTS at the last rebuild, for adapt_cells;
# AXIS_CROSSINGS + axis: crossings of x, y, z faces, and MARK_AXIS + axis their counts at the last rebuild;
# PURGED: outdated heap rows dropped before they were popped, loop.purge; RELINES: the envelope events of
# a flight model whose lines only bound its trajectories, cells.schedule_reline; OFF_GRID: bombs placed
# beyond CELL_RANGE cells of the origin, which int32 cell coordinates cannot hold: the loop stops, loop.RANGE)
MARK_CROSSINGS, MARK_TESTS, AXIS_CROSSINGS, MARK_AXIS, PURGED, RELINES, OFF_GRID = 11, 12, 13, 16, 19, 20, 21
N_COUNTERS = 22
CELL_RANGE = float(1 << 30)  # leaves 2**30 cells of crossings until the next rebuild places a bomb again
# collision rows (``rows``, one per collision in processing order): its time on the engine clock and
# absolute, contact point, unit normal (i -> j), approach speed, energy lost, C_R applied, then the
# positions, the velocities before and the velocities after of i and of j (3 columns each)
R_T_LOCAL, R_T, R_POINT, R_NORMAL, R_SPEED, R_ENERGY, R_CR = 0, 1, 2, 5, 8, 9, 10
R_POS_I, R_POS_J, R_VBEFORE_I, R_VBEFORE_J, R_V_I, R_V_J = 11, 14, 17, 20, 23, 26
ROW_COLUMNS = 29
# landing rows (``land``, one per particle): deposition time on the engine clock and absolute, position,
# velocity (3 columns each), the ground's label of the contact (an integer, exact in a float64)
L_T_LOCAL, L_T, L_POS, L_VEL, L_WHERE = 0, 1, 2, 5, 8
LAND_COLUMNS = 9
# event kinds (crossings sort first at an instant, see loop.py) and particle status
CROSSING = -1
RELINE = 6  # a crossing event's code (2 axis + direction) for a bomb's envelope event (cells.schedule_reline)
PENDING, AIRBORNE, DEPOSITED = 0, 1, 2
EMPTY = -1
