"""The one place that compiles a model's kernels: the RK4 lane kernel, the tangent lane kernel and
the event-located orbit integrator's steps.

numba neither inlines nor caches a right-hand side passed as an argument, nor caches closures over
jitted functions (numba issue #6264), so each kernel body (plain Python functions in
:mod:`~gearmodels.kernels.rk4`, :mod:`~gearmodels.kernels.tangent`,
:mod:`~gearmodels.kernels.saltation`, :mod:`~gearmodels.kernels.orbit`) is compiled per model as a
copy whose globals are one namespace holding the model's ``rhs``, ``jacobian`` and ``switching``,
its sizes as compile-time constants, and the size-dependent helpers that
:mod:`~gearmodels.kernels.unrolled` generates. numba then inlines the model's functions into the
loops and caches every copy on disk under its own name.

One cache-invalidation rule: a copy's name carries a hash of every source file of ``gearmodels``
and of the model's own module, so an edit of any of them compiles afresh (numba itself only
watches the file a function is defined in).
"""

from __future__ import annotations

import hashlib
import sys
import types
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numba
import numpy as np

from gearmodels.kernels import crossing, newmark, orbit, records, rk4, saltation, tangent, unrolled

_BODIES = (rk4, crossing, newmark, saltation, tangent, orbit)
#: the bodies that call the records pass: compiled once per record plan
_RECORDING = (rk4, newmark)

#: relative step of the finite-difference Jacobian: the cube root of the machine epsilon balances
#: the truncation error of a central difference against rounding
FD_STEP = float(np.finfo(float).eps ** (1.0 / 3.0))

_inline = numba.njit(nogil=True, inline="always")
#: the finite-difference Jacobian is called, not inlined: 2 n_state + 1 right-hand sides at each of
#: the tangent kernel's four stages would make the kernel's code, and its compile time, grow as n^2
#: (189 s for multi_clearance's 6 states inlined)
_called = numba.njit(nogil=True, error_model="numpy")


@_inline
def _same_sides(g, g0):
    # every switching function on the same side at the two states
    same = True
    for k in range(len(g)):
        if (g[k] > 0.0) != (g0[k] > 0.0):
            same = False
    return same


@_inline
def _difference_weights(up_same, down_same):
    # weights of f(y + d) and f(y - d): central, else one-sided towards the state's own side
    if up_same == down_same:
        return 0.5, 0.5
    return (1.0, 0.0) if up_same else (0.0, 1.0)


@numba.njit(cache=True, nogil=True, inline="always")
def no_switching(y, p, c):
    """The switching functions of a smooth model: one constant that never changes sign."""
    return (1.0,)


@numba.njit(cache=True, nogil=True, inline="always")
def no_quantities(y, p, c):
    """The quantities of a model that declares none: one placeholder no record can name."""
    return (0.0,)


@numba.njit(cache=True, nogil=True, inline="always")
def no_memory(y, p, c, k, rising):
    """The memory reset of a model without memory states: none."""
    return y


@dataclass(frozen=True)
class OrbitFunctions:
    """The event-located orbit integrator's compiled functions of one model (:mod:`~gearmodels.kernels.orbit`)."""

    step: object
    run: object
    switching: object
    rhs: object
    saltation: object
    memory: object
    jacobian: object
    field: object


class ModelKernels:
    """A model's compiled kernels: the ``tangent`` lane kernel (:func:`gearmodels.kernels.tangent.tangent`),
    the orbit integrator's ``orbit`` functions, and per record plan the ``state`` kernel
    (:func:`gearmodels.kernels.rk4.advance`) and the ``newmark`` one
    (:func:`gearmodels.kernels.newmark.advance_newmark`, second-order models), whose records pass
    :mod:`gearmodels.kernels.records` generates for the plan; numba compiles each on its first call."""

    def __init__(self, namespace: dict, tag: str, model_name: str):
        self._namespace, self._tag, self._model = namespace, tag, model_name
        self.tangent = namespace["tangent"]
        self.orbit = OrbitFunctions(*(namespace[f"orbit_{kind}"] for kind in
                                      ("step", "run", "switching", "rhs", "saltation", "memory", "jacobian", "field")))
        self._recording: dict[bytes, dict] = {}

    def state(self, plan):
        """The RK4 lane kernel recording ``plan`` (:class:`gearmodels.models.base.RecordPlan`)."""
        return self._for_plan(plan)["advance"]

    def newmark(self, plan):
        """The Newmark lane kernel recording ``plan``."""
        return self._for_plan(plan)["advance_newmark"]

    def _for_plan(self, plan) -> dict:
        key = plan.groups.tobytes() + str(plan.groups.shape).encode()
        if key not in self._recording:
            namespace = dict(self._namespace)
            source = records.records_pass(plan.groups)
            exec(compile(source, f"<records pass of model {self._model}>", "exec"), namespace)
            tag = hashlib.sha256((self._tag + source).encode()).hexdigest()[:16]
            for body in _RECORDING:
                _compile_bodies(body, namespace, f"{self._model}_{tag}")
            self._recording[key] = namespace
        return self._recording[key]


