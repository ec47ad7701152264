"""Figures and widgets of the chapter *The robot lab* (thesis §2.2.1, §3.2).

- :func:`link_session` / :func:`plot_link_session`: a short session of the
  map's route over a real pty to the virtual robot with a lossy link; how
  many tries each command took and how long its round trip was.
  :func:`link_panel` puts the drop and corrupt probabilities on sliders.
- :func:`plot_calibration`: a rotation in place seen by a magnetometer with a
  hard-iron offset, the least-squares circle, and the heading error before
  and after; :func:`calibration_panel` on sliders.
- :func:`plot_square_paths`: the true paths of a square-driving controller
  on the lab robot, for a few seeds.

Every widget uses ``continuous_update=False`` and calls the plain function.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.io.source import RobotSource
from msslam_teach.world.geometry import wrap_angle

_TWIN_FIGURES: dict = {}  # one figure per process for the twins' frames, redrawn for each

LINK_COMMANDS = ("TURN", "DRIVE", "SCAN")
"""The commands of one step, in the order the runner sends them."""


def link_session(drop: float = 0.05, corrupt: float = 0.05, steps: int = 12, seed: int = 0, timeout: float = 0.1, retries: int = 20):
    """Drive ``steps`` steps of the default route through a lossy link.

    The virtual robot serves a pty in a thread; :class:`SerialRobot` drives
    it; both are closed before returning. A link so bad that a command gets
    no reply in ``retries`` tries ends the session there: ``failed`` then
    says which command, and the arrays hold what came before.

    Returns
    -------
    dict
        ``tries`` (per command), ``commands`` (their names), ``rtt_ms`` (per
        command), ``host`` (the host's counters), ``robot`` (the robot's
        counters), ``executions`` (max times any command ran: 1 when the seq
        cache works), ``estimates`` and ``truth`` ((steps, 3) arrays, empty
        if the session failed), ``failed`` (None, or the command that got no
        reply) and ``retries`` (the tries allowed a command).
    """
    from msslam_teach.experiments.baselines import DeadReckoning
    from msslam_teach.experiments.runner import run
    from msslam_teach.io.serial_robot import NoReplyError, SerialRobot
    from msslam_teach.io.virtual_robot import LinkFaults, VirtualRobot, VirtualRobotServer
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.world.builtin import load_map
    from msslam_teach.world.route import plan_route

    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 1 <= steps <= 64:
        raise ValueError(f"steps must be 1..64, got {steps!r}")
    world = load_map("default")
    vr = VirtualRobot(Simulator(world, seed=seed), faults=LinkFaults(drop=drop, corrupt=corrupt, seed=seed))
    failed = None
    with VirtualRobotServer(vr, "pty") as server:
        with SerialRobot(server.url, timeout=timeout, retries=retries, first_seq=1) as robot:
            controls = plan_route(world.route, world.start).controls()[: int(steps)]
            source = WithTruth(robot, vr.sim)
            try:
                result = run(DeadReckoning(world.start), source, controls=controls)
                estimates, truth = result.estimates, np.asarray(result.truth)
            except NoReplyError:
                estimates = truth = np.zeros((0, 3))
                failed = LINK_COMMANDS[(len(robot.exchanges) - 1) % len(LINK_COMMANDS)]
            host = dict(robot.stats)
            exchanges = robot.exchanges[1:]  # the route's commands, not the handshake
    return {
        "tries": np.array([e["tries"] for e in exchanges], dtype=int),
        "commands": [e["cmd"] for e in exchanges],
        "rtt_ms": np.array([e["rtt_ms"] for e in exchanges], dtype=float),
        "host": host,
        "robot": dict(vr.stats),
        "executions": max(vr.executions.values()) if vr.executions else 0,
        "estimates": estimates,
        "truth": truth,
        "failed": failed,
        "retries": int(retries),
    }


class WithTruth(RobotSource):
    """A serial robot on the virtual robot, which also reports the virtual robot's true pose (for figures; a real robot cannot)."""

    def __init__(self, robot, sim):
        self.robot, self.sim = robot, sim

    def turn(self, angle):
        return self.robot.turn(angle)

    def drive(self, distance):
        return self.robot.drive(distance)

    def scan(self):
        return self.robot.scan()

    def true_pose(self):
        return self.sim.true_pose()


