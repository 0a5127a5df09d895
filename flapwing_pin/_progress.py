"""Progress bars: tqdm's, drawn on standard error, and only when it is a terminal."""

from __future__ import annotations

import sys


def progress_bar(total: int, label: str, enabled: bool = True, **options):
    """A :class:`tqdm.tqdm` bar of ``total`` units labelled ``label``.

    With ``enabled`` the bar is tqdm's ``disable=None``: drawn on a terminal, silent when
    standard error is redirected (a log file or a pipe gets no carriage returns); without it
    the bar is never drawn. ``options`` go to tqdm (``unit``, ``initial``, ``bar_format``).
    """
    from tqdm import tqdm

    return tqdm(total=total, desc=label, file=sys.stderr, disable=None if enabled else True,
                dynamic_ncols=True, **options)
