"""Source of the per-period records pass, generated for one model and one record plan.

Every record of a plan (:meth:`gearmodels.models.base.Model.record_plan`) is accumulated in one lane
loop per step: each subject's values (and, where a reduction needs them at every node, its rates)
at the step's two ends, then every reduction's update, branch-free, into the rows of one local
accumulator table. Generated, the loop holds exactly the plan's work: a runtime plan (a loop over
subjects, each with its own pass and its flags tested per lane) cost 3-10 ns per lane-step and
subject, mostly because the vectoriser gave up on it, against 2 ns for a whole RK4 step of sdof.

Each subject keeps a mask of the lanes whose subject or rate changes sign on the step; a scalar
pass over those lanes only refines them: the cubic Hermite extremum where the rate turns, the
Hermite root where the subject crosses zero (its fraction of the step, and the rate there for
``onset_rate``). (A test of every lane's flags instead cost sdof's default records 2.3 ns per
lane-step, more than the step itself: the branches mispredicted.) A model quantity's rate costs a
right-hand side and two more evaluations of the quantity, so unless an integral or local maxima
need it at every node it is taken only on those refined steps, and its extremes are refined once
per period, on the step of its node extreme or the neighbour it grows towards.
"""

from __future__ import annotations

#: columns of a record group (one per subject): the subject, how the kernel reads it (its kind),
#: the state, rate state, sign and clearance row it is read from, then the output column of each
#: reduction (-1: not recorded) and the local-maxima record index
(SUBJECT, KIND, STATE, RATE, SIGN, ROW, MAX, MIN, FRACTION, ONSETS, SIGN_CHANGES, INTEGRAL, ONSET_RATE, PEAKS,
 MAX_PHASE, MEAN, ONSET_TIMES, ONSET_RATES) = range(18)
GROUP_COLUMNS = 18
#: the group column of each reduction of gearmodels.models.base.Record
REDUCTION_COLUMNS = {"max": MAX, "min": MIN, "local_maxima": PEAKS, "fraction": FRACTION, "onsets": ONSETS,
                     "sign_changes": SIGN_CHANGES, "integral": INTEGRAL, "onset_rate": ONSET_RATE,
                     "max_phase": MAX_PHASE, "mean": MEAN, "onset_times": ONSET_TIMES, "onset_rates": ONSET_RATES}
#: the reductions that record a NaN-padded list per period (the kernel's ``peaks`` array), not one value
LIST_REDUCTIONS = ("local_maxima", "onset_times", "onset_rates")
#: subject kinds: a position (its rate the velocity state ``RATE``), a clearance gap
#: ``SIGN * y[STATE] - clearance`` of a position with the clearance a table or a constant row
#: ``ROW``, a model quantity and any other state (both read through the model's functions)
POSITION, TABLE_GAP, CONSTANT_GAP, QUANTITY, EVALUATED = range(5)


#: the reductions that need the subject's crossings of zero, and its extremes
_CROSSINGS = (FRACTION, ONSETS, SIGN_CHANGES, ONSET_RATE, ONSET_TIMES, ONSET_RATES)
_EXTREMES = (MAX, MIN, PEAKS, MAX_PHASE)


