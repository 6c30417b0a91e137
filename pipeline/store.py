"""The study's zarr v3 store: template, region writes, done records, config check.

Layout (readable with plain ``xarray.open_zarr``):

* one variable per recorded quantity over the grid dimensions (plus ``cycle``, ``state`` and
  ``peak`` where needed), chunked exactly as the tasks cut the grid;
* ``series`` over ``(series_point, sample, state)`` with one zarr chunk per series point, so the
  task owning a point is the only writer of its chunk; ``series_output`` over
  ``(series_point, sample, output)``, chunked alike, when the model declares outputs (the dynamic
  mesh force first);
* a ``_pipeline`` group (invisible to xarray) holding the per-chunk ``done`` record, a write
  count and the index of the code fingerprint (pipeline/fingerprint.py) that computed the chunk.
  A chunk is marked done only after all its data is written.

Every array's codec chain ends with a crc32c checksum (stores made before it have none).

Every attribute is one netCDF can hold (strings, numbers, numeric lists; mappings and lists of
strings as JSON text) and the metadata follows CF (``Conventions``), so ``ds.to_netcdf`` exports
a store; ``open_store`` also gives ``flag_values`` their variable's type, which zarr's JSON attrs
do not keep.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import warnings
from dataclasses import replace
from numbers import Number
from pathlib import Path

import dask.array as da
import numpy as np
import xarray as xr
import zarr
from omegaconf import OmegaConf
from zarr.codecs import BloscCodec, Crc32cCodec, ZstdCodec

from gearmodels.analysis.classify import MOTION_CODES
from gearmodels.analysis.flash import FLASH_VARIABLES
from gearmodels.analysis.metrics import METRIC_VARIABLES, TSI_CODES, TSI_UNKNOWN
from gearmodels.analysis.periodicity import DIVERGED, NOT_PERIODIC
from gearmodels.models.base import LIST_DIMS, LIST_REDUCTIONS
from pipeline.config import ConfigError, apply_schema
from pipeline.control import control_attrs, control_law_of
from pipeline.fingerprint import code_fingerprint, describe_change
from pipeline.plan import HASHED_KEYS, StudyPlan, make_plan, point_frequencies
from pipeline.provenance import provenance

BOOKKEEPING = "_pipeline"
NOT_COMPUTED = -2  # fill of the integer variables until their chunk is written
UNKNOWN_CODE = -1  # a chunk's code index before it is computed
# lz4 with byte shuffle: about as compact as zstd on these float records, faster both ways
_FAST_CODEC = BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")
#: last of every array's codecs: a crc32c of the stored chunk, so a flipped byte is an error on
#: read rather than a wrong value (a compressed stream often still decodes after damage)
CHECKSUM = Crc32cCodec()
_COORD_CODECS = (ZstdCodec(level=0), CHECKSUM)  # zarr's default for coordinates, checksummed
#: attrs that differ between two otherwise identical stores
VOLATILE_ATTRS = ("created", "git_commit", "versions", "project_version")
#: the CF version whose rules the metadata follows (atomic string coordinates need CF-1.8 or later)
CF_CONVENTIONS = "CF-1.10"
#: the gridded records whose quality the integration status tells
_STATUS_OF = ("poincare", "x_max", "x_min", "period", "local_maxima", "lyapunov", "lyapunov_per_period",
              "zero_one_K", "motion")


def _netcdf_attr(value):
    """``value`` as a netCDF attribute: strings, numbers and numeric arrays or lists as they are,
    anything else (a mapping, a list holding strings) as JSON text."""
    if isinstance(value, (str, np.ndarray, np.number)) or (isinstance(value, Number) and not isinstance(value, bool)):
        return value
    if isinstance(value, (list, tuple)) and all(isinstance(v, Number) and not isinstance(v, bool) for v in value):
        return list(value)
    return json.dumps(value, default=str)


def cf_attrs(ds: xr.Dataset) -> xr.Dataset:
    """Every attribute of ``ds`` made netCDF-safe (in place, also those of stores written before
    they were), with each ``flag_values`` in its variable's own type, as CF requires."""
    for attrs in [ds.attrs, *(variable.attrs for variable in ds.variables.values())]:
        attrs.update({key: _netcdf_attr(value) for key, value in attrs.items()})
    for variable in ds.variables.values():
        if "flag_values" in variable.attrs:
            variable.attrs["flag_values"] = np.asarray(variable.attrs["flag_values"], dtype=variable.dtype)
    return ds


def open_store(path: Path | str, **kwargs) -> xr.Dataset:
    """``xarray.open_zarr(path, **kwargs)`` with the attributes as CF and netCDF want them, so that
    ``open_store(path).to_netcdf("study.nc")`` writes a CF file of any store, old ones included."""
    return cf_attrs(xr.open_zarr(path, **kwargs))


