"""The tank view beside the phase portraits: the free surface in 3D, the top view of η and the unrolled wall.

- 3D: the tank (wall, and the baffle ring when there is one, as lines and patches) with the surface coloured by η
  and lit by its slope, an orthographic projection that the browser draws and turns when dragged (double-click turns
  it back). The surface is one raster of the figure's pixels (two z-buffered triangles per cell of the grid), so a
  frame repaints one image instead of hundreds of polygons.
- Top view: η over the disc (a raster interpolated between the grid's nodes), the crest's direction as a ray.
- Unrolled wall: η(a, θ, t) over the last :data:`~app.surface_data.WALL_PERIODS` forcing periods up to the shown
  time, time upwards; a planar wave shows a standing pattern, a swirl diagonal stripes. Its crest's motion is
  stated in words below it.
All three share one colour scale, symmetric about the mean level (±max|η| of the history, red above); the browser
colours their RGBA pixels with the colour mapper that the top view's colour bar shows.

The browser computes each frame from the mode shapes and the history columns the other plots already hold
(``tank_view.js``), so scrubbing and the live animation cost no server round trip: a recompute history is scrubbed
and played with the player; in run-live mode the surface follows the live run. Why not Plotly's WebGL surface:
in headless Chromium here it drew 1–2 frames a second and slowed the page's other plots to the same rate; nor
Bokeh patches for the 3D surface: repainting 576 of them held it to 7–9 frames a second (``bench_tank_view.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import panel as pn
from bokeh.models import (
    ColorBar,
    ColumnDataSource,
    CustomJS,
    FixedTicker,
    ImageRGBA,
    LinearColorMapper,
    MultiLine,
    Patches,
    Range1d,
    Text,
)
from bokeh.palettes import RdBu11, interp_palette
from bokeh.plotting import figure

from ..session import AppSession
from ..surface_data import WALL_PERIODS, crest_text, validity_text, wall_window
from .plotting import AxisStyle, add_axis, add_glyph

RENDERER = Path(__file__).with_name("tank_view.js").read_text(encoding="utf-8")
"""The browser side: a CustomJS body that draws a frame (see its header)."""

PALETTE = tuple(interp_palette(RdBu11, 256))
"""Blue below the mean level, white at it, red above."""

VIEW_3D = (340, 270)
TOP_FRAME = 250
WALL_SIZE = (340, 200)
"""Pixels: the 3D figure (its ranges are its pixels), the top view's square frame, the unrolled wall's figure."""

TOP_PIXELS = 120
"""Pixels of the top view's raster across the tank (each interpolated between the grid's four nearest nodes)."""

WALL_ROWS = 200
"""Time rows of the unrolled wall (25 per period over 8 periods)."""

FIGURES = ("tank-3d", "tank-top", "tank-wall")
"""Names of the three figures (the benchmark and the browser tests find them by these)."""

SCRUBBER = "tank-scrubber"
"""CSS class of the player's model, by which the renderer finds it (``SCRUBBER`` in ``tank_view.js``)."""

PLAY_RATE = 4.0
"""Nondimensional time the player advances per second of playback (about half a forcing period)."""
PLAY_INTERVAL_MS = 50


def _empty(*columns: str) -> ColumnDataSource:
    return ColumnDataSource({c: [] for c in columns})


def _bare(width: int, height: int, **options) -> figure:
    """Return a figure without tools, toolbar, axes or grid (the 3D figure: ranges in pixels)."""
    borders = {f"min_border_{side}": options.pop(f"min_border_{side}", 0) for side in ("left", "right", "top", "bottom")}
    fig = figure(width=width, height=height, tools="", toolbar_location=None, x_axis_type=None, y_axis_type=None,
                 title=None, outline_line_color=None, **borders, **options)
    fig.grid.visible = False
    return fig