class _Subject:
    """One row of the plan's groups table, and the code that reads and reduces its subject."""

    def __init__(self, index: int, row):
        self.g = index
        self.kind, self.subject, self.state, self.rate = int(row[KIND]), int(row[SUBJECT]), int(row[STATE]), int(row[RATE])
        self.sign, self.row = float(row[SIGN]), int(row[ROW])
        self.columns = {column: int(row[column]) for column in (*_CROSSINGS, *_EXTREMES, INTEGRAL, MEAN)}
        self.crossings = any(self.columns[c] >= 0 for c in _CROSSINGS)
        self.extremes = any(self.columns[c] >= 0 for c in _EXTREMES)
        self.peaks = self.columns[PEAKS] >= 0
        self.events = self.columns[ONSET_TIMES] >= 0 or self.columns[ONSET_RATES] >= 0
        self.integral = self.columns[INTEGRAL] >= 0
        self.evaluated = self.kind not in (POSITION, TABLE_GAP, CONSTANT_GAP)
        # a quantity's rate everywhere only when a reduction needs it at every node
        self.rated = self.kind != QUANTITY or self.integral or self.peaks
        # extremes found where the rate changes sign; else the node extremes, refined after the steps
        self.turning = self.extremes and self.rated
        self.needs_rate = self.integral or self.turning

    def name(self, what: str) -> str:
        return f"s{self.g}_{what}"

    def acc(self, what: str) -> str:
        """This lane's accumulator ``what`` (a row of the pass's table ``acc``)."""
        return f"acc[{self.rows[what]}, lane]"

    def values(self, end: int, with_rate: bool, prefix: str) -> list[str]:
        """Lines that set ``{prefix}q{end}`` and, ``with_rate``, ``{prefix}d{end}``: the subject at the
        start (0) or end (1) of step ``m`` of lane ``lane`` (the vector pass's per-lane tuples
        ``y0, y1, par, c0, c1, c2`` for an evaluated subject)."""
        q, d = f"{prefix}q{end}", f"{prefix}d{end}"
        node = "m" if end == 0 else "m + 1"
        if self.kind == POSITION:
            value, rate = f"ybuf[{node}, {self.state}, lane]", f"ybuf[{node}, {self.rate}, lane]"
        elif self.kind in (TABLE_GAP, CONSTANT_GAP):
            clearance = f"tvt[m, {2 * end}, {self.row}, lane]" if self.kind == TABLE_GAP else f"Pt[{self.row}, lane]"
            value, rate = (f"{self.sign} * ybuf[{node}, {self.state}, lane] - {clearance}",
                           f"{self.sign} * ybuf[{node}, {self.rate}, lane]")
            if self.kind == TABLE_GAP:
                # the clearance's rate from the quadratic through its three stage values
                a, b, c = (f"tvt[m, {s}, {self.row}, lane]" for s in range(3))
                slope = f"(4.0 * {b} - 3.0 * {a} - {c})" if end == 0 else f"({a} - 4.0 * {b} + 3.0 * {c})"
                rate += f" - {slope} * per_step[m, lane]"
        elif not self.rated:
            # the model's quantities evaluated once per lane and step end, for all its subjects
            return [f"{q} = quantities{end}[{self.row}]"]
        else:
            return [f"{q}, {d} = _subject(y{end}, par, c0, c1, c2, {float(end)}, step, {self.subject})"]
        return [f"{q} = {value}"] + ([f"{d} = {rate}"] if with_rate else [])


def _accumulators(s: _Subject) -> list[tuple[str, str]]:
    """The subject's per-lane accumulators and their initial values: rows of the pass's one
    accumulator table (``acc``), so that the lane loop writes one array: with a separate array
    each, the runtime alias checks between them stopped LLVM from vectorising it."""
    rows = []
    if s.extremes:
        rows += [("hi", "-np.inf"), ("lo", "np.inf")]
        if not s.turning:
            # the step of each node extreme, as a float (an integer select per lane keeps the lane
            # loop from vectorising)
            rows += [("hi_at", "0.0"), ("lo_at", "0.0")]
        if s.columns[MAX_PHASE] >= 0:
            rows.append(("hi_time", "0.0"))
    if s.crossings:
        rows += [(what, "0.0") for what in ("positive", "onsets", "onset_rate", "changes")]
    if s.integral:
        rows.append(("area", "0.0"))
    if s.columns[MEAN] >= 0:
        rows.append(("sum", "0.0"))
    return rows


def _vector_updates(s: _Subject) -> list[str]:
    """The lane loop's branch-free updates of the subject's accumulators, and of its mask of the
    lanes to refine on this step."""
    q0, q1, d0, d1 = (s.name(v) for v in ("q0", "q1", "d0", "d1"))
    lines = []
    if s.extremes:
        # both ends of every step: an evaluated subject jumps where a table does (a rectangular
        # stiffness at its switch), and the step's two ends are the values either side
        hi, lo = s.acc("hi"), s.acc("lo")
        if not s.turning:
            lines += [f"{s.acc('hi_at')} = step_index if max({q0}, {q1}) > {hi} else {s.acc('hi_at')}",
                      f"{s.acc('lo_at')} = step_index if min({q0}, {q1}) < {lo} else {s.acc('lo_at')}"]
        if s.columns[MAX_PHASE] >= 0:
            # the time of the larger node of the step, into the period (acc[0] is at the step's end)
            lines.append(f"{s.acc('hi_time')} = (acc[0, lane] - (step if {q0} > {q1} else 0.0)) "
                         f"if max({q0}, {q1}) > {hi} else {s.acc('hi_time')}")
        lines += [f"{hi} = max({hi}, max({q0}, {q1}))", f"{lo} = min({lo}, min({q0}, {q1}))"]
    changes = []
    if s.turning:
        changes.append(f"(({d0} > 0.0) != ({d1} > 0.0))")
    if s.crossings:
        lines.append(f"{s.acc('positive')} += step if ({q0} > 0.0) & ({q1} > 0.0) else 0.0")
        changes.append(f"(({q0} > 0.0) != ({q1} > 0.0))")
    if changes:
        lines.append(f"{s.name('lanes')} |= np.int64(moving & ({' | '.join(changes)})) << lane")
    if s.integral:
        lines.append(f"{s.acc('area')} += step * (0.5 * ({q0} + {q1}) + step * ({d0} - {d1}) / 12.0)")
    if s.columns[MEAN] >= 0:
        # the trapezoid rule needs no rates, and each step's own end values take a jump at a node
        lines.append(f"{s.acc('sum')} += step * 0.5 * ({q0} + {q1})")
    return lines


