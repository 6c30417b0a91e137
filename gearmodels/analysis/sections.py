"""The ``n-p-q-...`` label of a point from its event sections (seed 001's ``n-p-q-r-s``).

``n`` is the detected period of the stroboscopic section; each further number counts one event
section's crossings over one period of the motion, ``n`` forcing periods: the last ``n`` kept
periods, which repeat for a periodic motion. What a crossing is, the model's sections say
(``gearmodels.models.base.Section``): for ``internal_multistate`` a contact that begins inside the
section's zone (an impact), so permanent drive-side contact is ``1-0-0-0-0`` (docs/models.md).
"""

from __future__ import annotations

import numpy as np

from gearmodels.analysis.classify import motion_name
from gearmodels.analysis.periodicity import DIVERGED

#: the label of a point whose stroboscopic samples repeat with no period up to the solver's limit,
#: where no classification says more (seed 001's reading)
NOT_PERIODIC_LABEL = "chaotic"
DIVERGED_LABEL = "diverged"


def section_labels(period: np.ndarray, counts: list[np.ndarray], motion: np.ndarray | None = None) -> np.ndarray:
    """Labels of points with detected ``period`` ``(L,)`` (n >= 1 periodic, else a periodicity flag)
    and per-period crossing ``counts`` ``(L, kept)`` of each section, in the label's order. A point
    without a period is labelled by its ``motion`` code where the study classified it (chaotic,
    quasi-periodic, periodic beyond max period, unresolved), else :data:`NOT_PERIODIC_LABEL`."""
    period = np.asarray(period)
    labels = np.full(period.shape, NOT_PERIODIC_LABEL, dtype=object)
    if motion is not None:
        for lane in np.flatnonzero(period == 0):
            labels[lane] = motion_name(motion[lane])
    labels[period == DIVERGED] = DIVERGED_LABEL
    for lane in np.flatnonzero(period >= 1):
        n = int(period[lane])
        per_motion = [int(round(np.sum(c[lane, -n:]))) for c in counts]
        labels[lane] = "-".join(str(v) for v in [n, *per_motion])
    return labels