class TankView:
    """One page's tank view, drawn from the session's :class:`~app.tank.TankFeed`: :attr:`panel` (the figures, the
    crest's motion, the player and the grid inputs) and :attr:`validity` (the line shown with the run's summary)."""

    def __init__(self, session: AppSession):
        self.feed = feed = session.tank
        self.state = session.state
        self.mapper = LinearColorMapper(palette=PALETTE, low=-1e-3, high=1e-3)
        self.basis = _empty("surface", "wall", "r", "theta", "names")
        self.settings = _empty("depth", "baffle_inner", "baffle_depth", "limit", "window", "live")
        self.image = ColumnDataSource({"image": [np.zeros((WALL_ROWS, 1), dtype=np.uint32)]})
        self.outline = _empty("xs", "ys", "dash")
        self.player = pn.widgets.Player(label="Scrub the history (sample)", start=0, end=1, value=0, width=VIEW_3D[0],
                                        interval=PLAY_INTERVAL_MS, loop_policy="once", show_loop_controls=False,
                                        visible_buttons=["first", "previous", "pause", "play", "next", "last"],
                                        scale_buttons=0.8, height=70, margin=(0, 5), css_classes=[SCRUBBER])
        sources = {"history": session.source, "basis": self.basis, "settings": self.settings, "image": self.image}
        figures, drawn = self._figures()
        args = {**sources, **drawn, "mapper": self.mapper}  # the names tank_view.js uses
        renderer = CustomJS(args=args, code=RENDERER)
        for source in (session.source, self.basis, self.settings):
            source.js_on_change("data", renderer)
        session.source.js_on_change("streaming", renderer)
        for event in ("panstart", "pan", "doubletap"):
            drawn["fig3d"].js_on_event(event, renderer)
        self.player.jscallback(args=args, value=RENDERER)
        self.player.param.watch(lambda event: setattr(feed, "index", event.new), "value")
        self._watchers = []
        self.crest = pn.pane.Markdown("", margin=(0, 10), styles={"font-size": "0.9em"}, width=VIEW_3D[0])
        self.validity = pn.pane.Markdown("", margin=(0, 10), styles={"font-size": "0.9em"}, sizing_mode="stretch_width")
        inputs = pn.Row(*(pn.widgets.IntInput.from_param(feed.param[name], width=90) for name in ("n_r", "n_theta")),
                        pn.widgets.FloatInput.from_param(feed.param.goto, width=110, placeholder="t"))
        title = pn.pane.Markdown("**The tank**: drag the 3D view to turn it, double-click to turn it back",
                                 margin=(0, 10), styles={"font-size": "0.9em"})
        self.recompute_controls = pn.Column(self.player, inputs, margin=0)
        self.panel = pn.Column(title, *(pn.pane.Bokeh(f, margin=(0, 5)) for f in figures), self.crest,
                               self.recompute_controls, width=VIEW_3D[0] + 10, visible=feed.param.shown)
        self._watchers = [feed.param.watch(self._show_basis, "basis"),
                          feed.param.watch(self._show_settings, ["shape", "report", "live"]),
                          feed.param.watch(self._show_samples, ["samples", "index", "dt"]),
                          feed.param.watch(self._show_texts, "report")]
        feed.attach()
        self._show_basis()
        self._show_settings()
        self._show_samples()
        self._show_texts()
        feed.dispatch(self._show_settings)  # once the browser has the figures, so that it draws the first frame

    def detach(self) -> None:
        """Stop following the feed (a view for a new history source replaces this one)."""
        for watcher in self._watchers:
            self.feed.param.unwatch(watcher)
        self._watchers = []

    # the figures -------------------------------------------------------------------------------------------
    def _figures(self):
        """Return the three figures and the sources the renderer draws into (by the names it uses)."""
        drawn = {name: _empty(*columns) for name, columns in {
            "under": ("xs", "ys", "color", "alpha"), "liquid": ("xs", "ys"), "under_lines": ("xs", "ys", "color"),
            "over": ("xs", "ys"), "trace": ("xs", "ys"), "crest": ("xs", "ys")}.items()}
        drawn["shaded"] = ColumnDataSource({"image": [np.zeros(VIEW_3D[::-1], dtype=np.uint32)]})
        drawn["top"] = ColumnDataSource({"image": [np.zeros((TOP_PIXELS, TOP_PIXELS), dtype=np.uint32)]})
        drawn["label"] = ColumnDataSource({"x": [8], "y": [VIEW_3D[1] - 8], "text": [""]})
        fig3d = _bare(*VIEW_3D, x_range=Range1d(0, VIEW_3D[0]), y_range=Range1d(0, VIEW_3D[1]), name=FIGURES[0])
        add_glyph(fig3d, drawn["under"], Patches(xs="xs", ys="ys", fill_color="color", fill_alpha="alpha", line_color=None))
        add_glyph(fig3d, drawn["liquid"], Patches(xs="xs", ys="ys", fill_color="#4a90c2", fill_alpha=0.22, line_color=None))
        add_glyph(fig3d, drawn["under_lines"], MultiLine(xs="xs", ys="ys", line_color="color", line_width=1.0))
        add_glyph(fig3d, drawn["shaded"], ImageRGBA(image="image", x=0, y=0, dw=VIEW_3D[0], dh=VIEW_3D[1]))
        add_glyph(fig3d, drawn["over"], MultiLine(xs="xs", ys="ys", line_color="#5b6770", line_width=1.2))
        add_glyph(fig3d, drawn["trace"], MultiLine(xs="xs", ys="ys", line_color="#1f4e79", line_width=2.0))
        add_glyph(fig3d, drawn["label"], Text(x="x", y="y", text="text", text_baseline="top", text_font_size="12px",
                                              text_color="#333333"))
        top = _bare(None, None, frame_width=TOP_FRAME, frame_height=TOP_FRAME, x_range=Range1d(-0.56, 0.56),
                    y_range=Range1d(-0.56, 0.56), min_border_left=45, min_border_right=10, name=FIGURES[1])
        add_glyph(top, drawn["top"], ImageRGBA(image="image", x=-0.5, y=-0.5, dw=1.0, dh=1.0))
        add_glyph(top, self.outline, MultiLine(xs="xs", ys="ys", line_color="#4d4d4d", line_dash="dash", line_width=1.2))
        add_glyph(top, drawn["crest"], MultiLine(xs="xs", ys="ys", line_color="#1f4e79", line_width=2.5))
        top.add_layout(ColorBar(color_mapper=self.mapper, title="η (d)", width=10, padding=4, label_standoff=4,
                                ticker=FixedTicker(ticks=[]), major_label_text_font_size="10px"), "right")
        self.colorbar = top.right[0]
        wall = _bare(*WALL_SIZE, x_range=Range1d(0, 360), y_range=Range1d(-WALL_PERIODS, 0), min_border_left=45,
                     min_border_bottom=40, name=FIGURES[2])
        add_axis(wall, AxisStyle(ticker=FixedTicker(ticks=[0, 90, 180, 270, 360])), 0, "θ (degrees from X)")
        add_axis(wall, AxisStyle(ticker=FixedTicker(ticks=list(range(-WALL_PERIODS, 1, 2)))), 1, "periods before t")
        self.wall_glyph = ImageRGBA(image="image", x=0, y=-WALL_PERIODS, dw=360, dh=WALL_PERIODS)
        add_glyph(wall, self.image, self.wall_glyph)
        self.wall_figure = wall
        return (fig3d, top, wall), {**drawn, "fig3d": fig3d}

    # what the feed says --------------------------------------------------------------------------------------
    def _show_basis(self, *_events) -> None:
        basis = self.feed.basis
        if basis is None:
            return
        n = basis.grid.theta.size
        with pn.io.hold():
            if self.image.data["image"][0].shape != (WALL_ROWS, n):
                half = 180.0 / n
                self.wall_glyph.x = -half
                self.wall_figure.x_range.update(start=-half, end=360 - half)
                self.image.data = {"image": [np.zeros((WALL_ROWS, n), dtype=np.uint32)]}
            self.basis.data = {"surface": [basis.surface], "wall": [basis.wall], "r": [basis.grid.r],
                               "theta": [basis.grid.theta], "names": [list(basis.names)]}

    def _show_settings(self, *_events) -> None:
        feed, shape, report = self.feed, self.feed.shape, self.feed.report
        if shape is None:
            return
        with pn.io.hold():
            if report is not None:
                self._show_limit(max(report.limit, 1e-6), keep_slightly_larger=feed.live)
            window = report.window if report is not None else wall_window(self.state.nu_x)
            baffle = (np.nan, np.nan) if shape.baffle_inner is None else (shape.baffle_inner, shape.baffle_depth)
            self.settings.data = {"depth": [shape.depth], "baffle_inner": [baffle[0]], "baffle_depth": [baffle[1]],
                                  "limit": [self.mapper.high], "window": [window], "live": [feed.live]}
            circle = np.linspace(0, 2 * np.pi, 121)
            rings = [(0.5, "solid")] + ([(shape.baffle_inner, "dashed")] if shape.baffle_inner is not None else [])
            self.outline.data = {"xs": [r * np.cos(circle) for r, _ in rings] + [np.array([-0.56, 0.56])],
                                 "ys": [r * np.sin(circle) for r, _ in rings] + [np.zeros(2)],
                                 "dash": [d for _, d in rings] + ["dotted"]}
            self.recompute_controls.visible = not feed.live

    def _show_limit(self, limit: float, keep_slightly_larger: bool) -> None:
        """Set the colour scale to ±``limit``; live, a limit up to 2 % below the shown one is not sent."""
        if keep_slightly_larger and 0.98 * self.mapper.high <= limit <= self.mapper.high:
            return
        step = 10.0 ** (np.floor(np.log10(limit)) - 1)
        rounded = float(np.floor(limit / step) * step)  # two digits, inside the scale
        self.mapper.update(low=-limit, high=limit)
        self.colorbar.ticker.ticks = [-rounded, 0.0, rounded]

    def _show_samples(self, *_events) -> None:
        feed = self.feed
        step = max(1, round(PLAY_RATE * PLAY_INTERVAL_MS / 1000 / feed.dt))
        self.player.param.update(end=max(feed.samples - 1, 1), value=feed.index, step=step, disabled=feed.samples < 2)

    def _show_texts(self, *_events) -> None:
        report = self.feed.report
        validity = validity_text(report.validity) if report is not None else ""
        crest = crest_text(report.crest) if report is not None else ""
        if self.validity.object != validity:
            self.validity.object = validity
        if self.crest.object != crest:
            self.crest.object = crest