def _scalar_refinement(s: _Subject) -> list[str]:
    """The scalar pass over the lanes where the subject turns or crosses on this step (the bits of
    its mask, lowest first): the subject and its rates read again, then its refinements."""
    if s.evaluated:
        # the subject as a run-time integer: a literal would make numba compile _evaluated_step once
        # per subject (seconds each, for a model with several sections)
        lines = [f"q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, np.int64({s.subject}))"]
    else:
        lines = [line for end in (0, 1) for line in s.values(end, True, "")]
    if s.turning:
        hi, lo = s.acc("hi"), s.acc("lo")
        lines += ["if (d0 > 0.0) != (d1 > 0.0):",
                  "    turning = _hermite_extremum(q0, d0, q1, d1, step)",
                  "    if d0 > 0.0:",
                  f"        {hi} = max({hi}, turning)"]
        if s.peaks:
            found = s.name("found")
            lines += [f"        if {found}[lane] < n_peaks:",
                      f"            peaks[t0 + lane, kept, {s.columns[PEAKS]}, {found}[lane]] = turning",
                      f"            {found}[lane] += 1"]
        lines += ["    else:", f"        {lo} = min({lo}, turning)"]
    if s.crossings:
        lines += ["if (q0 > 0.0) != (q1 > 0.0):",
                  "    s = _hermite_root(q0, d0, q1, d1, step)",
                  f"    {s.acc('positive')} += step * (s if q0 > 0.0 else 1.0 - s)",
                  f"    {s.acc('changes')} += 1.0",
                  "    if q0 <= 0.0:",
                  f"        {s.acc('onsets')} += 1.0",
                  "        onset_rate = _hermite_slope(q0, d0, q1, d1, step, s)",
                  f"        {s.acc('onset_rate')} = max({s.acc('onset_rate')}, onset_rate)"]
        if s.events:
            # the crossing's time into the period for now (acc[0] is at the step's end); the period's
            # length divides it once the period is over (_outputs)
            found = s.name("events")
            lines += [f"        if {found}[lane] < n_peaks:"]
            if s.columns[ONSET_TIMES] >= 0:
                lines += [f"            peaks[t0 + lane, kept, {s.columns[ONSET_TIMES]}, {found}[lane]] = "
                          "acc[0, lane] - (1.0 - s) * step"]
            if s.columns[ONSET_RATES] >= 0:
                lines += [f"            peaks[t0 + lane, kept, {s.columns[ONSET_RATES]}, {found}[lane]] = onset_rate"]
            lines += [f"            {found}[lane] += 1"]
    return [f"while {s.name('lanes')}:",
            f"    lane, {s.name('lanes')} = _lowest_lane({s.name('lanes')})",
            "    step = dt[m, lane]",
            *("    " + line for line in lines)]