@cache
def _package_digest() -> bytes:
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.parent.rglob("*.py")):
        digest.update(path.as_posix().encode() + b"\0" + path.read_bytes())
    return digest.digest()


def source_tag(functions: dict, bound: dict, generated: str) -> str:
    """The hash in the names of a model's compiled kernels: the sources of ``gearmodels`` and of the
    modules defining the model's ``functions`` (the cache-invalidation rule), which functions they
    are, the sizes and flags the builder binds (``bound``) and the helpers it generated for them
    (which also carry declarations such as the contacts' gaps)."""
    digest = hashlib.sha256(_package_digest())
    for slot, function in sorted(functions.items()):
        py_func = function.py_func
        digest.update(f"{slot}={py_func.__module__}.{py_func.__qualname__}".encode())
        digest.update(Path(sys.modules[py_func.__module__].__file__).read_bytes())
    digest.update(repr(sorted(bound.items())).encode())
    digest.update(generated.encode())
    return digest.hexdigest()[:16]


def _compiled_copy(func, namespace: dict, name: str):
    copy = types.FunctionType(func.__code__, namespace, func.__name__, func.__defaults__)
    copy.__qualname__ = name
    return numba.njit(**func.kernel_options)(copy)


def _compile_bodies(body, namespace: dict, suffix: str) -> None:
    # every kernel body of the module, as a copy whose globals are ``namespace``
    for name, func in vars(body).items():
        if hasattr(func, "kernel_options") and func.__module__ == body.__name__:
            namespace[name] = _compiled_copy(func, namespace, f"{name}_{suffix}")


_BUILT: dict[int, ModelKernels] = {}


def model_kernels(model) -> ModelKernels:
    """The kernels of ``model`` (a :class:`gearmodels.models.base.Model`), built once per process."""
    if id(model) in _BUILT:
        return _BUILT[id(model)]
    sizes = model.check_functions()
    positions, velocities = model.second_order_pairs()
    namespace: dict = {}
    for body in _BODIES:
        namespace.update(vars(body))
    bound = dict(_N_STATE=sizes.states, _N_CONSTANTS=sizes.constants, _N_TABLES=sizes.tables, _TILE=rk4.TILE,
                 _FIELD_JUMPS=model.field_jumps, _FD_STEP=FD_STEP, _HAS_MEMORY=model.has_memory,
                 _IS_MEMORY=tuple(state.memory for state in model.states), _N_DOF=len(positions),
                 _POSITIONS=positions or (0,), _VELOCITIES=velocities or (0,))
    functions = {slot: function for slot, function in
                 (("rhs", model.rhs), ("jacobian", model.jacobian), ("switching", model.switching),
                  ("quantities", model.quantities), ("memory", model.memory)) if function}
    namespace.update(bound, switching=no_switching, memory=no_memory, quantities=no_quantities, _inline=_inline, _called=_called,
                     _same_sides=_same_sides,
                     _difference_weights=_difference_weights)
    namespace.update(functions)
    source = (unrolled.state_helpers(sizes.states, sizes.constants, sizes.tables)
              + unrolled.tangent_helpers(sizes.states, sizes.tables)
              + unrolled.orbit_helpers(sizes.states, sizes.constants, sizes.tables)
              + unrolled.record_subjects(sizes.states, sizes.quantities)
              + unrolled.newmark_helpers(sizes.states))
    if model.jacobian is None:
        source += unrolled.finite_difference_jacobian(sizes.states)
    exec(compile(source, f"<kernel helpers of model {model.name}>", "exec"), namespace)
    tag = source_tag(functions, bound, source)
    for body in _BODIES:
        _compile_bodies(body, namespace, f"{model.name}_{tag}")
    built = ModelKernels(namespace, tag, model.name)
    _BUILT[id(model)] = built
    return built


__all__ = ["FD_STEP", "ModelKernels", "OrbitFunctions", "model_kernels", "no_memory", "no_quantities", "no_switching",
           "source_tag"]
