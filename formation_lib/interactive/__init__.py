"""The interactive layer: what a reader moves and sees in Jupyter and in the book.

* :mod:`~formation_lib.interactive.params` -- the UI-free parameter model (the
  controls of a scenario, their ranges and labels, how a value changes the
  scenario); the ipywidgets panels and the static book's live panels both read it;
* :mod:`~formation_lib.interactive.panel` -- the ipywidgets control panel;
* :mod:`~formation_lib.interactive.live_figure` -- one figure redrawn in place;
* :mod:`~formation_lib.interactive.animation` -- kernel-free animations (jshtml);
* :mod:`~formation_lib.interactive.display` -- formatting and reporting helpers the
  notebooks share.

``ipywidgets`` is imported only when a widget is built, so the parameter model and
the display helpers work without it.

Chapter code is not API: the drive and geometry widgets of chapters 1-2 live in the
private ``_widgets_internal``, which those notebooks import by its full name.
"""

from . import animation, display, live_figure, panel, params
from .animation import *  # noqa: F403
from .display import *  # noqa: F403
from .live_figure import *  # noqa: F403
from .panel import *  # noqa: F403
from .params import *  # noqa: F403

__all__ = [*params.__all__, *panel.__all__, *display.__all__, *live_figure.__all__,
           *animation.__all__]
