"""Source of the per-period records pass, generated for one model and one record plan.

Every record of a plan (:meth:`gearmodels.models.base.Model.record_plan`) is accumulated in one lane
loop per step: each subject's values (and, where a reduction needs them at every node, its rates)
at the step's two ends, then every reduction's update, branch-free, into accumulators that are
fresh local arrays. Generated, the loop holds exactly the plan's work: a runtime plan (a loop over
subjects, each with its own pass and its flags tested per lane) cost 3-10 ns per lane-step and
subject, mostly because the vectoriser gave up on it, against 2 ns for a whole RK4 step of sdof.

Steps where some lane's subject or rate changes sign get a scalar pass that refines them: the
cubic Hermite extremum where the rate turns, the Hermite root where the subject crosses zero (its
fraction of the step, and the rate there for ``onset_rate``). A model quantity's rate costs a
right-hand side and two more evaluations of the quantity, so unless an integral or local maxima
need it at every node it is taken only on those refined steps, and its extremes are refined on the
three steps around the step of each node extreme of the period.
"""

from __future__ import annotations

#: columns of a record group (one per subject): the subject, how the kernel reads it (its kind),
#: the state, rate state, sign and clearance row it is read from, then the output column of each
#: reduction (-1: not recorded) and the local-maxima record index
SUBJECT, KIND, STATE, RATE, SIGN, ROW, MAX, MIN, FRACTION, ONSETS, SIGN_CHANGES, INTEGRAL, ONSET_RATE, PEAKS = range(14)
GROUP_COLUMNS = 14
#: the group column of each reduction of gearmodels.models.base.Record
REDUCTION_COLUMNS = {"max": MAX, "min": MIN, "local_maxima": PEAKS, "fraction": FRACTION, "onsets": ONSETS,
                     "sign_changes": SIGN_CHANGES, "integral": INTEGRAL, "onset_rate": ONSET_RATE}
#: subject kinds: a position (its rate the velocity state ``RATE``), a clearance gap
#: ``SIGN * y[STATE] - clearance`` of a position with the clearance a table or a constant row
#: ``ROW``, a model quantity and any other state (both read through the model's functions)
POSITION, TABLE_GAP, CONSTANT_GAP, QUANTITY, EVALUATED = range(5)


#: the reductions that need the subject's crossings of zero, and its extremes
_CROSSINGS = (FRACTION, ONSETS, SIGN_CHANGES, ONSET_RATE)
_EXTREMES = (MAX, MIN, PEAKS)


class _Subject:
    """One row of the plan's groups table, and the code that reads and reduces its subject."""

    def __init__(self, index: int, row):
        self.g = index
        self.kind, self.subject, self.state, self.rate = int(row[KIND]), int(row[SUBJECT]), int(row[STATE]), int(row[RATE])
        self.sign, self.row = float(row[SIGN]), int(row[ROW])
        self.columns = {column: int(row[column]) for column in (*_CROSSINGS, *_EXTREMES, INTEGRAL)}
        self.crossings = any(self.columns[c] >= 0 for c in _CROSSINGS)
        self.extremes = any(self.columns[c] >= 0 for c in _EXTREMES)
        self.peaks = self.columns[PEAKS] >= 0
        self.integral = self.columns[INTEGRAL] >= 0
        self.evaluated = self.kind not in (POSITION, TABLE_GAP, CONSTANT_GAP)
        # a quantity's rate everywhere only when a reduction needs it at every node
        self.rated = self.kind != QUANTITY or self.integral or self.peaks
        # extremes found where the rate changes sign; else the node extremes, refined after the steps
        self.turning = self.extremes and self.rated
        self.needs_rate = self.integral or self.turning

    def name(self, what: str) -> str:
        return f"s{self.g}_{what}"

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
            return [f"{q} = _quantity(y{end}, par, c{2 * end}, {self.row})"]
        else:
            return [f"{q}, {d} = _subject(y{end}, par, c0, c1, c2, {float(end)}, step, {self.subject})"]
        return [f"{q} = {value}"] + ([f"{d} = {rate}"] if with_rate else [])


