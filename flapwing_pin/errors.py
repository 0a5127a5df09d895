"""Exceptions raised by flapwing_pin.

Every error the package raises on purpose derives from :class:`FlapwingError`, so a caller can
catch them all at once; the subclasses also derive from the matching built-in type, so code that
expects a ``ValueError`` for bad input keeps working.
"""

from __future__ import annotations


class FlapwingError(Exception):
    """Base class of every error raised by flapwing_pin."""


class FlapwingValueError(FlapwingError, ValueError):
    """A value is out of range, of the wrong shape, not finite, or not one of the valid names."""


class FlapwingTypeError(FlapwingError, TypeError):
    """An argument is of the wrong type."""


class ModelFileError(FlapwingError, ValueError):
    """A prototype data file or URDF cannot be read or does not describe a valid model."""