LINK_STYLE = {"TURN": ("tab:blue", "//", "o"), "DRIVE": ("tab:orange", "..", "s"), "SCAN": ("tab:green", "", "^")}
"""Colour, bar hatch and marker of each command: told apart without colour too."""


class LinkFigure:
    """Tries and round trip of every command of a :func:`link_session`, one figure redrawn in place.

    Left, a bar per command (its tries; TURN hatched ``//``, DRIVE dotted,
    SCAN plain); right, its round-trip time on a log scale from 0.1 ms to
    3 s (circles, squares, triangles). A command that never got through is a
    red bar of all the tries allowed, marked with a cross. The bars of a
    session of ``steps`` steps exist from the start (hidden until used), so
    a redraw only changes their heights.

    Parameters
    ----------
    steps : int
        The session length the figure has bars for.
    axes : pair of matplotlib axes, optional
    blit : bool
        Render the fixed part once (the live panel).
    """

    def __init__(self, steps: int = 12, axes=None, blit: bool = True):
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        from msslam_teach.viz.plots import InPlaceCanvas

        if axes is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(10, 3.6), dpi=80)
            axes = fig.subplots(1, 2)
            fig.subplots_adjust(left=0.07, right=0.98, bottom=0.15, top=0.88, wspace=0.22)
        self.axes = tuple(axes)
        self.fig = self.axes[0].figure
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        self.steps = int(steps)
        ax0, ax1 = self.axes
        n = 3 * self.steps + 1  # every command, and one for a command that got no reply
        self.kinds = [LINK_COMMANDS[k % 3] for k in range(n)]
        self.bars = list(ax0.bar(np.arange(n), np.zeros(n), color=[LINK_STYLE[c][0] for c in self.kinds], hatch=None, edgecolor="black", lw=0.4))
        for bar, kind in zip(self.bars, self.kinds):
            bar.set_hatch(LINK_STYLE[kind][1] or None)
        (self.cross,) = ax0.plot([], [], "X", color="tab:red", mec="black", ms=9)
        self.points = {name: ax1.plot([], [], marker, color=col, ms=5, mec="black", mew=0.4, ls="none")[0] for name, (col, _, marker) in LINK_STYLE.items()}
        ax0.set_xlim(-0.8, n - 0.2)
        ax0.set_xlabel("command")
        ax0.set_ylabel("tries")
        handles = [Patch(facecolor=col, hatch=hatch or None, edgecolor="black", lw=0.4, label=name) for name, (col, hatch, _) in LINK_STYLE.items()]
        handles.append(Patch(facecolor="tab:red", edgecolor="black", lw=0.4, label="no reply"))
        ax0.legend(handles=handles, fontsize=7, loc="upper left", ncols=2)
        ax1.set_yscale("log")
        ax1.set_ylim(0.1, 3000.0)
        ax1.set_xlim(-0.8, n - 0.2)
        ax1.set_xlabel("command")
        ax1.set_ylabel("round trip, ms")
        ax1.legend(
            handles=[Line2D([], [], marker=m, color=c, mec="black", mew=0.4, ls="none", label=name) for name, (c, _, m) in LINK_STYLE.items()],
            fontsize=7,
            loc="upper left",
        )
        self.canvas.moving(ax0.yaxis, *self.bars, self.cross, *self.points.values(), ax0.title, ax1.title)

    def draw(self, s: dict, drop: float, corrupt: float) -> None:
        """Show session ``s`` (from :func:`link_session` with at most ``steps`` steps)."""
        from msslam_teach.viz.plots import nice_bound

        ax0, ax1 = self.axes
        tries, rtt, commands = s["tries"], s["rtt_ms"], s["commands"]
        if len(tries) + (1 if s.get("failed") else 0) > len(self.bars):
            raise ValueError(f"a session of {len(tries)} commands does not fit a figure made for {self.steps} steps")
        heights = np.zeros(len(self.bars))
        heights[: len(tries)] = tries
        failed_at = len(tries) if s.get("failed") else None
        if failed_at is not None:
            heights[failed_at] = s["retries"]
            self.cross.set_data([failed_at], [s["retries"] * 1.06])
        else:
            self.cross.set_data([], [])
        for k, (bar, h) in enumerate(zip(self.bars, heights)):  # at most 3 bars a step
            bar.set_height(h)
            bar.set_visible(h > 0)
            bar.set_facecolor("tab:red" if k == failed_at else LINK_STYLE[self.kinds[k]][0])
            bar.set_hatch(None if k == failed_at else (LINK_STYLE[self.kinds[k]][1] or None))
        idx = np.arange(len(tries))
        for name, line in self.points.items():
            m = np.array([c == name for c in commands], dtype=bool)
            line.set_data(idx[m], rtt[m])
        ax0.set_ylim(0, nice_bound(1.15 * max(heights.max(), 1.0)))
        if failed_at is not None:
            head = f"{s['failed']} got no reply in {s['retries']} tries: the session stopped"
        else:
            head = f"{s['host'].get('retries', 0)} retries, each command run {s['executions']}×"
        ax0.set_title(f"drop {drop:.0%}, corrupt {corrupt:.0%}: {head}", fontsize=9)
        ax1.set_title(f"median {np.median(rtt):.2f} ms, max {rtt.max():.0f} ms" if len(rtt) else "no round trips", fontsize=9)

    def png(self) -> bytes:
        return self.canvas.png()


