"""One scan of every sensor over the map, and the ipywidgets panel around it.

Book chapter *The simulated world*. :func:`plot_world_scan` is a plain
function of its parameters: it places the robot at a pose, takes one
simulated reading of each enabled sensor with the thesis §3.3 noise model
(:mod:`msslam_teach.sim.sensors`), and draws the readings over the map.
:func:`world_panel` wraps it in checkboxes and sliders
(``continuous_update=False``) that redraw into an ``Output`` widget; the
tests drive it by setting widget values.
"""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np

from msslam_teach.sim import sensors as simsensors
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.world.builtin import load_map
from msslam_teach.world.geometry import wrap_angle

PANEL_SENSORS = ("ir", "joist", "light", "compass")

# Artist ids (``artist.get_gid()``) of what plot_world_scan draws, so tests and
# readers can find each sensor's marks on the axes.
GID_IR_BEAMS = "ir-beams"
GID_IR_POINTS = "ir-points"
GID_JOIST = "joist-reading"
GID_LIGHT = "light-ray"
GID_COMPASS = "compass-arrow"


def _check_sensors(sensors) -> tuple:
    if isinstance(sensors, str):
        sensors = tuple(s for s in sensors.split(",") if s)
    sensors = tuple(sensors)
    for s in sensors:
        if s not in PANEL_SENSORS:
            raise ValueError(f"unknown sensor {s!r} for the world panel; expected some of {', '.join(PANEL_SENSORS)}")
    return sensors


def _check_pose(pose, world) -> np.ndarray:
    if pose is None:
        return np.array(world.start, dtype=float)
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise ValueError(f"pose must be three finite numbers [x, y, theta], got {pose.tolist()!r}")
    return pose


def simulate_readings(world, pose, sensors=PANEL_SENSORS, noise: NoiseConfig | None = None, seed=0) -> dict:
    """One reading of each sensor in ``sensors`` at ``pose`` (thesis §3.3.2).

    Each sensor draws from its own stream spawned from ``seed``, so turning
    one sensor off (or changing its noise) leaves the others' readings as
    they were.

    Parameters
    ----------
    world : WorldMap
    pose : (3,) array
        ``[x, y, theta]``, inches and radians.
    sensors : tuple of str
        Some of ``ir, joist, light, compass``.
    noise : NoiseConfig
    seed : int

    Returns
    -------
    dict
        ``{sensor: data}``; ``ir`` → :class:`~msslam_teach.io.types.RangeScan`,
        ``joist`` → float, ``light`` → bearing relative to the heading (rad)
        or ``None`` out of range, ``compass`` → heading (rad).
    """
    sensors = _check_sensors(sensors)
    noise = noise or NoiseConfig()
    streams = np.random.SeedSequence(seed).spawn(len(PANEL_SENSORS))
    rngs = {name: np.random.default_rng(ss) for name, ss in zip(PANEL_SENSORS, streams)}
    functions = {
        "ir": simsensors.ir_scan,
        "joist": simsensors.joist_reading,
        "light": simsensors.light_bearing,
        "compass": simsensors.compass_heading,
    }
    return {name: functions[name](pose, world, noise, rngs[name]) for name in PANEL_SENSORS if name in sensors}


PLACES = {
    "centre": (50.0, 55.0, 20.0),
    "beside the box": (85.0, 35.0, 180.0),
    "lower-left corner": (5.0, 5.0, 45.0),
}
"""Poses ``(x in, y in, heading deg)`` of the twin's "place" control: the
chapter's pose, facing the box from 13 in away, and the corner where the
beacon (80, 80) is beyond the light sensor's 100-in range."""


