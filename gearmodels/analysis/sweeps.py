"""Sweeps along lines of points: fresh or continued initial states.

A continued sweep integrates the points of a line (e.g. increasing frequency) one after another,
each starting from the state the previous point ended in, which follows an attractor as a
parameter changes and shows jumps and hysteresis when the sweep is repeated in the opposite
direction. Many lines advance together: at every step the kernel integrates one point of each
line, so the lanes of a call are the lines (the other axes of a grid). A fresh sweep is the one-step
case, so both go through :func:`integrate_lines`.

Every point starts at tau = 0 and ends after a whole number of forcing periods, at mesh phase 0,
so the final state is the last stroboscopic sample and is a valid initial state at phase 0 of the
next point, whatever its frequency.
"""

from __future__ import annotations

import numpy as np

from gearmodels.integrate import STATUS_OK, Response, RK4Settings, integrate_lanes


def integrate_lines(model, params: dict, settings: RK4Settings, initial_state: np.ndarray, order: np.ndarray,
                    series_lanes=(), integrate=integrate_lanes) -> Response:
    """Integrate every lane of ``params``, line by line in the order ``order`` gives.

    ``order`` is ``(steps, lines)``: ``order[k, j]`` is the lane that line ``j`` integrates at step
    ``k``, from the final state of lane ``order[k - 1, j]`` (step 0 and the lane after a diverged
    one: from that lane's own ``initial_state``, ``(n_state,)`` or ``(n_state, L)``). Every lane
    appears once. ``params`` and ``series_lanes`` are as for :func:`integrate_lanes`; the returned
    records are per lane, as if the lanes had been integrated in one call. ``integrate`` is the
    solver's :func:`~gearmodels.integrate.integrate_lanes` (``gearmodels.solvers``).
    """
    n_state = len(model.states)
    initial = np.asarray(initial_state, dtype=float).reshape(n_state, -1)
    params = model.with_lanes(params, initial.shape[1]) if initial.shape[1] > 1 else params
    n_lanes = model.lane_arrays(params)[model.frequency].shape[0]
    initial = np.broadcast_to(initial, (n_state, n_lanes))
    order = np.asarray(order, dtype=np.int64)
    if order.ndim != 2 or np.sort(order, axis=None).tolist() != list(range(n_lanes)):
        raise ValueError(f"order must be (steps, lines) holding every lane 0..{n_lanes - 1} once")
    if order.shape[0] == 1:
        return integrate(model, params, settings, initial, series_lanes)
    out = Response.empty(model, n_lanes, settings, len(series_lanes))
    slot_of_lane = {int(lane): slot for slot, lane in enumerate(series_lanes)}
    state = initial[:, order[0]]
    for k, step in enumerate(order):
        picked = {name: v[step] if isinstance(v, np.ndarray) else v for name, v in params.items()}
        here = [j for j, lane in enumerate(step) if int(lane) in slot_of_lane]
        part = integrate(model, picked, settings, state, series_lanes=here)
        out.take(step, part)
        for i, j in enumerate(here):
            out.series[slot_of_lane[int(step[j])]] = part.series[i]
        if k + 1 < len(order):
            # a diverged lane has no state to carry: its line starts afresh
            state = np.where(part.status == STATUS_OK, part.poincare[:, -1, :].T, initial[:, order[k + 1]])
    return out
