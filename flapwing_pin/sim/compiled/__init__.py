"""The compiled backend of the simulation loop (Numba), with the NumPy path as its oracle.

Everything here mirrors a readable counterpart that tests compare it against: the rigid-body
terms Pinocchio's (:mod:`.rigid_body`), the aerodynamics :mod:`flapwing_pin.aero`'s
(:mod:`.aero`), the control laws :mod:`flapwing_pin.controllers`' (:mod:`.laws`), the loop and
its integrators :class:`flapwing_pin.sim.Simulation`'s (:mod:`.loop`).
"""

from .backend import CompiledLoop
from .tables import Unsupported

__all__ = ["CompiledLoop", "Unsupported"]