def _accumulators(s: _Subject) -> list[str]:
    lines = []
    if s.extremes:
        lines += [f"{s.name('hi')} = np.full(_TILE, -np.inf)", f"{s.name('lo')} = np.full(_TILE, np.inf)"]
        if not s.turning:
            # the step of each node extreme, as a float: an integer select per lane keeps the
            # lane loop from vectorising (measured 5 ns per lane-step)
            lines += [f"{s.name('hi_at')} = np.zeros(_TILE)", f"{s.name('lo_at')} = np.zeros(_TILE)"]
    if s.peaks:
        lines.append(f"{s.name('found')} = np.zeros(_TILE, dtype=np.int64)")
    if s.crossings:
        lines += [f"{s.name(what)} = np.zeros(_TILE)" for what in ("positive", "onsets", "onset_rate", "changes")]
    if s.integral:
        lines.append(f"{s.name('area')} = np.zeros(_TILE)")
    return lines


def _vector_updates(s: _Subject) -> list[str]:
    """The lane loop's branch-free updates of the subject's accumulators, and its count of lanes
    to refine."""
    q0, q1, d0, d1 = (s.name(v) for v in ("q0", "q1", "d0", "d1"))
    lines = []
    if s.extremes:
        hi, lo = s.name("hi"), s.name("lo")
        if not s.turning:
            lines += [f"{s.name('hi_at')}[lane] += (step_index - {s.name('hi_at')}[lane]) * (max({q0}, {q1}) > {hi}[lane])",
                      f"{s.name('lo_at')}[lane] += (step_index - {s.name('lo_at')}[lane]) * (min({q0}, {q1}) < {lo}[lane])"]
        lines += [f"{hi}[lane] = max({hi}[lane], max({q0}, {q1}))", f"{lo}[lane] = min({lo}[lane], min({q0}, {q1}))"]
    changes = []
    if s.turning:
        changes.append(f"(({d0} > 0.0) != ({d1} > 0.0))")
    if s.crossings:
        lines.append(f"{s.name('positive')}[lane] += step if ({q0} > 0.0) & ({q1} > 0.0) else 0.0")
        changes.append(f"(({q0} > 0.0) != ({q1} > 0.0))")
    if changes:
        lines.append(f"flags += (moving & ({' | '.join(changes)})) * {1 << s.bit}")
    if s.integral:
        lines.append(f"{s.name('area')}[lane] += step * (0.5 * ({q0} + {q1}) + step * ({d0} - {d1}) / 12.0)")
    return lines



def _scalar_refinement(s: _Subject) -> list[str]:
    """The scalar pass over one lane of a step where the subject turns or crosses (its bit in the
    lane's flags): the subject and its rates read again, then its refinements."""
    if s.evaluated:
        lines = [f"q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, {s.subject})"]
    else:
        lines = [line for end in (0, 1) for line in s.values(end, True, "")]
    if s.turning:
        hi, lo = s.name("hi"), s.name("lo")
        lines += ["if (d0 > 0.0) != (d1 > 0.0):",
                  "    turning = _hermite_extremum(q0, d0, q1, d1, step)",
                  "    if d0 > 0.0:",
                  f"        {hi}[lane] = max({hi}[lane], turning)"]
        if s.peaks:
            found = s.name("found")
            lines += [f"        if {found}[lane] < n_peaks:",
                      f"            peaks[t0 + lane, kept, {s.columns[PEAKS]}, {found}[lane]] = turning",
                      f"            {found}[lane] += 1"]
        lines += ["    else:", f"        {lo}[lane] = min({lo}[lane], turning)"]
    if s.crossings:
        lines += ["if (q0 > 0.0) != (q1 > 0.0):",
                  "    s = _hermite_root(q0, d0, q1, d1, step)",
                  f"    {s.name('positive')}[lane] += step * (s if q0 > 0.0 else 1.0 - s)",
                  f"    {s.name('changes')}[lane] += 1.0",
                  "    if q0 <= 0.0:",
                  f"        {s.name('onsets')}[lane] += 1.0",
                  f"        {s.name('onset_rate')}[lane] = max({s.name('onset_rate')}[lane], "
                  "_hermite_slope(q0, d0, q1, d1, step, s))"]
    return [f"if flags & {1 << s.bit}:", *("    " + line for line in lines)]