def _node_extremes(subjects: list[_Subject]) -> list[str]:
    """After the steps, per lane: each quantity's extremes refined where its rate turns, on the step
    where the node extreme was found or on the neighbour that the quantity grows towards from the
    extreme end: the next step if the extreme is the step's end (as the earlier of two steps sharing
    a node it is, in between jumps), the previous one if it is the step's start (after a jump of the
    tables, or at the period's first node). One loop over (subject, extreme) windows with one call
    site: each call inlines the model's rhs and quantities twice, and a call site per window made
    multi_clearance's kernel compile for minutes."""
    windows = [(s.subject, s.rows[at], s.rows[extreme], sign) for s in subjects if s.extremes and not s.turning
               for extreme, at, sign in (("hi", "hi_at", 1.0), ("lo", "lo_at", -1.0))]
    if not windows:
        return []
    # with the values and rates times sign, both extremes are maxima
    return ["for lane in range(_TILE):",
            f"    for subject, at, extreme, sign in {tuple(windows)}:",
            "        m = int(acc[at, lane])",
            "        for neighbour in range(2):",
            "            step = dt[m, lane]",
            "            if step <= 0.0:",
            "                break",
            "            q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, subject)",
            "            if sign * d0 > 0.0 and sign * d1 <= 0.0:",
            "                turning = sign * _hermite_extremum(q0, d0, q1, d1, step)",
            "                acc[extreme, lane] = sign * max(sign * acc[extreme, lane], turning)",
            "                break",
            "            if sign * q1 >= sign * q0 and sign * d1 > 0.0 and m + 1 < M:",
            "                m += 1",
            "            elif sign * q0 > sign * q1 and sign * d0 < 0.0 and m > 0:",
            "                m -= 1",
            "            else:",
            "                break"]


def _outputs(s: _Subject) -> list[str]:
    rows = {MAX: "hi", MIN: "lo", FRACTION: "positive", ONSETS: "onsets", SIGN_CHANGES: "changes", INTEGRAL: "area",
            ONSET_RATE: "onset_rate", MAX_PHASE: "hi_time", MEAN: "sum"}
    lines = [f"records[t0 + lane, kept, {s.columns[c]}] = {s.acc(row)}" + (" / acc[0, lane]" if c in (FRACTION, MAX_PHASE, MEAN) else "")
             for c, row in rows.items() if s.columns[c] >= 0]
    if s.columns[ONSET_TIMES] >= 0:
        lines += [f"for event in range({s.name('events')}[lane]):",
                  f"    peaks[t0 + lane, kept, {s.columns[ONSET_TIMES]}, event] /= acc[0, lane]"]
    return lines



def records_pass(groups) -> str:
    """The source of ``_period_records(ybuf, tvt, Pt, dt, per_step, active, t0, kept, records,
    peaks)`` for a plan's ``groups`` table (:class:`gearmodels.models.base.RecordPlan`): every
    record of one tile's active lanes (output lane ``t0 + lane``) for kept period ``kept``."""
    subjects = [_Subject(g, row) for g, row in enumerate(groups)]
    initial = ["0.0"]  # row 0: the period's length in tau
    for s in subjects:
        s.rows = {}
        for what, value in _accumulators(s):
            s.rows[what] = len(initial)
            initial.append(value)
    refined = [s for s in subjects if s.turning or s.crossings]
    body = ["M = dt.shape[0]", "n_peaks = peaks.shape[3]", f"acc = np.empty(({len(initial)}, _TILE))"]
    body += [f"acc[{row}] = {value}" for row, value in enumerate(initial)]
    body += [f"{s.name('found')} = np.zeros(_TILE, dtype=np.int64)" for s in subjects if s.peaks]
    body += [f"{s.name('events')} = np.zeros(_TILE, dtype=np.int64)" for s in subjects if s.events]
    loop = ["step = dt[m, lane]", "moving = step > 0.0", "acc[0, lane] += step"]
    if any(s.evaluated for s in subjects):
        loop += ["par = _load_constants(Pt, lane)", "y0, y1 = _load_state(ybuf, m, lane), _load_state(ybuf, m + 1, lane)",
                 "c0, c1, c2 = _load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane), _load_tables(tvt, m, 2, lane)"]
    if any(s.evaluated and not s.rated for s in subjects):
        loop += ["quantities0, quantities1 = quantities(y0, par, c0), quantities(y1, par, c2)"]
    for s in subjects:
        loop += [line for end in (0, 1) for line in s.values(end, s.needs_rate, s.name(""))]
        loop += _vector_updates(s)
    body += ["for m in range(M):", "    step_index = float(m)", *(f"    {s.name('lanes')} = 0" for s in refined),
             "    for lane in range(_TILE):", *("        " + v for v in loop)]
    for s in refined:
        body += ("    " + line for line in _scalar_refinement(s))
    body += _node_extremes(subjects)
    body += ["for lane in range(_TILE):", "    if active[lane]:", *("        " + v for s in subjects for v in _outputs(s))]
    return ("\n@_inline\ndef _period_records(ybuf, tvt, Pt, dt, per_step, active, t0, kept, records, peaks):\n"
            + "".join(f"    {line}\n" for line in body))
