"""The n-p-q-... label of a point from its event sections (seed 001's n-p-q-r-s)."""

import numpy as np

from gearmodels.analysis.classify import CHAOTIC, LONG_PERIODIC, PERIODIC, UNRESOLVED
from gearmodels.analysis.periodicity import DIVERGED
from gearmodels.analysis.sections import section_labels


def test_labels_count_each_sections_crossings_over_one_period_of_the_motion():
    # kept periods' crossings per section: the last n of a period-n motion are one period of it
    p = np.array([[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, 2, 0], [3, 0, 1, 2]])
    r = np.array([[1, 1, 1, 1], [0, 1, 0, 1], [1, 1, 1, 1], [0, 0, 0, 0]])
    period = np.array([1, 2, 0, DIVERGED])
    assert list(section_labels(period, [p, r])) == ["1-0-1", "2-1-1", "chaotic", "diverged"]
    # the same motion counted from an earlier start of its cycle has the same label
    assert section_labels(np.array([2]), [p[1:2, :3], r[1:2, :3]])[0] == "2-1-1"


def test_a_classified_point_without_a_period_is_labelled_by_its_motion():
    period = np.array([0, 0, 0, 1])
    counts = [np.zeros((4, 8), dtype=int)]
    motion = np.array([CHAOTIC, LONG_PERIODIC, UNRESOLVED, PERIODIC])
    assert list(section_labels(period, counts, motion)) == ["chaotic", "periodic beyond max period", "unresolved",
                                                           "1-0"]
