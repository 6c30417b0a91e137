"""stage=explore: a study in the browser, served from its store (Panel, HoloViews, Datashader).

The page shows the bifurcation diagram of the study's frequency axis (every stored Poincare sample
of the observable, rasterised by Datashader, so millions of samples draw as one image) above the
detected period along that axis, with every other axis of the grid as a selection widget. A click
on the diagram picks the nearest grid point of the frequency axis: the detail panels then show that
point's coordinates, its stored scalars (period, status, motion type, Lyapunov exponents, contact
metrics, flash temperature, where the study computed them), its Poincare samples, and a phase
portrait and amplitude spectrum of its time series: the stored series where the study kept one
there, else integrated on demand with the study's own solver from the point's last stored Poincare
state (a state on its attractor, at forcing phase 0), so it needs no transient.

The data are read lazily (xarray on the zarr store): one panel's slice per widget change, one
point per click. The server binds to 127.0.0.1 unless told otherwise and logs its address.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from gearmodels.analysis.classify import MOTION_CODES, motion_name
from pipeline.refine import computed_points, refined_union, union_plan
from pipeline.store import stored_plan
from pipeline.views import PERIOD_LABELS, frequency_axis, nearest_computed

log = logging.getLogger("pipeline")

#: kept periods of an on-demand series: enough for a spectrum resolved to a sixteenth of the forcing
ON_DEMAND_PERIODS = 16
#: the maps over two axes, where the store has the variable
_MAPS = {"period": "detected period (-2 not computed, -1 diverged, 0 not periodic)",
         "motion": "motion type (" + ", ".join(f"{code} {motion_name(code)}" for code in MOTION_CODES) + ")"}
#: the per-point values shown beside the panels, where the store has them (per contact or exponent
#: where they have those dimensions)
_SCALARS = ("period", "status", "motion", "lyapunov", "lyapunov_per_period", "zero_one_K", "dlc", "dc1", "tsi",
            "drive_onsets", "back_onsets", "drive_impact_velocity", "back_impact_velocity", "flash_max")


class Explorer:
    """The study of ``store`` as widgets, a diagram and detail panels (:meth:`layout`)."""

    def __init__(self, store: Path):
        import holoviews as hv
        import panel as pn

        hv.extension("bokeh")
        self.store = Path(store)
        plan, plots = stored_plan(self.store)
        self.ds = refined_union(self.store)
        self.plan = union_plan(plan, self.ds)
        self.axis = frequency_axis(self.plan, plots) or self.plan.grid.axes[-1]
        self.others = [a for a in self.plan.grid.axes if a.name != self.axis.name]
        self.widgets = {a.name: pn.widgets.Select(label=a.name, options=[_label(v) for v in self.ds[a.name].values])
                        for a in self.others}
        self.state_names = list(self.ds.state.values)
        self.observable = self.state_names[self.plan.model.observable]
        self.rate = self.state_names[self.plan.model.rate]
        self.detail = pn.pane.Markdown("Click the diagram to pick a point.", css_classes=["explorer-detail"],
                                       sizing_mode="stretch_width")
        self.point_panels = pn.pane.HoloViews(None, sizing_mode="stretch_width")

    def selection(self) -> dict:
        """The grid indices of the other axes' widget values."""
        labels = {a.name: [_label(v) for v in self.ds[a.name].values] for a in self.others}
        return {name: labels[name].index(widget.value) for name, widget in self.widgets.items()}

    def diagram(self, **widget_values):
        """The diagram, period strip and maps at the widgets' values (``widget_values``: passed by
        ``pn.bind`` on every change, read back through :meth:`selection`)."""
        import holoviews as hv
        from holoviews.operation.datashader import datashade, dynspread

        selection = self.selection()
        samples = self.ds["poincare"].isel(selection).sel(state=self.observable).load()
        frequency = np.broadcast_to(samples[self.axis.name].values[:, None], samples.shape)
        points = hv.Points((frequency.ravel(), samples.values.ravel()), kdims=[self.axis.name, self.observable])
        # a sparse diagram (few points or cycles) spread up to 3 px a sample, so that it stays visible
        image = dynspread(datashade(points, width=800, height=400, cmap="black", dynamic=False),
                          threshold=0.8, max_px=3, dynamic=False).opts(
            width=800, height=400, tools=["tap"], title=self._title(selection))
        hv.streams.Tap(source=image, x=None, y=None).add_subscriber(lambda x, y: self.pick(x))
        period = self.ds["period"].isel(selection).load()
        period = period[self.computed(selection)]
        strip = hv.Curve((period[self.axis.name].values, period.values), self.axis.name, "period").opts(
            width=800, height=150, interpolation="steps-mid")
        panels = image + strip
        for name, title in _MAPS.items():
            if self.others and name in self.ds:
                panels += self.grid_map(name, title, selection)
        return panels.cols(1)

    def grid_map(self, name: str, title: str, selection: dict):
        """``name`` (period or motion code) over the frequency axis and the first other axis (its
        widget aside), at the other widgets' values: the panels of period_map.png and motion_map.png."""
        import holoviews as hv

        rows = self.others[0].name
        values = self.ds[name].isel({k: v for k, v in selection.items() if k != rows}).load()
        values = values.transpose(rows, self.axis.name)
        values = values.copy(data=nearest_computed(self.ds, {k: v for k, v in selection.items() if k != rows},
                                                   (rows, self.axis.name), values.values))
        labels = [_label(v) for v in values[rows].values]
        return hv.QuadMesh((values[self.axis.name].values, np.arange(len(labels)), values.values),
                           [self.axis.name, rows], name).opts(
            width=800, height=220, cmap="tab20", colorbar=True, clim=(int(values.min()), max(int(values.max()), 1)),
            yticks=list(enumerate(labels)), title=title)

    def computed(self, selection: dict) -> np.ndarray:
        """Which values of the frequency axis hold a computed point at ``selection`` (in a refined
        store, the points refined for other combinations of the axes do not)."""
        return computed_points(self.ds).isel(selection).transpose(self.axis.name).values

    def _title(self, selection: dict) -> str:
        return ", ".join(f"{name} = {self.widgets[name].value}" for name in selection) or self.plan.study

    def pick(self, x) -> dict | None:
        """Show the grid point nearest the frequency ``x`` in the current selection; returns its
        coordinates and stored scalars (what the detail panel shows)."""
        if x is None:
            return None
        import holoviews as hv

        selection = self.selection()
        candidates = np.flatnonzero(self.computed(selection))
        nearest = candidates[np.abs(self.ds[self.axis.name].values[candidates] - x).argmin()]
        index = {**selection, self.axis.name: int(nearest)}
        point = self.ds.isel(index)
        shown = {name: _label(point[name].values) for name in self.plan.grid.dims}
        scalars = {name: point[name].values for name in _SCALARS if name in self.ds and point[name].ndim <= 1}
        shown.update({name: _format(v) for name, v in scalars.items()})
        period = int(scalars["period"])
        shown["period"] += f" ({PERIOD_LABELS[period]})" if period in PERIOD_LABELS else ""
        if "motion" in shown:
            shown["motion"] = motion_name(int(scalars["motion"]))
        poincare = point["poincare"].load()
        series, source = self.series(tuple(index[d] for d in self.plan.grid.dims))
        shown["series"] = source
        x_series = series[:, self.state_names.index(self.observable)]
        v_series = series[:, self.state_names.index(self.rate)]
        steps = self.plan.solver.steps_per_period
        spectrum = np.abs(np.fft.rfft(x_series - x_series.mean())) * 2.0 / x_series.size
        harmonics = np.arange(spectrum.size) * steps / x_series.size
        self.detail.object = "\n".join(f"* **{name}** = {value}" for name, value in shown.items())
        self.point_panels.object = (
            hv.Scatter((poincare.sel(state=self.observable).values, poincare.sel(state=self.rate).values),
                       self.observable, self.rate).opts(title="Poincare samples", width=300, height=280, size=4)
            + hv.Curve((x_series, v_series), self.observable, self.rate).opts(
                title="phase portrait", width=300, height=280)
            + hv.Curve((harmonics, spectrum), "frequency / forcing frequency", f"|{self.observable}|").opts(
                title="amplitude spectrum", width=300, height=280, xlim=(0, 6)))
        return shown

    def series(self, index: tuple[int, ...]) -> tuple[np.ndarray, str]:
        """The point's time series of the states ``(n, n_state)``: stored, or integrated on demand."""
        if index in self.plan.series_points:
            slot = self.plan.series_points.index(index)
            return self.ds["series"].isel(series_point=slot).values, "stored series"
        from pipeline.plan import solver_settings

        region = tuple(slice(i, i + 1) for i in index)
        values, solver_values = self.plan.grid.lane_values(region)
        solver = self.plan.solver_for({k: v[0].item() for k, v in solver_values.items()})
        integrator, settings = solver_settings(solver)
        settings = dataclasses.replace(settings, transient_periods=0, kept_periods=ON_DEMAND_PERIODS)
        start = self.ds["poincare"].isel(dict(zip(self.plan.grid.dims, index))).isel(cycle=-1).values[:, None]
        out = integrator.integrate_lanes(self.plan.model, {**self.plan.params, **values}, settings, start,
                                         series_lanes=[0])
        return out.series[0], "integrated on demand"

    def layout(self):
        import panel as pn

        diagram = pn.bind(self.diagram, **self.widgets)
        return pn.Column(f"## {self.plan.study}", pn.Row(*self.widgets.values()), pn.pane.HoloViews(diagram),
                         pn.Row(self.point_panels), self.detail, sizing_mode="stretch_width")


def _label(value) -> str:
    value = np.asarray(value).item()
    return value if isinstance(value, str) else f"{float(value):.6g}"


def _format(value) -> str:
    value = np.asarray(value)
    if value.ndim:
        return ", ".join(f"{float(v):.6g}" for v in value)
    return f"{float(value):.6g}" if value.dtype.kind == "f" else str(value.item())


def serve(store: Path, address: str = "127.0.0.1", port: int = 5006):
    """Serve the explorer of ``store`` until interrupted; logs its address first."""
    import panel as pn

    server = pn.serve(lambda: Explorer(store).layout(), address=address, port=port, show=False, start=False,
                      title=f"{Path(store).parent.name} explorer")
    log.info("explorer of %s at http://%s:%d/", store, address, server.port)
    server.start()
    server.io_loop.start()
