"""The legend and time readout drawn over a viewer page, live or exported.

One block of HTML (a ``<div>`` and a script) serves both pages:

- an exported replay passes its fixed text (title, force scale, start time, speed) and the
  script reads the simulated time from meshcat's animation clock;
- a live page (the one :mod:`.server` serves) passes nothing: the script reads the text the
  Python side put on the scene node ``flapwing/hud`` (property ``flapwing_hud``, a JSON string
  ``{"title", "force_scale", "t", "floating"}``), which meshcat stores on the three.js object.

Every string is written with ``textContent`` (a live title) or escaped (an exported one), so a
name from a data file cannot carry markup into the page.
"""

from __future__ import annotations

import json
from html import escape as html_escape

LIFT_COLOR = 0x1F5FFF
DRAG_COLOR = 0xE0201C
TRACE_COLOR = 0x0E8A3E
PATH_COLOR = 0xF5F5F5  # a floating body's flight path (white on the sky)
# World axes x, y, z: colours no arrow, trace or panel uses (meshcat's own are red, green, blue).
AXIS_COLORS = (0xC000C0, 0x8B5A00, 0x000000)
HUD_PATH = "hud"  # under the viewer's root node
HUD_PROPERTY = "flapwing_hud"


def _swatch(color: int, text: str) -> str:
    return f'<span style="color: #{color:06x}; font-weight: bold">&#9632; {text}</span>'


def scale_text(force_scale: float) -> str:
    """The legend's words for the arrows' one scale ``force_scale`` [m/N]."""
    return f"lift and drag: {force_scale:.3g} m/N" if force_scale > 0 else "lift and drag"


def overlay(title: str = "", force_scale: float = 0.0, *, start: float | None = None,
            speed: float = 1.0, floating: bool = False) -> str:
    """HTML of the legend and time readout; ``start=None`` makes the live page's version.

    Parameters
    ----------
    title
        Plain text (escaped here).
    force_scale
        Arrow length per newton [m/N], for lift and drag alike.
    start, speed
        An exported replay's first simulated time [s] and playback speed: the readout shows
        ``start + clip time × speed``.
    floating
        Also name the flight path in the legend.
    """
    fixed = None if start is None else {"start": float(start), "speed": float(speed)}
    x, y, z = AXIS_COLORS
    path = " " + _swatch(PATH_COLOR, "flight path")
    hidden = "" if floating else ' style="display: none"'
    config = json.dumps(fixed).replace("<", "\\u003c")
    shown = "" if fixed else " display: none;"  # a live page's waits for its first readout
    return f"""<div id="flapwing-legend" style="position: fixed; left: 8px; bottom: 8px;{shown}
 font: 13px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.55); padding: 4px 8px;
 border-radius: 4px; pointer-events: none"><span id="flapwing-title">{html_escape(title)}</span>
 &middot; <span id="flapwing-time" style="font-family: monospace">t = {start or 0:.3f} s</span>
 <br>{_swatch(LIFT_COLOR, "lift")} {_swatch(DRAG_COLOR, "drag")}
 (<span id="flapwing-scale">{html_escape(scale_text(force_scale))}</span>)
 {_swatch(TRACE_COLOR, "wing tip")}<span id="flapwing-path-item"{hidden}>{path}</span>
 &middot; world axes <span style="color: #{x:06x}">x</span>
 <span style="color: #{y:06x}">y</span> <span style="color: #{z:06x};
 background: #ccc">&nbsp;z&nbsp;</span></div>
<script>
(function () {{
  var fixed = {config};
  function byId(id) {{ return document.getElementById(id); }}
  function hud() {{
    var node = viewer.scene_tree, names = ["meshcat", "flapwing", {json.dumps(HUD_PATH)}];
    for (var i = 0; i < names.length; i++) {{
      node = node.children[names[i]];
      if (!node) {{ return null; }}
    }}
    var text = node.object[{json.dumps(HUD_PROPERTY)}];
    return text ? JSON.parse(text) : null;
  }}
  function update() {{
    var t = null;
    if (fixed) {{
      var actions = viewer.animator.actions;
      t = actions.length ? fixed.start + actions[0].time * fixed.speed : fixed.start;
    }} else {{
      var state = hud();
      if (!state) {{ return; }}
      t = state.t;
      byId("flapwing-legend").style.display = "";
      byId("flapwing-title").textContent = state.title;
      byId("flapwing-scale").textContent = state.scale;
      byId("flapwing-path-item").style.display = state.floating ? "" : "none";
    }}
    byId("flapwing-time").textContent = "t = " + t.toFixed(3) + " s";
  }}
  setInterval(update, 50);
}})();
</script>
"""


def hud_state(title: str, force_scale: float, t: float, floating: bool) -> str:
    """The JSON a live page's readout shows (see the module doc)."""
    return json.dumps({"title": str(title), "scale": scale_text(force_scale), "t": float(t),
                       "floating": bool(floating)})
