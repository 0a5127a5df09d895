"""Icarus in flight: mount loads, stroke averages, periodic trim, Floquet stability, control.

- :mod:`.loads`: wind-tunnel mount wrench, stroke-mean loads, the averaged trim search, the
  flight metrics of a run.
- :mod:`.stroke`: the stroke law (flapping amplitude, bias, sweep, twist, pronation) and its
  schedule of parameter updates.
- :mod:`.orbit`: the body's dynamics along the stroke, the periodic orbit by multiple shooting
  and its Floquet multipliers.
- :mod:`.control`: the flight controller (periodic discrete LQR on the stroke parameters).
- :mod:`.trim`: all of it in one call (``flapwing trim``, ``trim.json``).
- :mod:`.setup`: an experiment's ``[flight]`` table as a closed loop about the trim (e9).

The equations (F1–F6) and what they show are in docs/icarus.md.
"""
