"""Parameters that change from one forcing period to the next (e.g. OGY chaos control, which
perturbs a parameter once per period), on the RK4 lane kernel.

A parameter's value holds for a whole forcing period: it is set at the period's start, from a
given schedule or by a callback that sees the state there, and the prepared lanes' constants and
tables (:func:`gearmodels.integrate.prepare_lanes`) are rebuilt for the lanes whose value changed,
through the model's own ``lane_arrays``, ``kernel_constants`` and ``kernel_tables``. The step nodes
stay those of the call, so a parameter that moves the model's switching phases is refused. Between
changes the kernel runs over as many periods at once as it can: with a schedule up to its next
change, with a callback one period at a time. The records are those one
:func:`~gearmodels.integrate.integrate_lanes` call would give with the same values: bitwise equal
where no value changes, since the state passes from one call to the next exactly.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from gearmodels.integrate import (STATUS_OK, PreparedLanes, Response, RK4Settings, advance_lanes, check_step_size,
                                  prepare_lanes, tabulate)
from gearmodels.params import Param, ParameterError

#: ``update(period, state)``: ``state`` ``(n_state, L)`` at the start of ``period`` (counted from 0,
#: transient periods included; NaN in lanes that diverged), returns ``{parameter: values (L,)}``
#: for that period on, or None to keep every value
Update = Callable[[int, np.ndarray], "dict[str, np.ndarray] | None"]


def integrate_with_updates(model, params: dict, settings: RK4Settings, initial_state, schedule=None,
                           update: Update | None = None, series_lanes=()) -> tuple[Response, dict[str, np.ndarray]]:
    """Integrate ``model`` as :func:`gearmodels.integrate.integrate_lanes` does, with scalar
    parameters set at the start of every forcing period.

    ``schedule`` maps parameters to their value per period and lane, ``(n_periods, L)`` (or
    ``(n_periods,)`` for every lane), ``n_periods = transient_periods + kept_periods``; ``update``
    (:data:`Update`) is called at the start of every period with the state there and may set other
    parameters. A value holds until it is set again; lanes that diverged keep theirs.

    Returns the response and, for every parameter scheduled or updated, the values used per period,
    ``(n_periods, L)``.
    """
    prepared = prepare_lanes(model, params, settings.steps_per_period)
    y = prepared.initial_states(initial_state)
    n_lanes, n_periods = prepared.n_lanes, settings.transient_periods + settings.kept_periods
    schedule = {name: _per_lane(model, name, rows, (n_periods, n_lanes)) for name, rows in (schedule or {}).items()}
    lanes = _Lanes(prepared, {**model.params.defaults(), **params})
    used: dict[str, np.ndarray] = {}
    out = Response.empty(model, n_lanes, settings, len(series_lanes))
    # with a schedule only, the kernel runs on to the period of its next change
    changes = sorted({0, n_periods, *(p for rows in schedule.values()
                                      for p in np.flatnonzero((rows[1:] != rows[:-1]).any(axis=1)) + 1)})
    period = 0
    while period < n_periods:
        values = {name: rows[period] for name, rows in schedule.items()}
        if update is not None:
            asked = update(period, np.where(out.status == STATUS_OK, y, np.nan)) or {}
            both = sorted(set(asked) & set(schedule))
            if both:
                raise ValueError(f"update sets {both[0]} at period {period}, which the schedule sets: "
                                 "allowed one of them")
            values.update({name: _per_lane(model, name, v, (n_lanes,)) for name, v in asked.items()})
        lanes.set(values, out.status == STATUS_OK, period)
        count = 1 if update is not None else next(p for p in changes if p > period) - period
        for name in values:
            if name not in used:
                used[name] = np.repeat(lanes.initial(name)[None, :], n_periods, axis=0)
        for name in used:
            used[name][period:period + count] = lanes.values[name]
        _advance(prepared, y, settings, out, period, count, series_lanes)
        period += count
    return out, used


def _per_lane(model, name: str, values, shape: tuple) -> np.ndarray:
    """``values`` of the scalar parameter ``name`` broadcast to ``shape`` (lanes last), each checked
    against the parameter's declaration."""
    if name not in model.params:
        raise ParameterError(f"{name} is not a parameter of model {model.name!r}: allowed "
                             + ", ".join(p.name for p in model.params))
    decl = model.params[name]
    if not isinstance(decl, Param):
        raise ParameterError(f"{name} cannot change per period: allowed a scalar parameter of model {model.name!r} "
                             f"({', '.join(p.name for p in model.params if isinstance(p, Param))})")
    values = np.asarray(values, dtype=float)
    if 0 < values.ndim < len(shape):  # one value per period for every lane
        values = values.reshape(values.shape + (1,) * (len(shape) - values.ndim))
    try:
        values = np.array(np.broadcast_to(values, shape))
    except ValueError:
        raise ParameterError(f"{name}: per-period values of shape {values.shape}, allowed {shape}") from None
    for value in np.unique(values):
        decl.check(float(value), name)
    return values


