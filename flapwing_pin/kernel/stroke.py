"""Icarus's stroke law (docs/icarus.md eq. F1), compiled: the reference of flight runs.

The law of a window of update intervals is ``law = (f, N f, j, P0, P1, P2)`` (stroke frequency,
update frequency, then the 9 parameters each, in :data:`.protocol.STROKE_PARAMETERS` order):
interval ``j − 1`` blends P0 → P1, interval ``j`` blends P1 → P2, earlier intervals fly P0 and
later ones P2. A loop that updates the window before the step holding each interval's
start evaluates every stage exactly as :class:`~flapwing_pin.flight.stroke.StrokeTrajectory`
does.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .protocol import N_PARAMETERS as NP


@kernel
def stroke_into(law, home, idx, t, ref):
    """Rows of ``ref``: joint positions, velocities, accelerations of eq. F1 at ``t``.

    ``idx`` (floats) holds the indices of θ1, θ3, θ4, θ5, θ6 and the elevator among the joints
    (the elevator's −1 for a model without a tail).
    """
    f = law[0]
    fb = law[1]
    k = law[2]
    w = 2.0 * np.pi * f
    interval = np.floor(t * fb + 1e-9)
    # This interval blends parameters a → b: P0 → P1 (interval k − 1) or P1 → P2 (interval k).
    p0, p1, p2 = 3, 3 + NP, 3 + 2 * NP  # offsets of the three sets
    a, b = p0, p0  # offsets of the sets blended from and to
    if interval <= k - 2:
        a, b = p0, p0
    elif interval == k - 1:
        a, b = p0, p1
    elif interval == k:
        a, b = p1, p2
    else:
        a, b = p2, p2
    s, ds, dds = 0.0, 0.0, 0.0
    if a != b:
        p = min(max(t * fb - interval, 0.0), 1.0)
        s = p * p * p * (10.0 - 15.0 * p + 6.0 * p * p)
        ds = 30.0 * p * p * (1.0 - p) * (1.0 - p) * fb
        dds = 60.0 * p * (1.0 - p) * (1.0 - 2.0 * p) * fb * fb
    n = home.size
    for i in range(n):
        ref[0, i] = home[i]
        ref[1, i] = 0.0
        ref[2, i] = 0.0
    sn, cs = np.sin(w * t), np.cos(w * t)
    amp, d_amp = law[a] + (law[b] - law[a]) * s, law[b] - law[a]
    bias, d_bias = law[a + 1] + (law[b + 1] - law[a + 1]) * s, law[b + 1] - law[a + 1]
    i1 = int(idx[0])
    ref[0, i1] += bias + amp * sn
    ref[1, i1] = d_bias * ds + d_amp * ds * sn + amp * w * cs
    ref[2, i1] = (d_bias * dds + d_amp * dds * sn + 2.0 * d_amp * ds * w * cs
                  - amp * w * w * sn)
    # θ3 = home + s + Δs, θ4 = home + w + Δw, θ5 = home + s − Δs, θ6 = home + w − Δw
    for slot in range(1, 5):
        base = 2 if slot % 2 == 1 else 3  # sweep or twist, within a set
        sign = 1.0 if slot <= 2 else -1.0
        start = law[a + base] + sign * law[a + base + 2]
        jump = (law[b + base] + sign * law[b + base + 2]) - start
        i = int(idx[slot])
        ref[0, i] += start + jump * s
        ref[1, i] = jump * ds
        ref[2, i] = jump * dds
        if slot % 2 == 0:  # twist joints: the pronation (W ± ΔW) cos(2π f t)
            p_a = law[a + 6] + sign * law[a + 7]
            d_pron = (law[b + 6] + sign * law[b + 7]) - p_a
            pron = p_a + d_pron * s
            ref[0, i] += pron * cs
            ref[1, i] += d_pron * ds * cs - pron * w * sn
            ref[2, i] += d_pron * dds * cs - 2.0 * d_pron * ds * w * sn - pron * w * w * cs
    if idx[5] >= 0:  # the tail: θ_e = home + e
        i = int(idx[5])
        jump = law[b + 8] - law[a + 8]
        ref[0, i] += law[a + 8] + jump * s
        ref[1, i] = jump * ds
        ref[2, i] = jump * dds