class WorldFigure:
    """The map and one scan of every enabled sensor, redrawn in place.

    The room is drawn once; every sensor has its artists from the start
    (hidden while the sensor is off), and :meth:`update` simulates the
    readings and swaps their data. The IR beams are one
    ``LineCollection`` (red, translucent) with red dots at their ends; the
    joist reading a ring round the robot (filled brown over a joist, hollow
    otherwise); the light bearing a dashed gold ray; the compass a wide
    green arrow with a black edge beside the thin blue true-heading arrow.

    Parameters
    ----------
    map : str or WorldMap
    ax : matplotlib axes, optional
        Draw here; a figure of its own otherwise (legend to the right).
    blit : bool
        Render the room once and only the readings after (the live panel).
    """

    def __init__(self, map="default", ax=None, blit: bool = True):
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection

        from msslam_teach.viz.plots import InPlaceCanvas, plot_map

        self.world = load_map(map)
        if ax is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(7.5, 5.5), dpi=80)
            ax = fig.add_axes((0.08, 0.09, 0.6, 0.84))
        self.ax, self.fig = ax, ax.figure
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        plot_map(self.world, ax=ax, route=False)
        self.beams = LineCollection(np.zeros((0, 2, 2)), colors="tab:red", linewidths=0.4, alpha=0.35)
        self.beams.set_gid(GID_IR_BEAMS)
        ax.add_collection(self.beams, autolim=False)
        (self.dots,) = ax.plot([], [], ".", color="tab:red", ms=3, label="IR end points")
        self.dots.set_gid(GID_IR_POINTS)
        self.ring = plt.Circle((0.0, 0.0), 3.0, fill=False, facecolor="#8b5a2b", edgecolor="#8b5a2b", lw=2, alpha=0.8, zorder=4, label="joist (filled: on one)")
        self.ring.set_gid(GID_JOIST)
        ax.add_patch(self.ring)
        (self.ray,) = ax.plot([], [], "--", color="goldenrod", lw=1.5, label="light bearing")
        self.ray.set_gid(GID_LIGHT)
        self.compass = ax.arrow(
            0.0,
            0.0,
            1.0,
            0.0,
            width=0.6,
            head_width=2.5,
            facecolor="tab:green",
            edgecolor="black",
            lw=0.5,
            length_includes_head=True,
            zorder=5,
            label="compass",
        )
        self.compass.set_gid(GID_COMPASS)
        (self.robot,) = ax.plot([], [], "o", color="tab:blue", zorder=6)
        self.heading = ax.arrow(0.0, 0.0, 1.0, 0.0, head_width=1.5, color="tab:blue", length_includes_head=True, zorder=6, label="true heading")
        self.legend, self.legend_for = None, None
        self.canvas.moving(self.beams, self.dots, self.ring, self.ray, self.compass, self.robot, self.heading, ax.title)
        self.readings = None

    def update(
        self,
        pose=None,
        sensors=PANEL_SENSORS,
        ir_sigma: float = 1.0,
        light_sigma: float = 0.1,
        compass_sigma: float = 0.05,
        joist_sigma: float = 0.0,
        seed: int = 0,
    ) -> dict:
        """Simulate one reading of each sensor in ``sensors`` at ``pose`` and draw them.

        Returns the readings of :func:`simulate_readings` plus ``ir_points``.
        """
        world = self.world
        pose = _check_pose(pose, world)
        sensors = _check_sensors(sensors)
        noise = NoiseConfig(ir_sigma=ir_sigma, light_sigma=light_sigma, compass_sigma=compass_sigma, joist_sigma=joist_sigma)
        readings = simulate_readings(world, pose, sensors, noise, seed)
        x, y, th = pose
        notes, handles = [], []

        points = np.zeros((0, 2))
        if "ir" in readings:
            points = readings["ir"].endpoints(pose)
            self.beams.set_segments(np.stack([np.broadcast_to(pose[:2], points.shape), points], axis=1))
            self.dots.set_data(points[:, 0], points[:, 1])
            handles.append(self.dots)
            notes.append(f"IR {len(points)}/{readings['ir'].ranges.size} beams")
        self.beams.set_visible("ir" in readings)
        self.dots.set_visible("ir" in readings)
        readings["ir_points"] = points

        if "joist" in readings:
            value = readings["joist"]
            self.ring.set_center((x, y))
            self.ring.set_fill(bool(value > 0.5))
            handles.append(self.ring)
            notes.append(f"joist {value:.2f}")
        self.ring.set_visible("joist" in readings)

        bearing = readings.get("light")
        if "light" in readings:
            handles.append(self.ray)
            if bearing is None:
                notes.append("light: none")
            else:
                length = float(np.hypot(*(world.beacon - pose[:2])))
                direction = th + bearing
                self.ray.set_data([x, x + length * np.cos(direction)], [y, y + length * np.sin(direction)])
                notes.append(f"light {np.degrees(bearing):.1f}°")
        self.ray.set_visible(bearing is not None)

        if "compass" in readings:
            heading = readings["compass"]
            self.compass.set_data(x=x, y=y, dx=12 * np.cos(heading), dy=12 * np.sin(heading))
            handles.append(self.compass)
            error = np.degrees(float(wrap_angle(heading - th)))
            notes.append(f"compass {error:+.1f}° off")
        self.compass.set_visible("compass" in readings)

        self.robot.set_data([x], [y])
        self.heading.set_data(x=x, y=y, dx=8.0 * np.cos(th), dy=8.0 * np.sin(th))
        handles.append(self.heading)
        self.ax.set_title(" · ".join(notes) if notes else "no sensors", fontsize=9)
        # the legend (outside the axes, nothing covers it) names the sensors
        # that are on: it changes, and needs a full render, only with them
        if self.legend is None or self.legend_for != sensors:
            if self.legend is not None:
                self.legend.remove()
            self.legend = self.ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
            self.legend_for = sensors
            self.canvas.invalidate()
        self.readings = readings
        return readings

    def png(self) -> bytes:
        return self.canvas.png()


