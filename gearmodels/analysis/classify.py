"""Motion classification of grid points: period-n, quasi-periodic, chaotic, diverged.

Three indicators, computed independently, decide together (rule: :func:`classify_motion`,
documented in docs/models.md, "Motion classification"):

* the period of the stroboscopic (Poincare) samples (:func:`gearmodels.analysis.periodicity.detect_period`);
* the largest Lyapunov exponent ``lambda_1`` per unit of dimensionless time
  (:func:`gearmodels.analysis.lyapunov.lyapunov_spectrum`);
* the 0-1 test for chaos (Gottwald & Melbourne, Proc. R. Soc. A 460 (2004) 603; SIAM J. Appl.
  Dyn. Syst. 8 (2009) 129), correlation method, on the stroboscopic samples of the observable:
  ``K`` near 0 for regular motion (periodic or quasi-periodic), near 1 for chaos.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from gearmodels.analysis.periodicity import DIVERGED as PERIOD_DIVERGED
from gearmodels.analysis.periodicity import detect_period

#: motion codes (CF flag values of the stored ``motion`` variable)
NOT_COMPUTED = -2
DIVERGED = -1
UNRESOLVED = 0
PERIODIC = 1
LONG_PERIODIC = 2
QUASI_PERIODIC = 3
CHAOTIC = 4
MOTION_CODES = {NOT_COMPUTED: "not_computed", DIVERGED: "diverged", UNRESOLVED: "unresolved",
                PERIODIC: "periodic", LONG_PERIODIC: "periodic_beyond_max_period",
                QUASI_PERIODIC: "quasi_periodic", CHAOTIC: "chaotic"}

def motion_name(code: int) -> str:
    """A motion code as tables and labels print it: ``MOTION_CODES`` with spaces."""
    return MOTION_CODES[int(code)].replace("_", " ")


#: the 0-1 test needs this many samples to tell quasi-periodic from chaotic motion
MIN_SAMPLES = 1000


@dataclass(frozen=True)
class MotionRule:
    """Thresholds of :func:`classify_motion`.

    ``lyapunov_tol`` (per unit of dimensionless time) separates positive, zero and negative
    ``lambda_1``; ``k_threshold`` splits the 0-1 test's ``K``; ``n_c`` random frequencies ``c`` in
    (pi/5, 4 pi/5), drawn from ``seed`` (the same for every lane and chunk), give the median ``K``.
    """

    lyapunov_tol: float = 2e-3
    k_threshold: float = 0.5
    n_c: int = 32
    seed: int = 0
    #: relative tolerance (of the per-period swing) at which the last quarter of the samples is
    #: checked for a period: a slowly converging periodic orbit has one, a torus does not
    coarse_rtol: float = 1e-3


def zero_one_frequencies(rule: MotionRule) -> np.ndarray:
    """The test frequencies ``c``: uniform in (pi/5, 4 pi/5), away from the resonances at 0 and pi."""
    return np.random.default_rng(rule.seed).uniform(np.pi / 5, 4 * np.pi / 5, rule.n_c)


# reassociation lets LLVM vectorise the displacement sums (their rounding differs in the last bits)
@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _zero_one_kernel(phi, c, out):
    """``K_c`` for every lane (row of ``phi``) and test frequency, into ``out (L, n_c)``."""
    n_lanes, total = phi.shape
    n_cut = total // 10
    # every M_c(n), n <= n_cut, averages the same J displacements (GM 2009: data up to N + n_cut)
    span = total - n_cut
    xi = np.arange(1, n_cut + 1).astype(np.float64)
    xi_dev = xi - xi.mean()
    xi_norm = np.sqrt((xi_dev * xi_dev).sum())
    # the phases j c, shared by every lane
    cos_jc = np.empty((c.shape[0], total))
    sin_jc = np.empty((c.shape[0], total))
    for ic in range(c.shape[0]):
        for j in range(total):
            cos_jc[ic, j] = np.cos((j + 1) * c[ic])
            sin_jc[ic, j] = np.sin((j + 1) * c[ic])
    p = np.empty(total)
    q = np.empty(total)
    d = np.empty(n_cut)
    for lane in range(n_lanes):
        mean = phi[lane].mean()
        for ic in range(c.shape[0]):
            cc = c[ic]
            sp = 0.0
            sq = 0.0
            for j in range(total):
                sp += phi[lane, j] * cos_jc[ic, j]
                sq += phi[lane, j] * sin_jc[ic, j]
                p[j] = sp
                q[j] = sq
            for n in range(1, n_cut + 1):
                acc = 0.0
                for j in range(span):
                    dp = p[j + n] - p[j]
                    dq = q[j + n] - q[j]
                    acc += dp * dp + dq * dq
                # the bounded oscillating term of a nonzero mean, subtracted (modified M_c)
                d[n - 1] = acc / span - mean * mean * (1.0 - np.cos(n * cc)) / (1.0 - np.cos(cc))
            d_dev = d - d.mean()
            d_norm = np.sqrt((d_dev * d_dev).sum())
            # a constant D_c (no growth, e.g. a constant observable) is regular: K_c = 0
            out[lane, ic] = (xi_dev * d_dev).sum() / (xi_norm * d_norm) if d_norm > 0.0 else 0.0


def zero_one_test(samples: np.ndarray, rule: MotionRule = MotionRule()) -> np.ndarray:
    """The 0-1 test's ``K`` (median over the test frequencies) per lane of ``samples (L, N)``.

    ``samples`` are stroboscopic samples of one observable, one per forcing period; NaN where a
    lane has a non-finite sample. Needs ``N >= 100`` (``n_cut = N / 10`` displacements).
    """
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 2 or samples.shape[1] < 100:
        raise ValueError(f"the 0-1 test needs (lanes, samples) with at least 100 samples, got {samples.shape}")
    finite = np.isfinite(samples).all(axis=1)
    k_c = np.zeros((int(finite.sum()), rule.n_c))
    _zero_one_kernel(np.ascontiguousarray(samples[finite]), zero_one_frequencies(rule), k_c)
    k = np.full(samples.shape[0], np.nan)
    k[finite] = np.median(k_c, axis=1)
    return k


def classify_motion(period: np.ndarray, largest_exponent: np.ndarray, k: np.ndarray,
                    rule: MotionRule = MotionRule(), coarse_period: np.ndarray | None = None) -> np.ndarray:
    """Motion code per lane (int8, :data:`MOTION_CODES`) from the detected period, ``lambda_1``
    (per unit of dimensionless time) and the 0-1 test's ``K``.

    * diverged: the period detection says so (non-finite samples or a diverged lane);
    * periodic: a period ``n >= 1`` was detected (the Poincare samples repeat to tolerance);
    * otherwise, with ``tol = rule.lyapunov_tol`` and ``K* = rule.k_threshold``:

      - chaotic: ``lambda_1 > tol`` and ``K > K*`` (both indicators agree);
      - quasi-periodic: ``|lambda_1| <= tol`` and ``K <= K*`` (regular, on a torus) and no
        ``coarse_period`` (the last samples do not settle on at most ``max_period`` points);
      - periodic beyond max_period: ``K <= K*`` and either ``lambda_1 < -tol``, or
        ``lambda_1 <= tol`` with a ``coarse_period`` (a stable orbit whose period exceeds ``max_period``, or one that
        converges too slowly, near a bifurcation, to repeat to the fine tolerance);
      - unresolved: the indicators disagree (``lambda_1 > tol`` with ``K <= K*``, or ``K > K*``
        with ``lambda_1 <= tol``) or one is missing (NaN).
    """
    lam = np.asarray(largest_exponent, dtype=float)
    k = np.asarray(k, dtype=float)
    period = np.asarray(period)
    tol, kt = rule.lyapunov_tol, rule.k_threshold
    regular = k <= kt
    motion = np.full(period.shape, UNRESOLVED, dtype=np.int8)
    motion[(lam > tol) & (k > kt)] = CHAOTIC
    coarse = np.zeros(period.shape, dtype=bool) if coarse_period is None else np.asarray(coarse_period) >= 1
    motion[(np.abs(lam) <= tol) & regular & ~coarse] = QUASI_PERIODIC
    motion[((lam < -tol) | ((lam <= tol) & coarse)) & regular] = LONG_PERIODIC
    motion[period >= 1] = PERIODIC
    motion[period == PERIOD_DIVERGED] = DIVERGED
    return motion


def classify_lanes(poincare_x: np.ndarray, x_max: np.ndarray, x_min: np.ndarray, period: np.ndarray,
                   largest_exponent: np.ndarray, max_period: int,
                   rule: MotionRule = MotionRule()) -> tuple[np.ndarray, np.ndarray]:
    """``(motion, K)`` per lane: the 0-1 test on the lanes without a detected period (the others
    keep ``K = NaN``: their samples already repeat), the coarse period check of their last
    quarter and :func:`classify_motion`.

    ``poincare_x (L, N)`` holds the observable's stroboscopic samples, ``x_max``/``x_min`` its
    per-period extremes (the scale of the tolerances); with no detected period
    ``N >= MIN_SAMPLES`` is required.
    """
    undecided = np.asarray(period) == 0
    k = np.full(undecided.shape, np.nan)
    coarse = np.zeros(undecided.shape, dtype=np.int16)
    if undecided.any():
        if poincare_x.shape[1] < MIN_SAMPLES:
            raise ValueError(f"classifying non-periodic motion needs at least {MIN_SAMPLES} samples per lane, "
                             f"got {poincare_x.shape[1]}")
        k[undecided] = zero_one_test(poincare_x[undecided], rule)
        last = slice(-poincare_x.shape[1] // 4, None)
        # the quarter holds N/4 periods: detect_period needs two repeats of the longest period
        coarse_max = min(max_period, poincare_x.shape[1] // 8)
        coarse[undecided] = detect_period(poincare_x[undecided, last], x_max[undecided, last],
                                          x_min[undecided, last], coarse_max, rtol=rule.coarse_rtol, atol=0.0)
    return classify_motion(period, largest_exponent, k, rule, coarse), k