def stored_plan(store: Path):
    """The plan of the config ``store`` was made with (its ``config_yaml``), at its own place, and its
    plot settings: what the report and the explorer draw from, whatever the command line says."""
    store = Path(store)
    with xr.open_zarr(store) as ds:
        config_yaml, config_hash = ds.attrs.get("config_yaml", ""), ds.attrs.get("config_hash")
    cfg = apply_schema(OmegaConf.create(config_yaml))
    cfg.results_root, cfg.study.name = str(store.parent.parent), store.parent.name
    plan = make_plan(cfg)
    if plan.config_hash != config_hash:
        raise ConfigError(f"{store}: its stored config gives the config hash {plan.config_hash[:12]}, not the "
                          f"store's {str(config_hash)[:12]}: allowed a store made by this project version")
    return plan, cfg.study.plots


def grid_coords(plan: StudyPlan) -> dict:
    model = plan.model
    coords = {}
    for axis in plan.grid.axes:
        if axis.cases is not None:
            coords[axis.name] = (axis.name, np.array(axis.values, dtype=object),
                                 {"long_name": axis.long_name or f"{axis.name} (named case)"})
            for name in axis.bundled_params:
                column = [axis.cases[c].get(name, plan.params[name]) for c in axis.values]
                if all(isinstance(v, (int, float)) or v is None for v in column):
                    decl = model.params[name]
                    coords[name] = (axis.name, np.array(column, dtype=float),
                                    {"long_name": decl.long_name, "units": decl.units})
            for name, (values, attrs) in (axis.labels or {}).items():
                numeric = all(isinstance(v, Number) and not isinstance(v, bool) for v in values)
                coords[name] = (axis.name, np.array(values, dtype=float if numeric else object), attrs)
            if axis.start_states is not None:
                coords["start_state"] = ((axis.name, "state"), np.array(axis.start_states, dtype=float),
                                         {"long_name": "state the point starts from: the last Poincare sample of "
                                                       "its neighbour in the continued sweep's direction"})
        elif axis.param.startswith("solver."):
            coords[axis.name] = (axis.name, np.array(axis.values), {"long_name": f"solver setting {axis.param}",
                                                                     "units": "1"})
        elif axis.initial_state is not None:
            state = model.states[model.state_names.index(axis.initial_state)]
            coords[axis.name] = (axis.name, np.array(axis.values, dtype=float),
                                 {"long_name": f"initial {state.name} ({state.long_name})", "units": state.units,
                                  "initial_state": state.name})
        else:
            decl = model.params[axis.param]
            coords[axis.name] = (axis.name, np.array(axis.values, dtype=float),
                                 {"long_name": decl.long_name, "units": decl.units, "parameter": axis.param})
    return coords