def plot_world_scan(
    map="default",
    pose=None,
    sensors=PANEL_SENSORS,
    ir_sigma: float = 1.0,
    light_sigma: float = 0.1,
    compass_sigma: float = 0.05,
    joist_sigma: float = 0.0,
    seed: int = 0,
    ax=None,
):
    """Draw the map and one simulated scan of every enabled sensor.

    The IR scanner's beams and end points (out-of-range beams are not drawn),
    the joist reading (a ring around the robot, filled brown over a joist),
    the light sensor's bearing as a dashed ray towards where it sees the
    beacon, and the compass heading as a green arrow next to the true
    heading (blue). The artists of a sensor that is off are hidden.

    Parameters
    ----------
    map : str or WorldMap
        ``default``, ``tight``, ``rotated``, a map file path, or a map.
    pose : (3,) array, optional
        Robot pose ``[x, y, theta]`` (in, rad); the map's start pose if None.
    sensors : tuple of str or comma-separated str
        Which of ``ir, joist, light, compass`` to simulate and draw.
    ir_sigma, light_sigma, compass_sigma, joist_sigma : float
        Noise of each sensor (in, rad, rad, reading units); §3.3 defaults.
    seed : int
        Seed of the sensor noise.
    ax : matplotlib axes, optional
        Draw here; a new (pyplot) figure otherwise.

    Returns
    -------
    fig, ax, readings
        The figure and axes drawn on, and ``readings``: the dict of
        :func:`simulate_readings` plus ``ir_points``, the ``(K, 2)`` IR end
        points drawn (empty when IR is off).
    """
    import matplotlib.pyplot as plt

    world = load_map(map)
    # check before a figure is made
    _check_pose(pose, world)
    _check_sensors(sensors)
    NoiseConfig(ir_sigma=ir_sigma, light_sigma=light_sigma, compass_sigma=compass_sigma, joist_sigma=joist_sigma)
    if ax is None:
        fig = plt.figure(figsize=(7.5, 5.5))
        ax = fig.add_axes((0.08, 0.09, 0.6, 0.84))
    f = WorldFigure(world, ax=ax, blit=False)
    readings = f.update(pose, sensors, ir_sigma, light_sigma, compass_sigma, joist_sigma, seed)
    return f.fig, f.ax, readings


_TWIN_FIGURES: dict = {}


