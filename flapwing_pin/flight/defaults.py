"""The flight analysis's and controller's defaults, in one place.

The ``[flight]`` table's schema (:mod:`flapwing_pin.experiment.config`), ``flapwing trim`` and the
flight modules all read them from here, and the one rule that ties the updates to the trim's
steps (:func:`check_updates`). This module imports only the error types, so the schema loads it
without the flight machinery.
"""

from ..errors import FlapwingValueError

#: Level-flight airspeed [m/s]: a gull's cruising speed (docs/rulings.md R29).
AIRSPEED = 11.0
#: Stroke frequency [Hz].
FREQUENCY = 3.8
#: RK4 steps per stroke of the trim's integrations; the updates per stroke must divide it.
STEPS_PER_PERIOD = 480
#: The controller's updates of the stroke parameters per stroke (docs/rulings.md R32).
UPDATES_PER_STROKE = 16
#: What the outer loop holds: "ground" (the orbit's ground track) or "air" (its airspeed,
#: measured by a pitot; the position along the path free). docs/rulings.md R34.
SPEED_REFERENCES = ("ground", "air")
SPEED_REFERENCE = "ground"
#: Scale lengths (u, v, w) of the gust model the airspeed-holding design assumes [m]: the
#: Dryden standard's low-altitude ones at 10 m (MIL-F-8785C; aero.wind.low_altitude_lengths).
GUST_LENGTHS = (67.37, 67.37, 10.0)
#: LQR weights per chart coordinate (x, y, z, θx, θy, θz, u, v, w, p, q, r): position held
#: loosely, attitude, altitude and forward speed firmly.
STATE_WEIGHTS = (0.1, 0.1, 10.0, 10.0, 10.0, 10.0, 100.0, 1.0, 1.0, 0.1, 0.1, 0.1)
#: LQR weight of the stroke parameters' changes (and of the previous interval's) [1/rad²].
INPUT_WEIGHT = 1000.0


def check_updates(updates, steps_per_period: int = STEPS_PER_PERIOD,
                  name: str = "updates per stroke") -> int:
    """``updates`` per stroke if it is a whole number >= 1 that divides ``steps_per_period``.

    The trim integrates a stroke in ``steps_per_period`` RK4 steps and the controller's
    update intervals must end on those steps. ``name`` names the value in the message.
    """
    whole = not isinstance(updates, bool) and hasattr(updates, "__index__")
    if not whole or updates < 1 or steps_per_period % updates:
        raise FlapwingValueError(f"{name} = {updates!r} must be a whole number that divides "
                                 f"{steps_per_period} (the trim's steps per stroke)")
    return int(updates)
