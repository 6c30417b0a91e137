"""Source of the size-dependent helpers of the kernels, unrolled per component.

numba builds a tuple of a compile-time length only from a literal, so the per-lane loads, stores
and RK4 combinations on tuples are generated here for each model's sizes; everything else in the
kernels is plain Python (:mod:`gearmodels.kernels.rk4`, ``tangent``, ``orbit``). Unrolled, the lane
loop body is straight-line scalar code that LLVM vectorises across lanes.
"""

from __future__ import annotations


def _tuple(terms) -> str:
    return "(" + "".join(t + ", " for t in terms) + ")"


def state_helpers(n_state: int, n_constants: int, n_tables: int) -> str:
    """Loads of one lane's state, constants and tables as tuples, and the RK4 combinations."""
    store = "\n".join(f"    a[m, {i}, lane] = y[{i}] + h6 * (k1[{i}] + 2.0 * (k2[{i}] + k3[{i}]) + k4[{i}])"
                      for i in range(n_state))
    return f"""
@_inline
def _load_state(a, m, lane):
    return {_tuple(f"a[m, {i}, lane]" for i in range(n_state))}


@_inline
def _load_constants(a, lane):
    return {_tuple(f"a[{i}, lane]" for i in range(n_constants))}


@_inline
def _load_tables(a, m, s, lane):
    return {_tuple(f"a[m, s, {i}, lane]" for i in range(n_tables))}


@_inline
def _axpy(y, a, k):
    return {_tuple(f"y[{i}] + a * k[{i}]" for i in range(n_state))}


@_inline
def _store_rk4(a, m, lane, y, h6, k1, k2, k3, k4):
{store}
"""


def tangent_helpers(n_state: int, n_tables: int) -> str:
    """The tangent kernel's helpers on ``n_state * n_state`` tangent entries (row-major, the columns
    are the tangent vectors), and the state and table tuples of the saltation matrix."""
    n, nn = n_state, n_state * n_state
    product = [" + ".join(f"J[{i * n + q}] * W[{q * n + j}]" for q in range(n)) for i in range(n) for j in range(n)]
    store = "\n".join(f"    a[{k}, lane] = w[{k}] + h6 * (k1[{k}] + 2.0 * (k2[{k}] + k3[{k}]) + k4[{k}])"
                      for k in range(nn))
    lagrange = [f"(1.0 - s) * (1.0 - 2.0 * s) * a[{i}] + 4.0 * s * (1.0 - s) * b[{i}] + s * (2.0 * s - 1.0) * c[{i}]"
                for i in range(n_tables)]
    return f"""
@_inline
def _load_tangent(a, lane):
    return {_tuple(f"a[{k}, lane]" for k in range(nn))}


@_inline
def _matmul(J, W):
    return {_tuple(product)}


@_inline
def _axpy_tangent(w, a, k):
    return {_tuple(f"w[{k}] + a * k[{k}]" for k in range(nn))}


@_inline
def _store_tangent(a, lane, w, h6, k1, k2, k3, k4):
{store}


@_inline
def _state_tuple(a):
    return {_tuple(f"a[{i}]" for i in range(n))}


@_inline
def _nudged(y, j, d):
    return {_tuple(f"y[{i}] + (d if j == {i} else 0.0)" for i in range(n))}


@_inline
def _lagrange_tables(a, b, c, s):
    return {_tuple(lagrange)}
"""


def orbit_helpers(n_state: int, n_constants: int, n_tables: int) -> str:
    """Tuples of the orbit integrator's one-lane arrays."""
    return "".join(f"""
@_inline
def {name}(a):
    return {_tuple(f"a[{i}]" for i in range(n))}
""" for name, n in (("_orbit_state", n_state), ("_orbit_constants", n_constants), ("_orbit_tables", n_tables)))