def plot_link_session(drop: float = 0.05, corrupt: float = 0.05, steps: int = 12, seed: int = 0, axes=None, timeout: float = 0.1, retries: int = 20):
    """Tries and round-trip time of every command of :func:`link_session`.

    Returns ``(fig, axes, session)``.
    """
    s = link_session(drop, corrupt, steps, seed, timeout=timeout, retries=retries)
    if axes is None:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.15, top=0.88, wspace=0.22)
    f = LinkFigure(steps, axes, blit=False)
    f.draw(s, drop, corrupt)
    return f.fig, f.axes, s


def link_panel(steps: int = 12, timeout: float = 0.03):
    """Sliders for the drop and corrupt probabilities over :func:`plot_link_session`.

    The host waits ``timeout`` s for a reply before it tries again (the
    virtual robot answers in about a millisecond); the session's lost
    frames cost that wait, and dominate the redraw. Returns an
    ``ipywidgets.VBox`` with ``controls``, ``output``, ``redraws`` and
    ``session`` (the last one drawn).
    """
    import ipywidgets as widgets

    drop = widgets.FloatSlider(value=0.05, min=0.0, max=0.3, step=0.05, description="drop", continuous_update=False)
    corrupt = widgets.FloatSlider(value=0.05, min=0.0, max=0.3, step=0.05, description="corrupt", continuous_update=False)
    out = widgets.Output()
    figure = LinkFigure(steps)
    box = widgets.VBox([widgets.HBox([drop, corrupt]), out])
    box.controls, box.output, box.redraws, box.session, box.figure = {"drop": drop, "corrupt": corrupt}, out, 0, None, figure

    def draw(*_):
        s = link_session(drop.value, corrupt.value, steps, timeout=timeout)
        figure.draw(s, drop.value, corrupt.value)
        box.session = s
        box.redraws += 1
        figure.canvas.show(out)

    drop.observe(draw, names="value")
    corrupt.observe(draw, names="value")
    draw()
    return box


_PREFETCHED: dict = {}


def _link_key(drop, corrupt, steps, seed, timeout):
    return (round(float(drop), 6), round(float(corrupt), 6), int(steps), int(seed), float(timeout))


