"""The meshcat viewer: live display on 127.0.0.1 and self-contained HTML replays.

- :class:`Viewer`: a robot in meshcat (``show``, ``show_frames``, ``play``, ``export_html``).
- :func:`export_html`: one HTML file that replays a result, no server or network needed.
- :func:`view_main`, :func:`play_main`, :func:`export_main`: the ``flapwing view``, ``play``
  and ``export-html`` commands.
"""

from .commands import export_main, play_main, view_main
from .replay import ReplayFrames, ResultReplay
from .scene import RobotScene
from .server import ViewerServerError
from .viewer import Viewer, export_html

__all__ = [
    "ReplayFrames",
    "ResultReplay",
    "RobotScene",
    "Viewer",
    "ViewerServerError",
    "export_html",
    "export_main",
    "play_main",
    "view_main",
]
