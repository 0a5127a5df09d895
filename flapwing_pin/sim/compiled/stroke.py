"""Icarus's stroke law (docs/icarus.md eq. F1), compiled: the reference of flight runs.

The law of a window of strokes is ``law = (f, k, P0, P1, P2)`` (7 parameters each, in
:data:`flapwing_pin.flight.stroke.PARAMETER_NAMES` order): stroke ``k − 1`` blends P0 → P1,
stroke ``k`` blends P1 → P2, earlier strokes fly P0 and later ones P2. A loop that updates the
window before the step holding each stroke start evaluates every stage exactly as
:class:`~flapwing_pin.flight.stroke.StrokeTrajectory` does.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel

NP = 7  # stroke parameters
LAW_SIZE = 2 + 3 * NP
N_STROKE_JOINTS = 5  # θ1, θ3, θ4, θ5, θ6


def stroke_law(trajectory, k: int) -> np.ndarray:
    """The kernel's law for the window of stroke ``k`` of a StrokeTrajectory."""
    return np.concatenate([[trajectory.frequency, float(k)], trajectory.parameters(k - 2),
                           trajectory.parameters(k - 1), trajectory.parameters(k)])


def stroke_tables(trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``(home, idx)`` of a StrokeTrajectory as the kernel reads them (indices as floats)."""
    return (np.ascontiguousarray(trajectory.home, dtype=float),
            np.array(trajectory.joint_indices, dtype=float))


@kernel
def stroke_into(law, home, idx, t, ref):
    """Rows of ``ref``: joint positions, velocities, accelerations of eq. F1 at ``t``.

    ``idx`` (floats) holds the indices of θ1, θ3, θ4, θ5, θ6 among the joints.
    """
    f = law[0]
    k = law[1]
    w = 2.0 * np.pi * f
    stroke = np.floor(t * f + 1e-9)
    # This stroke blends parameters a → b: P0 → P1 (stroke k − 1) or P1 → P2 (stroke k).
    a, b = 2, 2  # offsets of the sets blended from and to
    if stroke <= k - 2:
        a, b = 2, 2
    elif stroke == k - 1:
        a, b = 2, 2 + NP
    elif stroke == k:
        a, b = 2 + NP, 2 + 2 * NP
    else:
        a, b = 2 + 2 * NP, 2 + 2 * NP
    s, ds, dds = 0.0, 0.0, 0.0
    if a != b:
        p = min(max(t * f - stroke, 0.0), 1.0)
        s = p * p * p * (10.0 - 15.0 * p + 6.0 * p * p)
        ds = 30.0 * p * p * (1.0 - p) * (1.0 - p) * f
        dds = 60.0 * p * (1.0 - p) * (1.0 - 2.0 * p) * f * f
    n = home.size
    for i in range(n):
        ref[0, i] = home[i]
        ref[1, i] = 0.0
        ref[2, i] = 0.0
    sn, cs = np.sin(w * t), np.cos(w * t)
    amp, d_amp = law[a] + (law[b] - law[a]) * s, law[b] - law[a]
    bias, d_bias = law[a + 1] + (law[b + 1] - law[a + 1]) * s, law[b + 1] - law[a + 1]
    pron, d_pron = law[a + 6] + (law[b + 6] - law[a + 6]) * s, law[b + 6] - law[a + 6]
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
        if slot % 2 == 0:  # twist joints: the pronation W cos(2π f t)
            ref[0, i] += pron * cs
            ref[1, i] += d_pron * ds * cs - pron * w * sn
            ref[2, i] += d_pron * dds * cs - 2.0 * d_pron * ds * w * sn - pron * w * w * cs