def newmark_helpers(n_state: int) -> str:
    """Copies of a state-sized tuple into a 1-D array and of the Jacobian's entries into an
    ``(n_state, n_state)`` array, so that the Newmark kernel indexes them by the model's pairs."""
    state = "\n".join(f"    a[{i}] = t[{i}]" for i in range(n_state))
    entries = "\n".join(f"    a[{i}, {j}] = J[{i * n_state + j}]" for i in range(n_state) for j in range(n_state))
    return f"""
@_inline
def _spill_state(a, t):
{state}


@_inline
def _spill_jacobian(a, J):
{entries}
"""


def finite_difference_jacobian(n_state: int) -> str:
    """A Jacobian by differences of ``rhs``, for a model that writes none.

    Column ``j`` from ``y -+ d e_j`` with ``d = _FD_STEP (1 + |y_j|)``: central differences where
    both points lie on the state's side of every switching surface, else the one-sided difference
    towards the side that does (the hand-written Jacobians' convention at a kink: the value of the
    side the state is on). See docs/models.md, "Finite-difference Jacobian", for the accuracy.
    """
    n = n_state
    lines = ["@_called", "def jacobian(y, p, c):", "    f0 = rhs(y, p, c)", "    g0 = switching(y, p, c)"]
    for j in range(n):
        lines += [f"    d{j} = _FD_STEP * (1.0 + abs(y[{j}]))",
                  f"    up{j} = _nudged(y, {j}, d{j})",
                  f"    down{j} = _nudged(y, {j}, -d{j})",
                  f"    fu{j} = rhs(up{j}, p, c)",
                  f"    fd{j} = rhs(down{j}, p, c)",
                  # weights (a, b) of f(y + d), f(y - d): central (1/2, 1/2), forward (1, 0), backward (0, 1)
                  f"    a{j}, b{j} = _difference_weights(_same_sides(switching(up{j}, p, c), g0),"
                  f" _same_sides(switching(down{j}, p, c), g0))"]
    entries = [f"(a{j} * fu{j}[{i}] - b{j} * fd{j}[{i}] - (a{j} - b{j}) * f0[{i}]) / d{j}"
               for i in range(n) for j in range(n)]
    lines.append("    return " + _tuple(entries))
    return "\n" + "\n".join(lines) + "\n"


def record_subjects(n_state: int, n_quantities: int) -> str:
    """``_subject(y, p, start, mid, end, s, h, j)``: the value and rate of an evaluated record
    subject ``j`` (a state, then the model's ``quantities``) at the start (``s = 0``) or end
    (``s = 1``) of a step of length ``h`` with the tables ``start, mid, end`` at its three stages.
    (Positions and clearance gaps the kernel reads from its step buffer instead.)

    A state's rate is its ``rhs`` component, a quantity's a central difference along the flow,
    ``(q(y + dt f, c(tau + dt)) - q(y - dt f, c(tau - dt))) / (2 dt)`` with ``dt = _FD_STEP`` and the tables on the quadratic through their stage values (exact
    for piecewise-constant waves). ``rhs`` is inlined once: its cost, in code size and compile time,
    grows with every call site.
    """
    lines = ["@_inline", "def _subject(y, p, start, mid, end, s, h, j):",
             "    c = start if s == 0.0 else end"]
    lines += ["    f = rhs(y, p, c)", f"    if j < {n_state}:\n        return y[j], f[j]"]
    if n_quantities:
        lines += ["    shift = _FD_STEP / h if h > 0.0 else 0.0",
                  "    ahead = _lagrange_tables(start, mid, end, s + shift)",
                  "    behind = _lagrange_tables(start, mid, end, s - shift)",
                  "    value, up, down = quantities(y, p, c), quantities(_axpy(y, _FD_STEP, f), p, ahead), "
                  "quantities(_axpy(y, -_FD_STEP, f), p, behind)",
                  f"    k = j - {n_state}",
                  "    return value[k], (up[k] - down[k]) / (2.0 * _FD_STEP)"]
    else:
        lines.append("    return 0.0, 0.0")
    return "\n" + "\n".join(lines) + "\n"