def draw_link_frame(drop: float = 0.05, corrupt: float = 0.05, steps: int = 8, seed: int = 0, timeout: float = 0.03):
    """One frame of :func:`link_twin`: a fresh session, or the one :func:`link_twin`
    ran for these settings while starting (each is used once). Returns the
    encoded :class:`~msslam_teach.viz.twin.Frame` with its alt text."""
    from msslam_teach.viz.plots import encode_frame

    s = _PREFETCHED.pop(_link_key(drop, corrupt, steps, seed, timeout), None)
    if s is None:
        s = link_session(drop, corrupt, steps, seed, timeout=timeout)
    key = ("link", int(steps))
    f = _TWIN_FIGURES.get(key)
    if f is None:
        f = _TWIN_FIGURES[key] = LinkFigure(steps)
    f.draw(s, drop, corrupt)
    return encode_frame(f.canvas, describe_link({"drop": drop, "corrupt": corrupt}, (f.fig, s)))


def describe_link(values: dict, result) -> str:
    """Alt text of one link frame: how many tries the commands took, or where the session stopped."""
    s = result[1]
    n = len(s["tries"])
    text = (
        f"Two plots of a session over a link that drops {values['drop']:.0%} and corrupts {values['corrupt']:.0%} of the frames. "
        f"Left: a bar per command (TURN hatched, DRIVE dotted, SCAN plain) showing its tries: "
    )
    if n:
        text += f"{n} commands, {int((s['tries'] > 1).sum())} of them needing more than one try, at most {int(s['tries'].max())}"
    else:
        text += "no command got through"
    if s.get("failed"):
        text += f"; then a red bar: {s['failed']} got no reply in {s['retries']} tries and the session stopped."
    else:
        text += f"; every command ran exactly {s['executions']} time{'s' if s['executions'] != 1 else ''} on the robot."
    if n:
        text += (
            f" Right: each command's round trip on a log scale (circles, squares, triangles), median "
            f"{np.median(s['rtt_ms']):.1f} ms, at most {s['rtt_ms'].max():.0f} ms."
        )
    return text


LINK_DROPS = (0.0, 0.05, 0.1)
LINK_CORRUPTS = (0.0, 0.05, 0.1)


def link_twin(steps: int = 8, seed: int = 0, timeout: float = 0.03):
    """The kernel-free twin of :func:`link_panel`: 3 drop × 3 corrupt probabilities.

    Each frame is a real session over a pty to the virtual robot. The
    sessions spend their time waiting for replies that were lost, so they
    run side by side in threads before the frames are drawn.
    """
    from concurrent.futures import ThreadPoolExecutor

    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import building_book, slider

    if building_book():
        grid = [(d, c) for d in LINK_DROPS for c in LINK_CORRUPTS]
        with ThreadPoolExecutor(max_workers=len(grid)) as pool:
            sessions = list(pool.map(lambda dc: link_session(dc[0], dc[1], steps, seed, timeout=timeout), grid))
        for (d, c), s in zip(grid, sessions):
            _PREFETCHED[_link_key(d, c, steps, seed, timeout)] = s
    return in_process_twin(
        draw_link_frame,
        [
            slider("drop", LINK_DROPS, "frames dropped", default=0.05, fmt="{:.0%}"),
            slider("corrupt", LINK_CORRUPTS, "frames corrupted", default=0.05, fmt="{:.0%}"),
        ],
        fixed={"steps": steps, "seed": seed, "timeout": timeout},  # timeout: s the host waits for a reply
        title="A session over a lossy link",
    )