def build_template(plan: StudyPlan) -> xr.Dataset:
    """The empty dataset every chunk fills: coordinates, attrs and lazily-filled variables."""
    grid, solver, model = plan.grid, plan.solver, plan.model
    dims, shape, chunks = grid.dims, grid.shape, grid.chunk_shape
    kept, n_state = solver.kept_periods, len(model.states)
    obs = model.states[model.observable]

    def empty(extra_shape=(), dtype=float, fill=np.nan, extra_chunks=None):
        return da.full(shape + extra_shape, fill, dtype=dtype, chunks=chunks + (extra_chunks or extra_shape))

    variables = {
        # one chunk per state component: a bifurcation diagram reads only the observable's
        "poincare": (dims + ("cycle", "state"), empty((kept, n_state), extra_chunks=(kept, 1)),
                     {"long_name": "stroboscopic Poincare sample: state at tau = 2 pi n / Omega", "units": "1"}),
        "x_max": (dims + ("cycle",), empty((kept,)),
                  {"long_name": f"per-period maximum of {obs.name} ({obs.long_name})", "units": obs.units}),
        "x_min": (dims + ("cycle",), empty((kept,)),
                  {"long_name": f"per-period minimum of {obs.name} ({obs.long_name})", "units": obs.units}),
        "period": (dims, empty(dtype=np.int16, fill=NOT_COMPUTED),
                   {"long_name": "detected period of the stroboscopic samples (forcing periods)", "units": "1",
                    "flag_values": [NOT_COMPUTED, DIVERGED, NOT_PERIODIC],
                    "flag_meanings": "not_computed diverged not_periodic",
                    "comment": f"n >= 1: period-n, up to solver.max_period = {solver.max_period}"}),
        "status": (dims, empty(dtype=np.int8, fill=NOT_COMPUTED),
                   {"long_name": "integration status", "standard_name": "status_flag", "units": "1",
                    "flag_values": [NOT_COMPUTED, 0, 1],
                    "flag_meanings": "not_computed ok diverged",
                    "comment": f"diverged: state non-finite or beyond solver.divergence_bound = {solver.divergence_bound:g}"}),
    }
    if solver.local_maxima_per_period:
        variables["local_maxima"] = (
            dims + ("cycle", "peak"), empty((kept, solver.local_maxima_per_period)),
            {"long_name": f"local maxima of {obs.name} within each period (NaN-padded)", "units": obs.units})
    for record in model.records:
        listed = record.reduction in LIST_REDUCTIONS
        if listed and not solver.local_maxima_per_period:
            continue
        variables[record.name] = (
            dims + ("cycle",) + ((LIST_DIMS[record.reduction],) if listed else ()),
            empty((kept,) + ((solver.local_maxima_per_period,) if listed else ())),
            {"long_name": record.long_name, "units": record.units, "reduction": record.reduction,
             "of": record.of, "comment": "per kept forcing period, accumulated in the step loop"})
    coords = grid_coords(plan)
    analysis_variables, analysis_coords = _analysis_template(plan, empty)
    variables.update(analysis_variables)
    coords.update(analysis_coords)
    if plan.metrics:
        variables.update(_metrics_template(plan, empty))
    if plan.flash:
        variables.update(_flash_template(plan, empty))
    if plan.coupled:
        variables.update(_coupled_template(plan, empty))
    if plan.control.parameter:
        control_variables, control_coords = _control_template(plan, empty)
        variables.update(control_variables)
        coords.update(control_coords)
    if plan.metrics or plan.flash:
        coords.update(_contact_coords(plan))
    coords["cycle"] = ("cycle", np.arange(kept), {"long_name": "kept forcing period, counted after the transient"})
    coords["state"] = ("state", np.array(model.state_names, dtype=object),
                       {"long_name": "state component: " + "; ".join(f"{s.name} = {s.long_name}" for s in model.states)})
    if solver.local_maxima_per_period:
        coords["peak"] = ("peak", np.arange(solver.local_maxima_per_period), {"long_name": "local maximum index"})
        if any(LIST_DIMS.get(record.reduction) == "event" for record in model.records):
            coords["event"] = ("event", np.arange(solver.local_maxima_per_period),
                               {"long_name": "event-section crossing index within the period"})
    if plan.series_points:
        series_variables, series_coords = _series_template(plan)
        variables.update(series_variables)
        coords.update(series_coords)
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in variables.items()},
                    coords={k: xr.Variable(*v) for k, v in coords.items()})
    for name in _STATUS_OF + tuple(r.name for r in model.records) + tuple(METRIC_VARIABLES) + tuple(FLASH_VARIABLES):
        if name in ds.data_vars:
            ds.variables[name].attrs["ancillary_variables"] = "status"
    ds.attrs.update(
        Conventions=CF_CONVENTIONS, title=f"gear-dynamics study {plan.study!r} on model {model.name!r}",
        study=plan.study, model=model.name, model_description=model.description, model_source=model.source,
        model_params=json.dumps({k: v for k, v in plan.params.items() if k not in grid.swept_params}), config_yaml=plan.config_yaml, config_hash=plan.config_hash,
        config_hash_covers=list(HASHED_KEYS), **provenance(),
    )
    if plan.control.parameter:
        ds.attrs.update(control_attrs(control_law_of(plan), plan))
    if grid.continued is not None:
        ds.attrs["continued_sweep"] = (
            f"along {grid.continued}, {grid.direction}: each point starts from the state the previous point "
            f"along {grid.continued} ended in (the first from the initial state)"
            + (f"; dimension {grid.axes[0].name} tells the up and down sweeps apart" if grid.direction == "both" else ""))
    return cf_attrs(ds)


