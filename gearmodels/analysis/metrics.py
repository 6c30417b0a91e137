"""Contact metrics of every grid point: dynamic load, disengagement and tooth impacts, per contact.

They are reduced here, in NumPy, from the per-period records the kernels accumulate over the kept
periods for every :class:`~gearmodels.models.base.Contact` of a model (``Contact.records``: force
extremes, the fractions of the period in drive-side and back-side contact, onsets and the largest
impact velocity per flank); no time series is stored.

* ``dlc``, the dynamic load coefficient: the largest ``|force|`` over the kept periods divided by
  ``|static_force|``. Seed 002's Key Formulas print ``DLC = max|k_m f(x, b) + xi x'| / F_m``, but its
  own equation of motion damps with ``2 xi x'``; the force used is the model's contact force (for
  ``sdof`` ``k(tau) f(x, b(tau)) + 2 xi x'``), so the factor 2 is kept: the DLC measures the force
  the teeth carry in the model being integrated, the force whose mean is ``F_m``.
* ``dc1``, the disengagement duty cycle: the fraction of the kept time in neither drive-side nor
  back-side contact, ``1 - mean(drive_fraction + back_fraction)``, clipped to [0, 1].
* ``tsi``, the tooth-surface-impact class (:data:`TSI_CODES`): 2 when any kept period has back-side
  contact, else 1 when the contact separates (``dc1 > 0``), else 0.

Every metric of a lane whose records are not finite (a diverged lane) is NaN, ``tsi`` -1.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: tooth-surface-impact classes, by code
TSI_CODES = {0: "no_separation", 1: "drive_side_impacts", 2: "double_sided_impacts"}
#: ``tsi`` of a lane whose records are not finite
TSI_UNKNOWN = -1


class MetricVariable(NamedTuple):
    long_name: str
    units: str
    per_period: bool  # (L, kept, n_contacts) rather than (L, n_contacts)


#: every array :func:`contact_metrics` returns, by name (the models' forces and states are
#: dimensionless, hence units "1")
METRIC_VARIABLES = {
    "dlc": MetricVariable("dynamic load coefficient: largest |contact force| over the kept periods / |static force|",
                          "1", False),
    "dc1": MetricVariable("disengagement duty cycle: fraction of the kept time with the contact apart", "1", False),
    "tsi": MetricVariable("tooth-surface-impact class", "1", False),
    "drive_onsets": MetricVariable("drive-side contact onsets per kept period (mean)", "1", False),
    "back_onsets": MetricVariable("back-side contact onsets per kept period (mean)", "1", False),
    "drive_impact_velocity": MetricVariable(
        "largest drive-side impact velocity (gap rate at a contact onset) over the kept periods, 0 without impact",
        "1", False),
    "back_impact_velocity": MetricVariable(
        "largest back-side impact velocity (gap rate at a contact onset) over the kept periods, 0 without impact",
        "1", False),
    "static_force": MetricVariable("static (mean) contact force, the denominator of dlc", "1", False),
    "force_max": MetricVariable("per-period maximum of the contact force", "1", True),
    "force_min": MetricVariable("per-period minimum of the contact force", "1", True),
}


def contact_metrics(model, records: dict[str, np.ndarray], lanes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The metrics of :data:`METRIC_VARIABLES` of every contact of ``model`` from ``records`` (name ->
    ``(L, kept)``, as ``Response.records`` with metrics on) and ``lanes`` (``model.lane_arrays``):
    ``(L, n_contacts)`` per point, ``(L, kept, n_contacts)`` per period, contacts in ``model.contacts`` order."""
    per_contact = [_one_contact(contact, records, lanes) for contact in model.contacts]
    return {name: np.stack([metrics[name] for metrics in per_contact], axis=-1) for name in METRIC_VARIABLES}


def _one_contact(contact, records: dict[str, np.ndarray], lanes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    own = {record.name.removeprefix(f"{contact.name}_"): records[record.name] for record in contact.records()}
    n_lanes = own["force_max"].shape[0]
    finite = np.all([np.isfinite(values).all(axis=1) for values in own.values()], axis=0)
    static = np.broadcast_to(np.asarray(contact.static_force(lanes), dtype=float), (n_lanes,))
    peak = np.maximum(np.abs(own["force_max"]), np.abs(own["force_min"])).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        dlc = np.where(static != 0.0, peak / np.abs(static), np.nan)
    dc1 = np.clip(1.0 - (own["drive_fraction"] + own["back_fraction"]).mean(axis=1), 0.0, 1.0)
    back_contact = ((own["back_fraction"] > 0.0) | (own["back_onsets"] > 0.0)).any(axis=1)
    tsi = np.where(back_contact, 2, np.where(dc1 > 0.0, 1, 0)).astype(np.int8)

    def lane_ok(values):
        return np.where(finite, values, np.nan)

    return {
        "dlc": lane_ok(dlc), "dc1": lane_ok(dc1), "tsi": np.where(finite, tsi, TSI_UNKNOWN).astype(np.int8),
        "drive_onsets": lane_ok(own["drive_onsets"].mean(axis=1)),
        "back_onsets": lane_ok(own["back_onsets"].mean(axis=1)),
        "drive_impact_velocity": lane_ok(own["drive_impact_velocity"].max(axis=1)),
        "back_impact_velocity": lane_ok(own["back_impact_velocity"].max(axis=1)),
        "static_force": static.copy(),
        "force_max": own["force_max"], "force_min": own["force_min"],
    }
