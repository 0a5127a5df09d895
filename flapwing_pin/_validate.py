"""Argument checks shared by the package: shapes, finiteness, positive-definite gains."""

from __future__ import annotations

import math

import numpy as np

from .errors import FlapwingTypeError, FlapwingValueError


def as_vector(value, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``size``.

    Raises
    ------
    FlapwingValueError
        If the shape is not ``(size,)`` or an entry is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise FlapwingTypeError(f"{name} must be a numeric vector, got {value!r}") from err
    if arr.shape != (size,):
        raise FlapwingValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FlapwingValueError(f"{name} must be finite, got {arr}")
    return arr


def as_matrix(value, shape: tuple[int, int], name: str) -> np.ndarray:
    """Return ``value`` as a finite float matrix of the given shape.

    A scalar is accepted for a square shape and read as that multiple of the identity.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and shape[0] == shape[1]:
        arr = float(arr) * np.eye(shape[0])
    if arr.shape != shape:
        raise FlapwingValueError(f"{name} must have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FlapwingValueError(f"{name} must be finite, got {arr}")
    return arr


def as_spd_matrix(value, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a symmetric positive-definite ``size`` x ``size`` matrix.

    A scalar ``c`` means ``c I``; a vector of length ``size`` means ``diag(value)``.

    Raises
    ------
    FlapwingValueError
        If the matrix has the wrong size, is not finite, not symmetric, or not positive definite.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape == (size,):
        arr = np.diag(arr)
    if arr.ndim != 0 and arr.shape != (size, size):
        raise FlapwingValueError(f"{name} must be a number, {size} numbers (a diagonal) or a "
                                 f"{size} x {size} matrix, got shape {arr.shape}")
    arr = as_matrix(arr, (size, size), name)
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise FlapwingValueError(f"{name} must be symmetric, got\n{arr}")
    eig_min = float(np.linalg.eigvalsh(arr).min())
    if eig_min <= 0.0:
        raise FlapwingValueError(
            f"{name} must be positive definite, its smallest eigenvalue is {eig_min:.6g}"
        )
    return arr


def check_choice(value: str, choices, name: str) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming the valid ones."""
    if value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise FlapwingValueError(f"unknown {name} {value!r}; expected one of {valid}")
    return value


def positive_number(value, name: str, unit: str = "", hint: str = "") -> float:
    """``value`` as a finite float > 0; the message names ``name``, its ``unit`` and ``hint``."""
    unit = f" {unit}" if unit else ""
    hint = f" ({hint})" if hint else ""
    try:
        number = float(value)
    except (TypeError, ValueError) as err:
        raise FlapwingValueError(f"{name} must be a number > 0{unit}, got {value!r}") from err
    if not (math.isfinite(number) and number > 0.0):
        raise FlapwingValueError(f"{name} must be a finite number > 0{unit}{hint}, got "
                                 f"{value!r}")
    return number