def _analysis_template(plan: StudyPlan, empty):
    """Variables and coordinates of the per-point analyses the study asks for."""
    analysis, dims, n_state = plan.analysis, plan.grid.dims, len(plan.model.states)
    variables, coords = {}, {}
    if analysis.lyapunov:
        common = {"units": "1", "method": "Benettin with QR reorthonormalisation of the tangent vectors",
                  "transient_periods": analysis.transient_periods, "averaging_periods": analysis.averaging_periods,
                  "renormalize_every": analysis.renormalize_every,
                  "comment": "started from the state the records end in (the last Poincare sample); "
                             "NaN where the point diverged"}
        variables["lyapunov"] = (dims + ("exponent",), empty((n_state,)), {
            **common, "long_name": "Lyapunov exponents per unit of dimensionless time tau, largest first",
            "per_forcing_period": "lyapunov_per_period = lyapunov * 2 pi / Omega"})
        variables["lyapunov_per_period"] = (dims + ("exponent",), empty((n_state,)), {
            **common, "long_name": "Lyapunov exponents per forcing period (lyapunov * 2 pi / Omega), largest first"})
        coords["exponent"] = ("exponent", np.arange(n_state), {"long_name": "Lyapunov exponent index, largest first"})
    if analysis.classify:
        variables["zero_one_K"] = (dims, empty(), {
            "long_name": "0-1 test for chaos: median K over random c (0 regular, 1 chaotic)", "units": "1",
            "method": "Gottwald & Melbourne 2009, correlation method, on the Poincare samples of the observable",
            "n_c": analysis.zero_one_frequencies, "seed": analysis.zero_one_seed,
            "comment": "NaN where a period was detected (the test is not needed) or the point diverged"})
        codes = sorted(MOTION_CODES)
        variables["motion"] = (dims, empty(dtype=np.int8, fill=NOT_COMPUTED), {
            "long_name": "motion type", "units": "1", "flag_values": codes,
            "flag_meanings": " ".join(MOTION_CODES[c] for c in codes),
            "comment": (f"periodic: period-n with n in variable period (1 to solver.max_period = "
                        f"{plan.solver.max_period}); rule (docs/models.md, Motion classification): chaotic "
                        f"lambda_1 > {analysis.lyapunov_tol:g} and K > {analysis.zero_one_threshold:g}, "
                        f"quasi_periodic |lambda_1| <= {analysis.lyapunov_tol:g} and K <= "
                        f"{analysis.zero_one_threshold:g}, periodic_beyond_max_period lambda_1 < "
                        f"-{analysis.lyapunov_tol:g} and K <= {analysis.zero_one_threshold:g}, unresolved when "
                        "the indicators disagree")})
    return variables, coords


def _control_template(plan: StudyPlan, empty):
    """study.control's per-point summary (gearmodels.analysis.control.summarise) over the grid and
    its per-period perturbation and distance over ``grid + ("control_step",)``."""
    dims, c = plan.grid.dims, plan.control
    n_periods = plan.solver.transient_periods + plan.solver.kept_periods
    unit = f"units of {c.parameter}"
    variables = {
        "control_capture_period": (dims, empty(dtype=np.int64, fill=-1), {
            "long_name": "first forcing period of the final stretch within the capture radius of the orbit",
            "units": "1", "comment": "counted from 0 at the start (transient periods included); -1: the final "
                                     "state lies outside the capture radius, or the point diverged"}),
        "control_captured": (dims, empty(dtype=np.int8, fill=0), {
            "long_name": f"1 if the point stayed within the capture radius for at least hold_periods = "
                         f"{c.hold_periods} forcing periods up to the end", "units": "1"}),
        "control_max_perturbation": (dims, empty(), {"long_name": f"largest |d{c.parameter}| used", "units": unit}),
        "control_final_perturbation": (dims, empty(), {
            "long_name": f"last nonzero |d{c.parameter}| of the final stretch within the capture radius",
            "units": unit, "comment": "NaN where the final state lies outside it"}),
        "control_final_distance": (dims, empty(), {
            "long_name": "Euclidean distance of the final state from the nearest orbit point", "units": "1"}),
        "control_perturbation": (dims + ("control_step",), empty((n_periods,)), {
            "long_name": f"perturbation d{c.parameter} used in the forcing period", "units": unit}),
        "control_distance": (dims + ("control_step",), empty((n_periods,)), {
            "long_name": "distance of the state at the forcing period's start from the nearest orbit point",
            "units": "1"}),
        "control_section": (dims + ("control_step", "state"),
                            empty((n_periods, len(plan.model.states)), extra_chunks=(n_periods, 1)), {
            "long_name": "state at the forcing period's start (the controlled Poincare sequence from tau = 0)",
            "units": "1", "comment": "poincare holds the kept periods only, as in every study"}),
    }
    coords = {"control_step": ("control_step", np.arange(n_periods), {
        "long_name": "forcing period counted from the start (transient periods included)"})}
    return variables, coords