class CalibrationFigure:
    """The hard-iron calibration figure, built once and redrawn in place.

    Left, the magnetometer's readings during the turn (blue dots), the
    origin where a clean sensor's circle would be centred (black +), the
    least-squares circle (solid red) and its centre (red ×); right, the
    heading error over a full turn before (dashed grey) and after (solid
    red) removing the offset. The left axes are fixed at ±100 µT, so
    offsets compare between redraws; the right one's y axis follows the
    error.

    Parameters
    ----------
    axes : pair of matplotlib axes, optional
    blit : bool
        Render the fixed part once (the live panel).
    """

    LIMIT = 100.0  # µT: the sliders' largest offset (40) plus the field (45) and noise

    def __init__(self, axes=None, blit: bool = True):
        from msslam_teach.viz.plots import InPlaceCanvas

        if axes is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(10, 4.2), dpi=80)
            axes = fig.subplots(1, 2)
            fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.25)
        self.axes = tuple(axes)
        self.fig = self.axes[0].figure
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        ax, ax1 = self.axes
        (self.readings,) = ax.plot([], [], "o", color="tab:blue", ms=3.5, label="readings")
        ax.plot([0], [0], "k+", ms=12, label="origin (no offset)")
        (self.circle,) = ax.plot([], [], "-", color="tab:red", lw=1.2, label="least-squares circle")
        (self.centre,) = ax.plot([], [], "x", color="tab:red", ms=10, mew=2, label="its centre")
        ax.set_xlim(-self.LIMIT, self.LIMIT)
        ax.set_ylim(-self.LIMIT, self.LIMIT)
        ax.set_aspect("equal")
        ax.set_xlabel("mx, µT")
        ax.set_ylabel("my, µT")
        ax.legend(fontsize=7, loc="lower left")
        (self.raw,) = ax1.plot([], [], "--", color="tab:gray", label="raw")
        (self.cal,) = ax1.plot([], [], "-", color="tab:red", label="offset removed")
        ax1.set_xlim(-180, 180)
        ax1.set_xlabel("true heading, degrees")
        ax1.set_ylabel("heading error, degrees")
        ax1.legend(fontsize=8, loc="upper right")
        self.canvas.moving(ax1.yaxis, self.readings, self.circle, self.centre, ax.title, self.raw, self.cal)
        self.fit = None

    def update(self, offset_x=15.0, offset_y=-8.0, turn_degrees=360.0, noise=1.0, seed=0):
        """Simulate the turn and the test headings, fit the circle, redraw; returns the fit (or None)."""
        from msslam_teach.lab.calibration import hard_iron_offset, magnetometer_heading, simulate_magnetometer_rotation
        from msslam_teach.viz.plots import nice_bound

        rng = np.random.default_rng(seed)
        field = 45.0
        h = np.linspace(0.0, np.radians(turn_degrees), 60)
        mx, my = simulate_magnetometer_rotation(h, field, (offset_x, offset_y), noise, rng)
        try:
            fit = hard_iron_offset(mx, my)
        except ValueError:
            fit = None
        ax, ax1 = self.axes
        self.readings.set_data(mx, my)
        if fit is not None:
            t = np.linspace(0, 2 * np.pi, 200)
            self.circle.set_data(fit.cx + fit.radius * np.cos(t), fit.cy + fit.radius * np.sin(t))
            self.centre.set_data([fit.cx], [fit.cy])
            ax.set_title(f"offset found ({fit.cx:.1f}, {fit.cy:.1f}) µT, true ({offset_x:.1f}, {offset_y:.1f})", fontsize=9)
        else:
            self.circle.set_data([], [])
            self.centre.set_data([], [])
            ax.set_title(f"a {turn_degrees:.0f}° turn is too short to fit a circle", fontsize=9)
        test = np.linspace(-np.pi, np.pi, 181)
        tx, ty = simulate_magnetometer_rotation(test, field, (offset_x, offset_y), noise, rng)
        raw = np.degrees(np.abs(wrap_angle(magnetometer_heading(tx, ty) - test)))
        self.raw.set_data(np.degrees(test), raw)
        top = raw.max()
        if fit is not None:
            cal = np.degrees(np.abs(wrap_angle(magnetometer_heading(tx, ty, fit.center) - test)))
            self.cal.set_data(np.degrees(test), cal)
            top = max(top, cal.max())
        else:
            self.cal.set_data([], [])
        ax1.set_ylim(0.0, nice_bound(1.05 * top))
        self.fit = fit
        return fit