def _node_extremes(s: _Subject) -> list[str]:
    """After the steps, per lane: a quantity's extremes refined where its rate turns on the three
    steps around the step of each node extreme (the true extreme lies on one of them)."""
    lines = ["for lane in range(_TILE):"]
    for extreme, at, turns, pick in (("hi", "hi_at", "d0 > 0.0 and d1 <= 0.0", "max"),
                                     ("lo", "lo_at", "d0 < 0.0 and d1 >= 0.0", "min")):
        value, node = s.name(extreme), s.name(at)
        lines += [f"    for m in range(max(int({node}[lane]) - 1, 0), min(int({node}[lane]) + 2, M)):",
                  "        step = dt[m, lane]",
                  "        if step > 0.0:",
                  f"            q0, d0, q1, d1 = _evaluated_step(ybuf, Pt, tvt, m, lane, step, {s.subject})",
                  f"            if {turns}:",
                  f"                {value}[lane] = {pick}({value}[lane], _hermite_extremum(q0, d0, q1, d1, step))"]
    return lines


def _outputs(s: _Subject) -> list[str]:
    values = {MAX: s.name("hi"), MIN: s.name("lo"), FRACTION: s.name("positive"), ONSETS: s.name("onsets"),
              SIGN_CHANGES: s.name("changes"), INTEGRAL: s.name("area"), ONSET_RATE: s.name("onset_rate")}
    return [f"records[t0 + lane, kept, {s.columns[c]}] = {v}[lane]" + (" / periods[lane]" if c == FRACTION else "")
            for c, v in values.items() if s.columns[c] >= 0]


def records_pass(groups) -> str:
    """The source of ``_period_records(ybuf, tvt, Pt, dt, per_step, active, t0, kept, records,
    peaks)`` for a plan's ``groups`` table (:class:`gearmodels.models.base.RecordPlan`): every
    record of one tile's active lanes (output lane ``t0 + lane``) for kept period ``kept``."""
    subjects = [_Subject(g, row) for g, row in enumerate(groups)]
    for bit, s in enumerate(s for s in subjects if s.turning or s.crossings):
        s.bit = bit
    # per lane, the subjects that turn or cross on the current step (a bit each), so that the
    # scalar pass skips the other lanes and subjects with one test
    body = ["M = dt.shape[0]", "n_peaks = peaks.shape[3]", "periods = np.zeros(_TILE)",
            "refined = np.zeros(_TILE, dtype=np.int64)"]
    for s in subjects:
        body += _accumulators(s)
    loop = ["step = dt[m, lane]", "moving = step > 0.0", "periods[lane] += step", "flags = 0"]
    if any(s.evaluated for s in subjects):
        loop += ["par = _load_constants(Pt, lane)", "y0, y1 = _load_state(ybuf, m, lane), _load_state(ybuf, m + 1, lane)",
                 "c0, c1, c2 = _load_tables(tvt, m, 0, lane), _load_tables(tvt, m, 1, lane), _load_tables(tvt, m, 2, lane)"]
    refine = []
    for s in subjects:
        for end in (0, 1):
            loop += s.values(end, s.needs_rate, s.name(""))
        loop += _vector_updates(s)
        if s.turning or s.crossings:
            refine += _scalar_refinement(s)
    loop += ["refined[lane] = flags", "turns += flags"]
    body += ["for m in range(M):", "    turns = 0", "    step_index = float(m)", "    for lane in range(_TILE):", *("        " + v for v in loop)]
    if refine:
        body += ["    if turns == 0:", "        continue", "    for lane in range(_TILE):",
                 "        flags = refined[lane]", "        if flags == 0:", "            continue",
                 "        step = dt[m, lane]", *("        " + v for v in refine)]
    for s in subjects:
        if s.extremes and not s.turning:
            body += _node_extremes(s)
    body += ["for lane in range(_TILE):", "    if active[lane]:", *("        " + v for s in subjects for v in _outputs(s))]
    return ("\n@_inline\ndef _period_records(ybuf, tvt, Pt, dt, per_step, active, t0, kept, records, peaks):\n"
            + "".join(f"    {line}\n" for line in body))