def draw_world_frame(
    map="default",
    place="centre",
    sensors=PANEL_SENSORS,
    ir_sigma: float = 1.0,
    light_sigma: float = 0.1,
    compass_sigma: float = 0.05,
    joist_sigma: float = 0.0,
    seed: int = 0,
):
    """One frame of :func:`world_twin`: the robot at one of :data:`PLACES`.

    One :class:`WorldFigure` per process and map is redrawn for every frame
    (the room is rendered once). Returns the encoded
    :class:`~msslam_teach.viz.twin.Frame` with its alt text
    (:func:`describe_world`).
    """
    from msslam_teach.viz.plots import encode_frame

    if place not in PLACES:
        raise ValueError(f"place {place!r} is not known; expected one of {', '.join(PLACES)}")
    f = _TWIN_FIGURES.get(map) if isinstance(map, str) else None
    if f is None:
        f = WorldFigure(map)
        if isinstance(map, str):
            _TWIN_FIGURES[map] = f
    x, y, deg = PLACES[place]
    readings = f.update(np.array([x, y, np.radians(deg)]), sensors, ir_sigma, light_sigma, compass_sigma, joist_sigma, seed)
    alt = describe_world({"place": place, "ir_sigma": ir_sigma, "light_sigma": light_sigma}, (f.fig, readings, f.world))
    return encode_frame(f.canvas, alt)


def describe_world(values: dict, result) -> str:
    """Alt text of one world-panel frame: where the robot is and what each sensor read."""
    readings = result[1]
    x, y, deg = PLACES[values["place"]]
    parts = [f"The room with its walls, joists (shaded stripes) and the beacon; the robot at ({x:g}, {y:g}) in, facing {deg:g}°."]
    if "ir" in readings:
        n, total = len(readings["ir_points"]), readings["ir"].ranges.size
        parts.append(
            f"IR σ {values['ir_sigma']:g} in: {n} of {total} beams hit a wall within range, their end points "
            + ("exactly on the walls." if values["ir_sigma"] == 0 else f"scattered by about {values['ir_sigma']:g} in about the walls.")
        )
    if "joist" in readings:
        parts.append("The joist ring is " + ("filled: the robot is over a joist." if readings["joist"] > 0.5 else "hollow: no joist below."))
    if "light" in readings:
        b = readings["light"]
        if b is None:
            parts.append("No light ray: the beacon is beyond the sensor's range.")
        else:
            bx, by = result[2].beacon
            true = float(wrap_angle(np.arctan2(by - y, bx - x) - np.radians(deg)))
            parts.append(f"Light σ {values['light_sigma']:g} rad: the dashed ray points {np.degrees(abs(float(wrap_angle(b - true)))):.0f}° off the beacon.")
    if "compass" in readings:
        parts.append(f"The compass arrow is {abs(np.degrees(float(wrap_angle(readings['compass'] - np.radians(deg))))):.0f}° off the true heading.")
    return " ".join(parts)


def world_twin(map="default"):
    """The kernel-free twin of :func:`world_panel`: 3 places × 4 IR noise levels × 2 light noise levels.

    The places show a scan in the open, a scan blocked by the box, and the
    corner where the beacon is out of range; the IR levels run from an
    ideal scanner through the thesis' σ = 1 in (§3.3.2) to 5 in, where the
    corners blur; the light levels are the thesis' 0.1 rad and 0.5 rad.
    """
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import select, slider

    return in_process_twin(
        draw_world_frame,
        [
            select("place", tuple(PLACES), "place", default="centre"),
            slider("ir_sigma", (0.0, 1.0, 2.5, 5.0), "IR σ", default=1.0, unit="in"),
            slider("light_sigma", (0.1, 0.5), "light σ", default=0.1, unit="rad"),
        ],
        fixed={"map": map, "compass_sigma": 0.05, "joist_sigma": 0.0, "seed": 0},
        title="One scan of every sensor",
    )


def world_panel(map="default", pose=None, sensors=PANEL_SENSORS, ir_sigma=1.0, light_sigma=0.1, compass_sigma=0.05, joist_sigma=0.0, seed=0):
    """An ipywidgets panel over :func:`plot_world_scan`.

    Sensor checkboxes, noise sliders, pose sliders and a seed, all with
    ``continuous_update=False``; every change redraws into the panel's
    ``Output`` widget.

    Returns
    -------
    WorldPanel
        An ``ipywidgets.VBox``; ``panel.controls`` maps each parameter name
        (``ir``, ``joist``, ``light``, ``compass``, ``ir_sigma``, ...,
        ``x``, ``y``, ``theta_deg``, ``seed``) to its widget,
        ``panel.redraws`` counts drawings, ``panel.readings`` holds the last
        readings drawn.
    """
    return WorldPanel(
        map=map, pose=pose, sensors=sensors, ir_sigma=ir_sigma, light_sigma=light_sigma, compass_sigma=compass_sigma, joist_sigma=joist_sigma, seed=seed
    )


