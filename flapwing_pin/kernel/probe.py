"""Python entry points to the kernel's pieces, for the tests that compare them with NumPy.

The simulation never calls these: each is compiled the first time a test does.
"""

from __future__ import annotations

from .aero import forces_into, regressor_times, regressor_transpose_times
from .jit import entry
from .laws import control_into, velocity_jacobian_into
from .rigid_body import rnea_into
from .terms import model_terms_into


@entry
def model_terms(model, air, t, q, v):
    """Kinematics, ``M``, ``h`` and the section state into ``model``; False if M is not SPD."""
    return model_terms_into(model, air, t, q, v)


@entry
def rnea(model, v_ref, a_ref, with_gravity, out):
    """``out = M a_r + C(q, q̇) v_r (+ g)`` at the state of the last :func:`model_terms`."""
    rnea_into(model, v_ref, a_ref, with_gravity, out)


@entry
def forces(model, truth, hats, q_a):
    """Lift, drag and coefficients into the section records; ``Q_a`` into ``q_a``."""
    forces_into(model, truth, hats, q_a)


@entry
def regressor(model, omega, out):
    """``out = Y Ω``."""
    regressor_times(model, omega, out)


@entry
def regressor_transpose(model, z, out):
    """``out = Yᵀ z``."""
    regressor_transpose_times(model, z, out)


@entry
def law(law, ctrl, pred, truth, q, v, ref, omega_hat, omega_true, with_true, tau, rate):
    """The control law: ``tau``, ``rate`` and the returned Lyapunov value."""
    return control_into(law, ctrl, pred, truth, q, v, ref, omega_hat, omega_true, with_true,
                        tau, rate)


@entry
def velocity_jacobian(law, ctrl, out):
    """The law's cheap ``∂q̈/∂q̇`` at the state of the last :func:`law` call."""
    velocity_jacobian_into(law, ctrl, out)