class TankSlots:
    """Where the tank view goes on the page: :attr:`panel` beside the phase portraits and :attr:`validity` under the
    run's summary, empty until the view is built (see :func:`tank_view`)."""

    def __init__(self, session: AppSession):
        self.panel = pn.Column(width=VIEW_3D[0] + 10, margin=0, visible=session.tank.param.shown)
        self.validity = pn.Column(sizing_mode="stretch_width", margin=0)
        self.view: TankView | None = None

    def fill(self, session: AppSession) -> None:
        """Build the tank view into the slots (once)."""
        if self.view is not None:
            return
        with pn.config.set(design=None):  # styled by the template like the page's first contents (cf. deferred_card)
            self.view = TankView(session)
        self.panel.objects = [self.view.panel]
        self.validity.objects = [self.view.validity]

    def rebuild(self, session: AppSession) -> None:
        """Build the view again if it was built: a run of another mode set comes in a new history source, whose
        columns the browser reads (a view not yet built will be built on the new one)."""
        if self.view is None:
            return
        self.view.detach()
        self.view = None
        self.fill(session)


def tank_view(session: AppSession) -> TankSlots:
    """Return the tank view of ``session``'s page (see the module docstring), built once the page is shown.

    A page load then sends the rest of the page without waiting for the tank's figures and widgets (about a third
    of the Simulation tab's models); they follow a moment later. Outside a served page it is built at once.
    """
    slots = TankSlots(session)
    pn.state.onload(lambda: slots.fill(session))
    session.param.watch(lambda _event: slots.rebuild(session), "coordinates")
    return slots