def _metrics_template(plan: StudyPlan, empty):
    """The contact metrics (gearmodels/analysis/metrics.py) over ``grid + ("contact",)`` and the
    per-period force extremes over ``grid + ("cycle", "contact")``."""
    dims, kept, contacts = plan.grid.dims, plan.solver.kept_periods, plan.model.contacts
    n_contacts = len(contacts)
    variables = {}
    for name, described in METRIC_VARIABLES.items():
        attrs = {"long_name": described.long_name, "units": described.units}
        if name == "tsi":
            codes = sorted(TSI_CODES)
            variables[name] = (dims + ("contact",), empty((n_contacts,), dtype=np.int8, fill=TSI_UNKNOWN), {
                **attrs, "flag_values": codes, "flag_meanings": " ".join(TSI_CODES[c] for c in codes),
                "comment": f"{TSI_UNKNOWN}: not computed or diverged; double_sided_impacts: back-side contact in "
                           "some kept period; drive_side_impacts: the contact separates (dc1 > 0), drive side only"})
        elif described.per_period:
            variables[name] = (dims + ("cycle", "contact"), empty((kept, n_contacts)),
                               {**attrs, "comment": "per kept forcing period, refined inside the step"})
        elif name == "static_force":
            variables[name] = (dims + ("contact",), empty((n_contacts,)),
                               {**attrs, "comment": "the contact's static_force (Model.contacts) at the point's "
                                                    "parameters"})
        else:
            variables[name] = (dims + ("contact",), empty((n_contacts,)),
                               {**attrs, "comment": "over the kept periods; NaN where the point diverged"
                                                    + (" or static_force is 0" if name == "dlc" else "")})
    return variables


def _flash_template(plan: StudyPlan, empty):
    """The flash temperature (gearmodels/analysis/flash.py) over ``grid + ("contact",)``, its
    per-period mean over ``grid + ("cycle", "contact")``."""
    dims, kept, n_contacts = plan.grid.dims, plan.solver.kept_periods, len(plan.model.contacts)
    variables = {}
    for name, described in FLASH_VARIABLES.items():
        attrs = {"long_name": described.long_name, "units": described.units,
                 "comment": "NaN for a contact without a flash temperature, a point without a gear entry or a "
                            "diverged point; Blok's closed form, docs/models.md \"Flash temperature\""}
        shape = (kept, n_contacts) if described.per_period else (n_contacts,)
        variables[name] = (dims + (("cycle",) if described.per_period else ()) + ("contact",), empty(shape), attrs)
    return variables


def _coupled_template(plan: StudyPlan, empty):
    """The coupled thermal mode's settled bulk temperature rise per grid point (gearmodels/thermal.py)."""
    dims, t = plan.grid.dims, plan.thermal
    method = (f"delta_T = 0.47 X_S X_mp x the mean flash temperature (ISO/TS 6336-20), X_S = {t.lubrication_factor:g}, "
              f"X_mp = {t.contact_factor:g}; relaxation {t.relaxation:g}, settled when a step of {t.block_periods} "
              f"transient + {t.block_periods} kept periods changes it by less than {t.tolerance:g} K")
    return {
        "bulk_temperature_rise": (dims, empty(), {"long_name": "settled bulk temperature rise delta_T of the gears",
                                                  "units": "K", "method": method,
                                                  "comment": "the point is integrated at it; NaN where it diverged"}),
        "bulk_temperature_settled": (dims, empty(dtype=np.int8, fill=-1), {
            "long_name": "whether delta_T settled within study.thermal.max_iterations", "units": "1",
            "flag_values": [0, 1], "flag_meanings": "not_settled settled", "comment": "-1: not computed"}),
        "coupling_iterations": (dims, empty(dtype=np.int64, fill=-1), {
            "long_name": "iterations of the thermal coupling", "units": "1", "comment": "-1: not computed"}),
    }


def _contact_coords(plan: StudyPlan) -> dict:
    contacts = plan.model.contacts
    return {"contact": ("contact", np.array([c.name for c in contacts], dtype=object),
                        {"long_name": "contact: " + "; ".join(f"{c.name} = {c.long_name}" for c in contacts)})}


