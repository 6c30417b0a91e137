"""Figures drawn from a study's store, one module per family: ``bifurcation`` (the streamed
bifurcation diagrams and the Lyapunov exponent under them), ``maps`` (period / motion and
intensity maps), ``series`` (time series, phase portraits, spectra, Poincare maps, cycle
curves), ``basins``, ``metrics`` (the contact metrics under the bifurcation diagrams and the TSI
map), ``sections`` (seed 001's event sections), ``continuation`` (the continued branches over the
brute-force diagram); ``panels`` holds what they share, ``tiles`` draws many-panel figures panel
by panel, and ``stage`` draws them all (:func:`make_figures`). The tables are ``pipeline.tables``'.
"""

import matplotlib

matplotlib.use("Agg")  # before any family imports pyplot: drawing needs no display

from pipeline.figures.basins import basins_outputs  # noqa: E402
from pipeline.figures.continuation import continuation_figure  # noqa: E402
from pipeline.figures.stage import figure_processes, make_figures  # noqa: E402

__all__ = ["make_figures", "figure_processes", "basins_outputs", "continuation_figure"]