class _Lanes:
    """The parameter values in use per lane and the prepared lanes built from them."""

    def __init__(self, prepared: PreparedLanes, given: dict):
        self.prepared = prepared
        self.given = given
        self.values: dict[str, np.ndarray] = {}

    def initial(self, name: str) -> np.ndarray:
        return np.array(np.broadcast_to(np.asarray(self.given[name], dtype=float), (self.prepared.n_lanes,)))

    def set(self, values: dict[str, np.ndarray], alive: np.ndarray, period: int) -> None:
        """Apply ``values`` in the lanes ``alive`` where they differ from the values in use, and
        rebuild those lanes' constants and tables."""
        current = {name: self.values.get(name, self.initial(name)) for name in values}
        new = {name: np.where(alive, v, current[name]) for name, v in values.items()}
        changed = np.zeros(self.prepared.n_lanes, dtype=bool)
        for name, v in new.items():
            changed |= (v != current[name]) & ~(np.isnan(v) & np.isnan(current[name]))
        if changed.any():
            self._rebuild({**self.given, **self.values, **new}, new, changed, period)
        self.values.update(new)

    def _rebuild(self, merged: dict, new: dict, changed: np.ndarray, period: int) -> None:
        model = self.prepared.model
        lanes = model.lane_arrays(merged)
        for c in self.prepared.chunks:
            local = np.flatnonzero(changed[c.start:c.stop])
            if local.size == 0:
                continue
            pick = c.start + local
            before = {k: v[..., pick] for k, v in self.prepared.lanes.items()}
            after = {k: v[..., pick] for k, v in lanes.items()}
            if not _same_phases(model, before, after):
                self._refuse_moving({**self.given, **self.values}, new, pick, period)
            check_step_size(model, after, self.prepared.steps_per_period)
            constants, tables, dt = tabulate(model, after, c.nodes[:, local])
            c.constants[:, local], c.tables[..., local], c.dt[:, local] = constants, tables, dt
        self.prepared.lanes = lanes

    def _refuse_moving(self, old: dict, new: dict, pick: np.ndarray, period: int) -> None:
        """Refuse the first of the ``new`` values that moves the switching phases, naming it."""
        model = self.prepared.model
        before = {k: v[..., pick] for k, v in self.prepared.lanes.items()}
        name = next((name for name, v in new.items()
                     if not _same_phases(model, before, {k: a[..., pick] for k, a in
                                                         model.lane_arrays({**old, name: v}).items()})),
                    " and ".join(new))
        raise ParameterError(f"{name} cannot change between periods (at period {period}): it moves the switching "
                             f"phases of model {model.name!r}, on which the step nodes of a call are fixed", name)


def _same_phases(model, before: dict, after: dict) -> bool:
    a, b = model.switching_phases(before), model.switching_phases(after)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _advance(prepared: PreparedLanes, y: np.ndarray, settings: RK4Settings, out: Response, first: int, count: int,
             series_lanes) -> None:
    """Periods ``first`` to ``first + count`` (transient ones included) in one kernel call, their
    records written into ``out`` where one call over every period would have put them."""
    n_transient = max(0, min(settings.transient_periods - first, count))
    n_kept = count - n_transient
    part = advance_lanes(prepared, y, replace(settings, transient_periods=n_transient, kept_periods=n_kept),
                         series_lanes, out.status)
    if n_kept == 0:
        return
    kept = slice(first + n_transient - settings.transient_periods, first + count - settings.transient_periods)
    out.poincare[:, kept] = part.poincare
    out.scalar_records[:, kept] = part.scalar_records
    out.peak_records[:, kept] = part.peak_records
    n = settings.steps_per_period
    out.series[:, kept.start * n:kept.stop * n] = part.series


__all__ = ["Update", "integrate_with_updates"]
