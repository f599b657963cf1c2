"""The thesis layer: chapter 4 of the thesis as data, recomputed, and examined.

One public face over its modules (every name below is importable from
``formation_lib.thesis``):

* :mod:`~formation_lib.thesis.data` -- the thesis' figures, captions and printed tables
  (typed from the thesis, never produced by us);
* :mod:`~formation_lib.thesis.figures` -- each thesis figure drawn from a simulation;
* :mod:`~formation_lib.thesis.tables` -- Tables 4.1-4.5 recomputed beside the printed numbers;
* :mod:`~formation_lib.thesis.forensics` -- what the printed numbers say about the runs;
* :mod:`~formation_lib.thesis.variants` -- other readings of what the thesis ran, scored;
* :mod:`~formation_lib.thesis.claims` -- the thesis' qualitative claims as checks that can fail;
* :mod:`~formation_lib.thesis.discussion` -- the discussion pages' verdicts and figures;
* :mod:`~formation_lib.thesis.report` -- the claims of 4.2-4.4 as data, and number formats;
* :mod:`~formation_lib.thesis.reproduce` -- every figure and table into one folder.

This layer imports the simulation core and never the interactive or studies layers.
"""

from . import claims, data, discussion, figures, forensics, report, reproduce, tables, variants
from .claims import *  # noqa: F403
from .data import *  # noqa: F403
from .discussion import *  # noqa: F403
from .figures import *  # noqa: F403
from .forensics import *  # noqa: F403
from .report import *  # noqa: F403
from .tables import *  # noqa: F403
from .variants import *  # noqa: F403

__all__ = [*data.__all__, *figures.__all__, *tables.__all__, *forensics.__all__,
           *variants.__all__, *claims.__all__, *discussion.__all__, *report.__all__, "reproduce"]