def _series_template(plan: StudyPlan):
    n_samples = plan.solver.kept_periods * plan.solver.steps_per_period
    n_state = len(plan.model.states)
    n_series = len(plan.series_points)
    data = da.full((n_series, n_samples, n_state), np.nan, chunks=(1, n_samples, n_state))
    phase = np.arange(n_samples) / plan.solver.steps_per_period
    coords = {"series_point": ("series_point", np.arange(n_series), {"long_name": "time-series point index"}),
              "sample_phase": ("sample", phase, {"long_name": "time after the transient in forcing periods",
                                                 "units": "1"})}
    for axis_i, axis in enumerate(plan.grid.axes):
        picked = [axis.values[p[axis_i]] for p in plan.series_points]
        coords[f"series_{axis.name}"] = ("series_point", np.array(picked, dtype=object if axis.cases else float),
                                         {"long_name": f"{axis.name} of the time-series point"})
    omega = point_frequencies(plan.model, plan.params, plan.grid, plan.series_points)
    units = plan.model.time_units
    coords["tau"] = (("series_point", "sample"), phase[None, :] * 2 * np.pi / omega[:, None],
                     {"long_name": "time after the transient" + (" (dimensionless)" if units == "1" else ""),
                      "units": units})
    variables = {"series": (("series_point", "sample", "state"), data,
                            {"long_name": "state time series over the kept periods at the study's series points",
                             "units": "1"})}
    outputs = plan.model.outputs
    if outputs:
        variables["series_output"] = (
            ("series_point", "sample", "output"),
            da.full((n_series, n_samples, len(outputs)), np.nan, chunks=(1, n_samples, len(outputs))),
            {"long_name": "model outputs (dynamic mesh force first) at every series sample",
             "comment": "long name and units of each output: coordinates output_long_name, output_units"})
        coords["output"] = ("output", np.array([o.name for o in outputs], dtype=object),
                            {"long_name": "model output"})
        coords["output_long_name"] = ("output", np.array([o.long_name for o in outputs], dtype=object),
                                      {"long_name": "long name of the model output"})
        coords["output_units"] = ("output", np.array([o.units for o in outputs], dtype=object),
                                  {"long_name": "units of the model output"})
    if plan.transient.outputs:
        transient_variables, transient_coords = _transient_template(plan)
        variables.update(transient_variables)
        coords.update(transient_coords)
    return variables, coords


def _transient_template(plan: StudyPlan):
    """study.transient's records over the series points (gearmodels/analysis/transient.py)."""
    transient, model = plan.transient, plan.model
    n_series = len(plan.series_points)
    units = {o.name: o.units for o in model.outputs}
    time_units = model.time_units
    mesh = model.contacts[0].long_name

    def empty(*shape, dtype=float, fill=np.nan):
        return da.full((n_series, *shape), fill, dtype=dtype, chunks=(1, *shape))

    variables = {
        "transient_max": (("series_point", "window", "transient_output"), empty(2, len(transient.outputs)), {
            "long_name": f"largest value over the first {transient.periods} forcing periods (transient) and after them "
                         "(steady)", "comment": "units: coordinate output_units of the output"}),
        "tooth_separations": (("series_point",), empty(dtype=np.int64, fill=-1), {
            "long_name": f"drive-side contact losses of the {mesh} over the series", "units": "1",
            "comment": "at the series' samples; -1: not computed"}),
        "back_contacts": (("series_point",), empty(dtype=np.int64, fill=-1), {
            "long_name": f"back-side contacts begun at the {mesh} over the series", "units": "1",
            "comment": "at the series' samples; -1: not computed"}),
        "first_separation_time": (("series_point",), empty(), {
            "long_name": f"time of the first drive-side contact loss of the {mesh}", "units": time_units,
            "comment": "NaN: none"}),
    }
    coords = {
        "window": ("window", np.array(["transient", "steady"], dtype=object),
                   {"long_name": f"transient: the first {transient.periods} forcing periods; steady: the rest"}),
        "transient_output": ("transient_output", np.array(transient.outputs, dtype=object),
                             {"long_name": "model output of transient_max",
                              "units_of_each": ", ".join(units[name] for name in transient.outputs)}),
    }
    if transient.spectrum:
        bins = plan.spectrum_bins
        frequency_units = "1" if time_units == "1" else f"1/{time_units}"
        variables["spectrum_amplitude"] = (("series_point", "spectrum_output", "frequency_bin"),
                                           empty(len(transient.spectrum), bins), {
            "long_name": f"single-sided amplitude spectrum after t = {transient.spectrum_after:g} {time_units}",
            "method": "Hann window, amplitude over the window's coherent gain, mean removed",
            "comment": "units: those of the output; NaN-padded beyond the point's own bins"})
        variables["spectrum_frequency"] = (("series_point", "frequency_bin"), empty(bins), {
            "long_name": "frequency of the spectrum's bins", "units": frequency_units})
        for name, long_name, unit in (("spectrum_peak_frequency", "frequency of the spectrum's largest bin above 0",
                                       frequency_units),
                                      ("spectrum_peak_amplitude", "amplitude of the spectrum's largest bin above 0",
                                       "units of the output")):
            variables[name] = (("series_point", "spectrum_output"), empty(len(transient.spectrum)),
                               {"long_name": long_name, "units": unit})
        coords["spectrum_output"] = ("spectrum_output", np.array(transient.spectrum, dtype=object),
                                     {"long_name": "model output of the spectrum"})
    return variables, coords


