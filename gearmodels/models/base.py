"""The one interface every gear model implements.

A model is a plain description: its states, its parameters (defaults and ranges), the compiled
right-hand side (through its kernel), three NumPy functions that prepare the kernel's inputs
from per-lane parameter arrays and the outputs (e.g. the dynamic mesh force) it derives from a
state. Everything downstream (integrator, pipeline, store, figures) works from this description
alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from gearmodels.params import Choice, Harmonics, Param, ParameterError, ParamSet, State


#: length (cycles) of the step that :func:`coefficients_at` reads the tables inside of
_AFTER_SWITCH = 1e-9


@dataclass(frozen=True)
class Output:
    """A quantity a model derives from its state and coefficients at any instant."""

    name: str
    long_name: str
    units: str = "1"


def coefficients_at(tables: Callable, lanes: dict, phase: np.ndarray) -> np.ndarray:
    """A model's time-varying table at ``phase`` (cycles, shape ``(..., L)``), ``(n_tv, *phase.shape)``.

    Read as the first stage of a short step starting at ``phase``: a wave that is piecewise
    constant in time takes its value after a switch at ``phase``, as the integrator's next step does.
    """
    start = phase.reshape(-1, phase.shape[-1])
    end = start + _AFTER_SWITCH
    stages = np.stack([start, 0.5 * (start + end), end], axis=1)
    first_stage = tables(lanes, stages, start, end)[:, 0]  # (M, n_tv, L)
    return np.moveaxis(first_stage, 1, 0).reshape((-1,) + phase.shape)


@dataclass(frozen=True)
class Model:
    """A gear model as the integrator and the pipeline see it.

    * ``kernel``: the compiled RK4 lane kernel (see ``gearmodels.integrate.build_kernel``).
    * ``switching_phases(lanes) -> (S, L)``: phases (cycles) where a time-varying coefficient
      jumps, NaN-padded; step nodes are placed on them.
    * ``tables(lanes, stages, start, end) -> (M, 3, n_tv, L)``: time-varying coefficients at the
      three RK4 stage phases of every step (``stages`` is ``(M, 3, L)``; ``start``/``end`` bound
      each step, for piecewise-constant waves that must be read inside the step).
    * ``constants(lanes) -> (n_p, L)``: the constant parameters the right-hand side reads.
    * ``cross_check(lanes)``: raises ParameterError for inconsistent combinations.
    * ``derive(lanes)``: fills derived parameters (e.g. the mean load from a force ratio).
    * ``fastest_rate(lanes)``: required; per lane, an upper bound of the largest ``|lambda|`` (per
      unit of dimensionless time) of the model's Jacobian over every state (each side of every
      contact) and the whole mesh cycle (stiffness, damping and any other time-varying
      coefficient at its worst), so that a step beyond RK4's stability or accuracy limit is
      refused before any work (``gearmodels.integrate.steps_needed``).
    * ``cycle_curves(lanes, phase)``: optional; the model's time-varying coefficients over one mesh
      cycle for figures, ``{panel title: {line label: values (n_phase, L)}}`` at ``phase`` (cycles).
    * ``outputs``: the quantities ``output_values(lanes, y, phase) -> {name: array of phase.shape}``
      returns, the first one the dynamic mesh force. ``y`` is ``(n_state, *phase.shape)``, lanes on
      the last axis, and ``phase`` the mesh-cycle phase (cycles) of every sample; evaluated in NumPy
      from the model's own coefficients (see :func:`coefficients_at`), after a switch at ``phase``.
    * ``jacobian(y, p, c) -> tuple``: optional numba function (arguments as ``rhs``), the
      ``n_state * n_state`` entries ``d rhs_i / d y_j`` row-major; at a kink of the backlash
      function the one-sided value of the side the state is on (strict ``x > b``, ``x < -b``).
    * ``switching(y, p, c) -> tuple``: optional numba function (arguments as ``rhs``), the
      state-dependent switching functions ``g_k(y, tau)`` whose zero sets are where the vector
      field or its Jacobian is non-smooth (e.g. ``x - b(tau)``, ``x + b(tau)``); event-located
      integration (``gearmodels.analysis.orbits``) stops on them. Time-only switches are ``switching_phases``.
    * ``field_jumps``: True when the vector field itself jumps on a switching surface (contact-only
      damping), so the variational equations need saltation matrices there.
    """

    name: str
    description: str
    source: str
    states: tuple[State, ...]
    params: ParamSet
    kernel: Callable
    switching_phases: Callable
    tables: Callable
    constants: Callable
    fastest_rate: Callable | None = None
    frequency: str = "Omega"
    observable: int = 0
    rate: int = 1
    cross_check: Callable = lambda lanes: None
    derive: Callable = lambda lanes: lanes
    cycle_curves: Callable | None = None
    outputs: tuple[Output, ...] = ()
    output_values: Callable | None = None
    jacobian: Callable | None = None
    switching: Callable | None = None
    field_jumps: bool = False

    def __post_init__(self):
        # every step is checked against the model's fastest mode: a model cannot opt out
        if not callable(self.fastest_rate):
            raise TypeError(f"model {self.name!r} does not declare fastest_rate(lanes): every model must "
                            "bound the largest |lambda| of its Jacobian (gearmodels.models.base.Model)")

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    def validate(self, values: dict[str, Any], prefix: str = "model.params") -> dict[str, Any]:
        """Check every given value against its declaration; unknown names are refused."""
        checked = {}
        for key, value in values.items():
            if key not in self.params:
                known = ", ".join(p.name for p in self.params)
                raise ParameterError(f"{prefix}.{key} is not a parameter of model {self.name!r}: allowed {known}")
            checked[key] = self.params[key].check(value, f"{prefix}.{key}")
        return checked

    def with_lanes(self, params: dict[str, Any], n_lanes: int) -> dict[str, Any]:
        """``params`` with the frequency given per lane when no parameter varies between the
        ``n_lanes`` lanes (lanes that differ in their initial state only, e.g. basins)."""
        frequency = self.lane_arrays(params)[self.frequency]
        if frequency.shape[0] == n_lanes:
            return params
        return {**params, self.frequency: np.repeat(frequency, n_lanes)}

    def lane_arrays(self, values: dict[str, Any]) -> dict[str, np.ndarray]:
        """Broadcast parameter values to per-lane arrays and derive dependent parameters.

        A NumPy array value is per lane; anything else is shared by all lanes. Scalars become
        float arrays ``(L,)``, choices string arrays ``(L,)``, harmonics zero-padded ``(R, L)``.
        """
        merged = {**self.params.defaults(), **values}
        sizes = {np.shape(v)[0] for v in merged.values() if isinstance(v, np.ndarray)}
        if len(sizes) > 1:
            raise ValueError(f"per-lane parameter arrays differ in length: {sorted(sizes)}")
        n_lanes = sizes.pop() if sizes else 1
        lanes = {}
        for decl in self.params:
            value = merged[decl.name]
            per_lane = isinstance(value, np.ndarray)
            if isinstance(decl, Harmonics) and per_lane:
                arr = np.zeros((max(len(r) for r in value), n_lanes))
                for lane, row in enumerate(value):
                    arr[: len(row), lane] = row
            elif isinstance(decl, Harmonics):
                arr = np.repeat(np.asarray(value, dtype=float).reshape(-1, 1), n_lanes, axis=1)
            elif isinstance(decl, Choice):
                arr = np.asarray(value, dtype=object) if per_lane else np.full(n_lanes, value, dtype=object)
            else:
                arr = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n_lanes,)))
            lanes[decl.name] = arr
        lanes = self.derive(lanes)
        self.cross_check(lanes)
        return lanes


def oscillator_rate(stiffness, damping):
    """Largest ``|lambda|`` of ``lambda^2 + d lambda + s = 0`` (the oscillator ``x'' + d x' + s x = 0``)
    for stiffness ``s >= 0`` and damping ``d >= 0``: ``sqrt(s)`` when underdamped, else the faster
    real root (``d`` at ``s = 0``).

    For a fixed ``d`` it falls with ``s`` while overdamped and rises while underdamped, so over an
    interval of stiffness its maximum is at one of the ends.
    """
    half = 0.5 * np.asarray(damping, dtype=float)
    stiffness = np.maximum(np.asarray(stiffness, dtype=float), 0.0)
    excess = half**2 - stiffness
    return np.where(excess > 0.0, half + np.sqrt(np.maximum(excess, 0.0)), np.sqrt(stiffness))


def distinct_lanes(table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct columns of ``table`` ``(n, L)``: the lane of each one's first occurrence, and
    per lane the number of its distinct column (``np.unique(table, axis=1)``, but much faster)."""
    code = np.zeros(table.shape[1], dtype=np.int64)
    for row in table:
        _, inverse = np.unique(row, return_inverse=True)
        # renumbered after each row, so the combined code stays below the number of lanes squared
        _, code = np.unique(code * (inverse.max() + 1) + inverse.ravel(), return_inverse=True)
    return np.unique(code, return_index=True)[1], code.ravel()


def scalar(name, default, long_name, units="1", **bounds) -> Param:
    """Shorthand for a scalar parameter declaration."""
    return Param(name=name, default=default, long_name=long_name, units=units, **bounds)


__all__ = ["Model", "Output", "coefficients_at", "distinct_lanes", "oscillator_rate", "scalar", "Param", "Choice",
           "Harmonics", "State", "ParamSet", "ParameterError"]