class WorldPanel(widgets.VBox):
    """The widget panel of :func:`world_panel` (an ``ipywidgets.VBox``)."""

    def __init__(self, map="default", pose=None, sensors=PANEL_SENSORS, ir_sigma=1.0, light_sigma=0.1, compass_sigma=0.05, joist_sigma=0.0, seed=0):
        w = widgets
        self.world = load_map(map)
        pose = _check_pose(pose, self.world)
        sensors = _check_sensors(sensors)
        NoiseConfig(ir_sigma=ir_sigma, light_sigma=light_sigma, compass_sigma=compass_sigma, joist_sigma=joist_sigma)
        slider = dict(continuous_update=False, style={"description_width": "7em"}, layout=w.Layout(width="22em"))
        c = {}
        for name in PANEL_SENSORS:
            c[name] = w.Checkbox(value=name in sensors, description=name, indent=False, layout=w.Layout(width="7em"))
        c["ir_sigma"] = w.FloatSlider(value=ir_sigma, min=0.0, max=max(5.0, ir_sigma), step=0.1, description="IR σ (in)", **slider)
        c["light_sigma"] = w.FloatSlider(value=light_sigma, min=0.0, max=max(0.5, light_sigma), step=0.01, description="light σ (rad)", **slider)
        c["compass_sigma"] = w.FloatSlider(value=compass_sigma, min=0.0, max=max(0.5, compass_sigma), step=0.01, description="compass σ (rad)", **slider)
        c["joist_sigma"] = w.FloatSlider(value=joist_sigma, min=0.0, max=max(1.0, joist_sigma), step=0.05, description="joist σ", **slider)
        c["x"] = w.FloatSlider(value=float(pose[0]), min=0.0, max=self.world.width, step=1.0, description="x (in)", **slider)
        c["y"] = w.FloatSlider(value=float(pose[1]), min=0.0, max=self.world.height, step=1.0, description="y (in)", **slider)
        c["theta_deg"] = w.FloatSlider(value=float(np.degrees(wrap_angle(pose[2]))), min=-180.0, max=180.0, step=5.0, description="θ (deg)", **slider)
        c["seed"] = w.IntSlider(value=int(seed), min=0, max=50, description="seed", **slider)
        self.controls = c
        self.output = w.Output()
        self.redraws = 0
        self.readings = None
        self.figure = WorldFigure(self.world)
        for widget in c.values():
            widget.observe(self._on_change, names="value")
        toggles = w.HBox([c[name] for name in PANEL_SENSORS])
        noise_box = w.VBox([c["ir_sigma"], c["light_sigma"], c["compass_sigma"], c["joist_sigma"]])
        pose_box = w.VBox([c["x"], c["y"], c["theta_deg"], c["seed"]])
        super().__init__([toggles, w.HBox([noise_box, pose_box]), self.output])
        self.redraw()

    def parameters(self) -> dict:
        """The keyword arguments of :func:`plot_world_scan` the widgets hold now."""
        c = self.controls
        return {
            "map": self.world,
            "pose": np.array([c["x"].value, c["y"].value, np.radians(c["theta_deg"].value)]),
            "sensors": tuple(name for name in PANEL_SENSORS if c[name].value),
            "ir_sigma": c["ir_sigma"].value,
            "light_sigma": c["light_sigma"].value,
            "compass_sigma": c["compass_sigma"].value,
            "joist_sigma": c["joist_sigma"].value,
            "seed": c["seed"].value,
        }

    def _on_change(self, change) -> None:
        self.redraw()

    def redraw(self) -> None:
        """Redraw the panel's :class:`WorldFigure` with the current widget values."""
        params = self.parameters()
        params.pop("map")
        self.readings = self.figure.update(**params)
        self.redraws += 1
        self.figure.canvas.show(self.output)


def _change_world(panel, k: int) -> None:
    panel.controls["x"].value = (30.0, 45.0, 60.0, 75.0)[k % 4]


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [("world", lambda: world_panel("default", pose=[50, 55, np.radians(20)]), _change_world)]