def create_or_open(path: Path, plan: StudyPlan) -> StudyPlan:
    """Create the store from the template, or check an existing one against the plan.

    An existing store keeps its own chunking (the returned plan adopts it); one made from a
    different config hash is refused.
    """
    if path.exists():
        try:
            attrs = zarr.open_group(str(path), mode="r").attrs.asdict()
        except Exception as exc:  # a directory that is not a readable store
            raise ConfigError(f"{path} exists but is not a readable zarr store ({type(exc).__name__}): "
                              "move it away or choose another results_root") from None
        if attrs.get("config_hash") != plan.config_hash:
            raise ConfigError(
                f"store {path} was made from a different config (hash {str(attrs.get('config_hash'))[:12]}, "
                f"this run {plan.config_hash[:12]}): allowed the same model, grid and solver settings, "
                "or another study.name / results_root")
        return with_store_chunking(plan, _open(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    template = build_template(plan)
    staging = path.with_name(path.name + ".creating")
    shutil.rmtree(staging, ignore_errors=True)
    encoding = {name: {"compressors": (_FAST_CODEC, CHECKSUM)} for name in template.data_vars}
    encoding.update({name: {"compressors": _COORD_CODECS} for name in template.coords})
    for name in ("period", "status", "motion"):
        if name in encoding:
            encoding[name]["fill_value"] = NOT_COMPUTED
    if "tsi" in encoding:
        encoding["tsi"]["fill_value"] = TSI_UNKNOWN
    template.to_zarr(str(staging), compute=False, mode="w-", zarr_format=3, consolidated=False, encoding=encoding)
    group = zarr.open_group(str(staging), mode="r+")
    # the chunking is how the store was cut, not what it holds: bookkeeping, not dataset attrs
    book = group.create_group(BOOKKEEPING, attributes={"chunk_shape": list(plan.grid.chunk_shape)})
    n_chunks = plan.grid.n_chunks
    book.create_array("done", shape=(n_chunks,), chunks=(1,), dtype=bool, fill_value=False, compressors=(CHECKSUM,))
    book.create_array("writes", shape=(n_chunks,), chunks=(1,), dtype=np.int32, fill_value=0,
                      compressors=(CHECKSUM,))
    _create_code_record(book, n_chunks, [code_fingerprint()])
    with warnings.catch_warnings():
        # consolidated metadata is what lets plain xarray.open_zarr open the store without a warning
        warnings.filterwarnings("ignore", "Consolidated metadata", category=UserWarning)
        zarr.consolidate_metadata(str(staging))
    staging.rename(path)  # a half-made template is never mistaken for a store
    return plan


def _create_code_record(book, n_chunks: int, fingerprints: list[dict]) -> None:
    """Per chunk, the index into ``code_fingerprints`` of the code that computed it (-1: none yet)."""
    book.create_array("code", shape=(n_chunks,), chunks=(1,), dtype=np.int16, fill_value=UNKNOWN_CODE,
                      compressors=(CHECKSUM,))
    book.attrs["code_fingerprints"] = fingerprints


def code_records(path: Path) -> tuple[list[dict], np.ndarray | None]:
    """The fingerprints a store's chunks were computed with and, per chunk, the index of its own
    (None for a store written before fingerprints were recorded)."""
    return _code_records(_open(path)[BOOKKEEPING])


def _code_records(book) -> tuple[list[dict], np.ndarray | None]:
    if "code" not in book:
        return [], None
    return list(book.attrs["code_fingerprints"]), np.asarray(book["code"][:])


def code_index_for_run(path: Path, current: dict, allow_change: bool) -> int:
    """The index under which this run records its code, refusing to resume a store whose done
    chunks another code computed unless ``allow_change`` (then the mix is recorded per chunk)."""
    book = _open(path)[BOOKKEEPING]
    fingerprints, per_chunk = _code_records(book)
    known = [f["fingerprint"] for f in fingerprints]
    if current["fingerprint"] in known:
        return known.index(current["fingerprint"])
    done = np.asarray(book["done"][:], dtype=bool)
    if done.any() and not allow_change:
        if per_chunk is None:
            what = "an earlier version of the code that recorded no fingerprint"
        else:
            latest = fingerprints[int(per_chunk[done].max())]
            what = (f"code {latest['fingerprint']} (version {latest['version']}, commit {latest['commit']}), which "
                    f"differs from this code ({current['fingerprint']}) in {describe_change(latest, current)}")
        raise ConfigError(f"store {path} holds {int(done.sum())} chunk(s) computed by {what}: resuming would mix "
                          "results of two codes; allowed another study.name or results_root for a new store, or "
                          "resume_with_changed_code=true to mix them knowingly (recorded per chunk)")
    if per_chunk is None:
        _create_code_record(book, done.size, [current])
        return 0
    book.attrs["code_fingerprints"] = fingerprints + [current]
    return len(fingerprints)


def with_store_chunking(plan: StudyPlan, group: zarr.Group) -> StudyPlan:
    """The plan with the store's own chunking, which may differ from this config's chunk_points."""
    return replace(plan, grid=replace(plan.grid, chunk_shape=tuple(group[BOOKKEEPING].attrs["chunk_shape"])))


def _open(path: Path):
    # the consolidated copy of the metadata is the template's: bookkeeping attrs change afterwards
    return zarr.open_group(str(path), mode="r+", zarr_format=3, use_consolidated=False)


def done_mask(path: Path) -> np.ndarray:
    return np.asarray(_open(path)[BOOKKEEPING]["done"][:], dtype=bool)


def is_done(path: Path, chunk_id: int) -> bool:
    return bool(_open(path)[BOOKKEEPING]["done"][chunk_id])


def write_counts(path: Path) -> np.ndarray:
    return np.asarray(_open(path)[BOOKKEEPING]["writes"][:])


def chunk_indices(array: zarr.Array, region: tuple[slice, ...] = ()) -> list[tuple[int, ...]]:
    """The index of every zarr chunk of ``array`` that a region (chunk-aligned, over the leading
    dimensions; all of the array by default) covers."""
    chunk_shape = array.metadata.chunk_grid.chunk_shape
    first = tuple(s.start // c for s, c in zip(region, chunk_shape))
    last = tuple(-(-s.stop // c) for s, c in zip(region, chunk_shape))
    ranges = [range(a, b) for a, b in zip(first, last)]
    ranges += [range(-(-n // c)) for n, c in zip(array.shape[len(region):], chunk_shape[len(region):])]
    return list(itertools.product(*ranges))


def chunk_selection(array: zarr.Array, index: tuple[int, ...]) -> tuple[slice, ...]:
    """The part of ``array`` that zarr chunk ``index`` holds."""
    return tuple(slice(i * c, min((i + 1) * c, n))
                 for i, c, n in zip(index, array.metadata.chunk_grid.chunk_shape, array.shape))


def chunk_file(path: Path, name: str, array: zarr.Array, index: tuple[int, ...]) -> Path:
    """The file of zarr chunk ``index`` of the array ``name`` of the store at ``path``."""
    return path / name / array.metadata.encode_chunk_key(index)


def chunk_files(path: Path, array: zarr.Array, name: str, region: tuple[slice, ...]) -> list[Path]:
    """The files of every zarr chunk of ``array`` that a grid region (chunk-aligned) covers."""
    return [chunk_file(path, name, array, index) for index in chunk_indices(array, region)]


def unmark_done(path: Path, chunk_ids: list[int]) -> None:
    """Clear the done mark of chunks whose data cannot be trusted, so the next run computes them
    again (their write count stays: it counts every time a chunk was written)."""
    done = _open(path)[BOOKKEEPING]["done"]
    for cid in chunk_ids:
        done[cid] = False


def _fsync(files: list[Path]) -> None:
    for file in files:
        fd = os.open(file, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_chunk(path: Path, chunk_id: int, region: tuple[slice, ...], data: dict[str, np.ndarray],
                series: dict[str, dict[int, np.ndarray]], code_index: int = 0) -> None:
    """Write one chunk's region of every gridded variable and its series points (per series
    variable, by slot), make them durable, then record the code that computed it and mark the
    chunk done. Chunks holding only the fill value are written too, so data presence is decidable."""
    group = _open(path)
    written = []
    for name, values in data.items():
        array = group[name].with_config({"write_empty_chunks": True})
        array[region + (slice(None),) * (values.ndim - len(region))] = values
        written += chunk_files(path, array, name, region)
    for name, slots in series.items():
        if not slots:  # no series point in this chunk, or a study without series
            continue
        array = group[name].with_config({"write_empty_chunks": True})
        for slot, values in slots.items():
            array[slot] = values
            written += chunk_files(path, array, name, (slice(slot, slot + 1),))
    _fsync(written)  # a done mark is never set before the data it vouches for is on disk
    book = group[BOOKKEEPING]
    book["writes"][chunk_id] = int(book["writes"][chunk_id]) + 1
    if "code" in book:
        book["code"][chunk_id] = code_index
        _fsync(chunk_files(path, book["code"], f"{BOOKKEEPING}/code", (slice(chunk_id, chunk_id + 1),)))
    book["done"][chunk_id] = True
    _fsync(chunk_files(path, book["done"], f"{BOOKKEEPING}/done", (slice(chunk_id, chunk_id + 1),)))
