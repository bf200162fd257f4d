"""The event engine compiled with numba: same events and records as ``physics.engine``, bit for bit.

Modules: kernels (scalar physics in numpy's rounding order), queue (the event heap), cells (free-fall
cell lists), schedule (pair tests and scheduling), loop (handlers and the event loop), engine
(CompiledEngine, event replay), simulate (simulate_compiled), stepped (SteppedRun: a run stepped
event by event like the reference engine, for streaming sinks). Compiled code is cached on disk in
__pycache__ (numba ``cache=True``), so only the first run on a machine pays for compilation.
"""
from .engine import BROADPHASES, CompiledEngine, CompiledRun
from .simulate import simulate_compiled
from .stepped import SteppedRun

__all__ = ["BROADPHASES", "CompiledEngine", "CompiledRun", "SteppedRun", "simulate_compiled"]