def plot_calibration(offset_x: float = 15.0, offset_y: float = -8.0, turn_degrees: float = 360.0, noise: float = 1.0, seed: int = 0, axes=None):
    """A magnetometer during a rotation in place, the fitted circle and the heading errors.

    Parameters
    ----------
    offset_x, offset_y : float
        The hard-iron offset the simulated magnetometer has (µT).
    turn_degrees : float
        How far the robot turns while recording (the fit needs >= 180°).
    noise : float
        Magnetometer noise (µT).
    axes : pair of matplotlib axes, optional
        A new (pyplot) figure otherwise.

    Returns
    -------
    fig, axes, fit
        ``fit`` is the :class:`~msslam_teach.lab.calibration.CircleFit`, or
        None when the turn was too short to fit.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.25)
    f = CalibrationFigure(axes, blit=False)
    fit = f.update(offset_x, offset_y, turn_degrees, noise, seed)
    return f.fig, f.axes, fit


def calibration_panel(offset_x: float = 15.0, offset_y: float = -8.0, turn_degrees: float = 360.0, noise: float = 1.0):
    """Sliders for the offset, the turn and the noise over :class:`CalibrationFigure`.

    Returns an ``ipywidgets.VBox`` with ``controls``, ``output``,
    ``redraws``, ``fit`` (the last fit, or None) and ``figure``.
    """
    import ipywidgets as widgets

    style = dict(continuous_update=False, style={"description_width": "9em"})
    c = {
        "offset_x": widgets.FloatSlider(value=offset_x, min=-40, max=40, step=1, description="offset x (µT)", **style),
        "offset_y": widgets.FloatSlider(value=offset_y, min=-40, max=40, step=1, description="offset y (µT)", **style),
        "turn_degrees": widgets.FloatSlider(value=turn_degrees, min=90, max=360, step=15, description="turn (°)", **style),
        "noise": widgets.FloatSlider(value=noise, min=0.0, max=8.0, step=0.5, description="noise (µT)", **style),
    }
    out = widgets.Output()
    figure = CalibrationFigure()
    box = widgets.VBox([widgets.HBox([widgets.VBox([c["offset_x"], c["offset_y"]]), widgets.VBox([c["turn_degrees"], c["noise"]])]), out])
    box.controls, box.output, box.redraws, box.fit, box.figure = c, out, 0, None, figure

    def redraw(change=None):
        box.fit = figure.update(**{k: w.value for k, w in c.items()})
        box.redraws += 1
        figure.canvas.show(out)

    for w in c.values():
        w.observe(redraw, names="value")
    redraw()
    return box


CALIBRATION_OFFSETS = {"small (5, -3) µT": (5.0, -3.0), "large (30, -20) µT": (30.0, -20.0)}


def draw_calibration_frame(offset="large (30, -20) µT", turn_degrees=360.0, noise=1.0, seed=0):
    """One frame of :func:`calibration_twin` (one :class:`CalibrationFigure` per process,
    redrawn): the encoded :class:`~msslam_teach.viz.twin.Frame` with its alt text."""
    from msslam_teach.viz.plots import encode_frame

    if offset not in CALIBRATION_OFFSETS:
        raise ValueError(f"offset {offset!r} is not known; expected one of {', '.join(CALIBRATION_OFFSETS)}")
    f = _TWIN_FIGURES.get("calibration")
    if f is None:
        f = _TWIN_FIGURES["calibration"] = CalibrationFigure()
    fit = f.update(*CALIBRATION_OFFSETS[offset], turn_degrees, noise, seed)
    alt = describe_calibration({"offset": offset, "turn_degrees": turn_degrees, "noise": noise}, (f.fig, fit, f))
    return encode_frame(f.canvas, alt)


def describe_calibration(values: dict, result) -> str:
    """Alt text of one calibration frame: the turn, the fit and the heading errors before and after."""
    fit, f = result[1], result[2]
    ox, oy = CALIBRATION_OFFSETS[values["offset"]]
    raw = f.raw.get_ydata()
    text = (
        f"Left: {len(f.readings.get_xdata())} magnetometer readings (blue dots) along a {values['turn_degrees']:g}° turn, "
        f"with noise {values['noise']:g} µT, on an arc centred near the true offset ({ox:g}, {oy:g}) µT, away from the origin (black +). "
    )
    if fit is None:
        return text + f"The turn is too short: no circle is fitted. Right: the raw heading error, up to {raw.max():.0f}°."
    cal = f.cal.get_ydata()
    return text + (
        f"The fitted circle (solid red) has its centre at ({fit.cx:.1f}, {fit.cy:.1f}) µT. Right: the heading error over a "
        f"full turn, up to {raw.max():.0f}° raw (dashed grey) and up to {cal.max():.1f}° with the offset removed (solid red)."
    )


def calibration_twin(seed: int = 0):
    """The kernel-free twin of :func:`calibration_panel`: 2 offsets × 4 turns × 3 noise levels.

    The turns run from 90° (too short to fit: the fit refuses) through
    180° (just enough) to a full turn; the noise from a clean sensor to
    8 µT, where a short arc's centre wanders.
    """
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import select, slider

    return in_process_twin(
        draw_calibration_frame,
        [
            select("offset", tuple(CALIBRATION_OFFSETS), "hard-iron offset", default="large (30, -20) µT"),
            slider("turn_degrees", (90.0, 180.0, 270.0, 360.0), "turn", default=360.0, fmt="{:g}°"),
            slider("noise", (0.0, 2.0, 8.0), "noise", default=2.0, unit="µT"),
        ],
        fixed={"seed": seed},
        title="Hard-iron calibration of the magnetometer",
    )


def square_paths(controller, seeds=(0, 1, 2), side: float = 30.0):
    """True paths ``[(P, 3) array, ...]`` of ``controller(robot, side)`` on :class:`LabRobot`, one per seed."""
    from msslam_teach.lab.controllers import SQUARE_START, LabRobot, TrackedRobot

    paths = []
    for seed in seeds:
        robot = LabRobot("default", start=SQUARE_START, seed=seed)
        tracked = TrackedRobot(robot, robot.true_pose, budget=400)
        controller(tracked, side)
        paths.append(np.asarray(tracked.path))
    return paths


def plot_square_paths(controllers: dict, seeds=(0, 1, 2), side: float = 30.0, axes=None):
    """One panel per ``{label: controller}``: its true square paths for ``seeds``
    (one line style a seed, so the paths are told apart without colour).

    Returns ``(fig, axes, paths)`` with ``paths[label]`` the list of paths.
    """
    import matplotlib.pyplot as plt

    from msslam_teach.lab.controllers import SQUARE_START

    if axes is None:
        fig, axes = plt.subplots(1, len(controllers), figsize=(4.2 * len(controllers), 4.2), squeeze=False)
        axes = axes[0]
    fig = axes[0].figure
    x0, y0, _ = SQUARE_START
    ideal = np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side], [x0, y0]])
    out = {}
    for ax, (label, ctl) in zip(axes, controllers.items()):
        paths = square_paths(ctl, seeds, side)
        out[label] = paths
        ax.plot(ideal[:, 0], ideal[:, 1], "k--", lw=1, label="the square asked for")
        for k, (seed, p) in enumerate(zip(seeds, paths)):
            ax.plot(p[:, 0], p[:, 1], ("-", "--", "-.", ":")[k % 4], lw=1.4, label=f"seed {seed}: ends {np.hypot(p[-1, 0] - x0, p[-1, 1] - y0):.1f} in off")
        ax.plot([x0], [y0], "ko")
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig, axes, out


def _change_calibration(panel, k: int) -> None:
    panel.controls["offset_x"].value = (5.0, 10.0, 20.0, 30.0)[k % 4]


def _change_link(panel, k: int) -> None:
    panel.controls["drop"].value = (0.0, 0.05, 0.1, 0.15)[k % 4]


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [
    ("calibration", calibration_panel, _change_calibration),
    ("link", lambda: link_panel(steps=8), _change_link),
]
