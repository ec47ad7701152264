"""A virtual robot: the link protocol served from the simulator (thesis §3.1.1, §3.3).

:class:`VirtualRobot` is the robot's half of ``firmware/PROTOCOL.md`` in
Python: it checks frames, runs commands on a
:class:`~msslam_teach.sim.robot.Simulator`, answers repeats from its seq
cache without running them again, keeps a dead-man timer and, when motions
take time (``time_scale > 0``), answers ``ERR 6 busy`` while one runs.
:class:`VirtualRobotServer` puts it on a pseudo-terminal (``os.openpty``; its
slave device is a serial port for :class:`~msslam_teach.io.serial_robot.SerialRobot`)
or on a loopback TCP socket (``socket://127.0.0.1:PORT``), in a thread.

:class:`LinkFaults` breaks the link on purpose, from its own seeded stream:
each frame in either direction is dropped or has one byte corrupted with the
given probabilities, replies can be delayed, and the robot can fall silent
("disconnect") once the simulator reaches a step.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time
import tty
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from msslam_teach import checks
from msslam_teach.io.protocol import (
    CONFIG_KEYS,
    ERR_BUSY,
    MAX_LINE,
    FrameError,
    encode_frame,
    encode_scan,
    format_number,
    parse_command,
    parse_frame,
    readable_seq,
)
from msslam_teach.io.source import RobotSource
from msslam_teach.io.types import Scan


@dataclass(frozen=True)
class LinkFaults:
    """What goes wrong on the virtual link.

    Parameters
    ----------
    drop : float
        Probability that a frame (either direction) is lost.
    corrupt : float
        Probability that one byte of a frame (not its ``\\n``) is changed.
    delay : float
        Seconds by which a delayed reply line is held back.
    delay_fraction : float
        Probability that a reply line is delayed (when ``delay > 0``).
    disconnect_at : int or None
        Once the simulator has done this many steps (scans), the robot
        stops answering, like a robot driven out of Bluetooth range.
    seed : int
        Seed of the fault stream (separate from the simulator's noise).
    """

    drop: float = 0.0
    corrupt: float = 0.0
    delay: float = 0.0
    delay_fraction: float = 1.0
    disconnect_at: int | None = None
    seed: int = 0

    def __post_init__(self):
        for name in ("drop", "corrupt", "delay_fraction"):
            checks.fraction(f"{name} (a probability)", getattr(self, name), low_open=False, high_open=False)
        checks.number("delay (seconds)", self.delay, 0.0, 60.0)
        if self.disconnect_at is not None:
            checks.whole("disconnect_at (a step, or None)", self.disconnect_at, low=0)


def corrupt_line(line: bytes, rng: np.random.Generator) -> bytes:
    """``line`` with one byte before its ``\\n`` changed to a different value that is not ``\\n``."""
    body_len = len(line) - 1 if line.endswith(b"\n") else len(line)
    if body_len <= 0:
        return line
    pos = int(rng.integers(body_len))
    out = bytearray(line)
    while True:
        new = out[pos] ^ int(rng.integers(1, 256))
        if new != 0x0A:
            break
    out[pos] = new
    return bytes(out)


class VirtualRobot:
    """The protocol's robot side over a simulated robot.

    Parameters
    ----------
    sim : RobotSource
        The robot it drives, built by the caller: usually
        ``Simulator(world, config, seed=seed)``
        (:class:`msslam_teach.sim.robot.Simulator`; same seed, same
        readings). It needs ``turn``, ``drive``, ``scan``, a ``config``
        (a ``SimConfig``: its ``noise`` sets the IR beams) and a
        ``step_index``.
    faults : LinkFaults, optional
    name : str
        Sent in the PING reply.
    time_scale : float
        Wall-clock seconds per simulated second of motion. 0 (default):
        motions finish at once. With > 0, a DRIVE of ``d`` inches runs for
        ``time_scale * |d| / drive_speed`` s, during which the robot answers
        ``ERR 6 busy``, obeys STOP and the dead-man timer.
    drive_speed : float
        in/s, for the reported motion time.
    turn_speed : float
        rad/s, for the reported motion time.
    turn_gain, drive_gain : float
        The robot turns and drives this many times what it is told (a
        floor that makes the wheels slip, a wrong wheel diameter); the gyro
        and encoder measure what really happened (see
        :class:`msslam_teach.lab.controllers.LabRobot`).
    boot_seconds : float
        Like a board that resets when its port opens: for this long after
        start the robot ignores every byte, and it first sends a line of
        bootloader noise.

    Attributes
    ----------
    executions : Counter
        How many times each ``(seq, command)`` was executed (a retry
        answered from the cache does not count).
    stats : Counter
        Frames received / sent, dropped, corrupted, delayed, repeats
        answered from the cache, errors sent, dead-man stops.
    """

    def __init__(
        self,
        sim: RobotSource,
        faults: LinkFaults | None = None,
        name="virtual",
        time_scale=0.0,
        drive_speed=6.0,
        turn_speed=1.0,
        boot_seconds=0.0,
        turn_gain=1.0,
        drive_gain=1.0,
        clock=time.monotonic,
    ):
        if not isinstance(sim, RobotSource):
            raise ValueError(f"VirtualRobot needs the robot it drives (a RobotSource such as Simulator(world, seed=0)), got {type(sim).__name__}")
        checks.non_negative("time_scale", time_scale)
        checks.positive("drive_speed", drive_speed)
        checks.positive("turn_speed", turn_speed)
        self.sim = sim
        self.world = getattr(sim, "world", None)
        self.faults = faults or LinkFaults()
        self._rng = np.random.default_rng(self.faults.seed)
        self.name = name
        self.time_scale = float(time_scale)
        self.drive_speed = float(drive_speed)
        self.turn_speed = float(turn_speed)
        self.clock = clock
        self.t0 = clock()
        self.deadman_ms = CONFIG_KEYS["deadman"][2]
        self.ir_beams = CONFIG_KEYS["ir_beams"][2]
        self.executions = Counter()
        self.executed = []
        self.stats = Counter()
        self.last_seq = 0
        self._cache = None  # (seq, crc, [lines])
        self._last_valid = clock()
        self._motion = None
        self._inbuf = bytearray()
        self._overflow = False
        self._outbox = []  # (due_time, line)
        self.motors_on = False
        self.boot_seconds = checks.number("boot_seconds", boot_seconds, 0.0, 30.0)
        self._banner_sent = False
        checks.number("turn_gain", turn_gain, 0.5, 1.5)
        checks.number("drive_gain", drive_gain, 0.5, 1.5)
        self.turn_gain = float(turn_gain)
        self.drive_gain = float(drive_gain)

    # -- the link -------------------------------------------------------
    @property
    def disconnected(self) -> bool:
        at = self.faults.disconnect_at
        return at is not None and self.sim.step_index >= at

    def receive(self, data: bytes) -> None:
        """Feed received bytes; complete lines are handled and replies queued."""
        for b in data:
            if b == 0x0A:
                line = bytes(self._inbuf) + b"\n"
                overflow = self._overflow
                self._inbuf.clear()
                self._overflow = False
                self._line(line, overflow)
            elif len(self._inbuf) < MAX_LINE:
                self._inbuf.append(b)
            else:
                self._overflow = True

    def _line(self, line: bytes, overflow: bool) -> None:
        self.stats["frames_in"] += 1
        if self.disconnected:
            self.stats["ignored_disconnected"] += 1
            return
        if self.clock() - self.t0 < self.boot_seconds:
            self.stats["ignored_booting"] += 1
            if not self._banner_sent:  # the bootloader's noise, once the host is there to hear it
                self._banner_sent = True
                self._outbox.append((self.clock(), b"\x00\xf8boot 1.0\r\n"))
            return
        f = self.faults
        if f.drop and self._rng.random() < f.drop:
            self.stats["dropped_in"] += 1
            return
        if f.corrupt and self._rng.random() < f.corrupt:
            self.stats["corrupted_in"] += 1
            line = corrupt_line(line, self._rng)
            if line.count(b"\n") > 1:  # cannot happen: corrupt_line never writes \n
                return
        if overflow:
            self._send([FrameError(5, readable_seq(bytes(line)), "line too long").reply()])
            self.stats["errors_out"] += 1
            return
        try:
            frame = parse_frame(line)
            if frame is None:
                return
        except FrameError as exc:
            self.stats["errors_out"] += 1
            self._send([exc.reply()])
            return
        self._last_valid = self.clock()
        if self._cache is not None and self._cache[0] == frame.seq and self._cache[1] == frame.crc:
            self.stats["repeats"] += 1
            self._send(self._cache[2])
            return
        try:
            cmd = parse_command(frame)
        except FrameError as exc:
            self.stats["errors_out"] += 1
            self._send([exc.reply()])
            return
        if self._motion is not None:
            if cmd.name == "STOP":
                self._finish_motion(stopped=True)
                self._execute(cmd)
            else:
                self.stats["busy"] += 1
                self._send([encode_frame(cmd.seq, "ERR", str(ERR_BUSY), "busy")])
            return
        self._execute(cmd)

    def _execute(self, cmd) -> None:
        self.executions[(cmd.seq, cmd.name)] += 1
        self.executed.append((cmd.seq, cmd.name))
        previous_seq, self.last_seq = self.last_seq, cmd.seq
        name = cmd.name
        if name in ("DRIVE", "TURN") and self.time_scale > 0 and cmd.args[0] != 0:
            speed = self.drive_speed if name == "DRIVE" else self.turn_speed
            duration = abs(cmd.args[0]) / speed
            self._motion = (cmd, self.clock(), duration)
            self.motors_on = True
            return
        if name == "DRIVE":
            lines = [self._motion_reply(cmd, cmd.args[0], abs(cmd.args[0]) / self.drive_speed)]
        elif name == "TURN":
            lines = [self._motion_reply(cmd, cmd.args[0], abs(cmd.args[0]) / self.turn_speed)]
        elif name == "PING":
            lines = [encode_frame(cmd.seq, "OK", "PING", "1", self.name)]
        elif name == "STOP":
            self.motors_on = False
            lines = [encode_frame(cmd.seq, "OK", "STOP")]
        elif name == "STATUS":
            uptime = int((self.clock() - self.t0) * 1000)
            lines = [encode_frame(cmd.seq, "OK", "STATUS", str(int(self.motors_on)), str(self.deadman_ms), str(uptime), str(previous_seq))]
        elif name == "CONFIG":
            key, value = cmd.args
            if key == "deadman":
                self.deadman_ms = value
            else:
                self.ir_beams = value
                noise = self.sim.config.noise
                spacing = noise.ir_fov / value
                self.sim.config = replace(self.sim.config, noise=noise.with_(ir_beam_spacing=spacing))
            lines = [encode_frame(cmd.seq, "OK", "CONFIG", key, str(value))]
        else:  # SCAN
            scan = self.sim.scan()
            wanted = cmd.args or ("ir", "joist", "light", "compass")
            t_ms = int(round((self.sim.step_index - 1) * self.sim.config.dt * 1000))
            lines = encode_scan(cmd.seq, Scan(r for r in scan if r.sensor in wanted), t_ms)
        self._remember(cmd, lines)

    def _motion_reply(self, cmd, amount, sim_seconds) -> bytes:
        actual = self.sim.drive(amount * self.drive_gain) if cmd.name == "DRIVE" else self.sim.turn(amount * self.turn_gain)
        return encode_frame(cmd.seq, "OK", cmd.name, format_number(actual, 6), str(int(round(sim_seconds * 1000))))

    def _remember(self, cmd, lines) -> None:
        self._cache = (cmd.seq, cmd.crc, list(lines))
        self._send(lines)

    def _finish_motion(self, stopped: bool) -> None:
        cmd, start, duration = self._motion
        self._motion = None
        self.motors_on = False
        elapsed = (self.clock() - start) / self.time_scale
        fraction = 1.0 if not stopped else min(1.0, elapsed / duration)
        self._remember(cmd, [self._motion_reply(cmd, cmd.args[0] * fraction, duration * fraction)])

    def tick(self) -> None:
        """Advance time: finish motions that are due, apply the dead-man timer."""
        now = self.clock()
        if self._motion is not None:
            cmd, start, duration = self._motion
            if now - self._last_valid > self.deadman_ms / 1000.0:
                self.stats["deadman_stops"] += 1
                self._finish_motion(stopped=True)
            elif now - start >= duration * self.time_scale:
                self._finish_motion(stopped=False)

    def _send(self, lines) -> None:
        f = self.faults
        now = self.clock()
        for line in lines:
            if f.drop and self._rng.random() < f.drop:
                self.stats["dropped_out"] += 1
                continue
            if f.corrupt and self._rng.random() < f.corrupt:
                self.stats["corrupted_out"] += 1
                line = corrupt_line(line, self._rng)
            due = now
            if f.delay > 0 and self._rng.random() < f.delay_fraction:
                self.stats["delayed"] += 1
                due = now + f.delay
            self._outbox.append((due, line))
            self.stats["frames_out"] += 1

    def pending(self, now=None) -> bytes:
        """Bytes due to be sent now (and removes them from the outbox)."""
        now = self.clock() if now is None else now
        due = [l for t, l in self._outbox if t <= now]
        self._outbox = [(t, l) for t, l in self._outbox if t > now]
        return b"".join(due)

    def next_due(self):
        """Seconds until the next delayed line is due, or None."""
        if not self._outbox:
            return None
        return max(0.0, min(t for t, _ in self._outbox) - self.clock())


class VirtualRobotServer:
    """Serve a :class:`VirtualRobot` in a background thread.

    Parameters
    ----------
    robot : VirtualRobot
    transport : ``"pty"`` or ``"socket"``
    port : int
        TCP port for ``socket`` (0 = any free port); it binds 127.0.0.1 only.

    Use as a context manager, or call :meth:`start` and :meth:`stop`.
    :attr:`url` is what to give ``SerialRobot``: the pty's device path, or
    ``socket://127.0.0.1:PORT``.
    """

    def __init__(self, robot: VirtualRobot, transport: str = "pty", port: int = 0):
        if transport not in ("pty", "socket"):
            raise ValueError(f"transport must be 'pty' or 'socket', got {transport!r}")
        if not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f"port must be 0..65535, got {port!r}")
        self.robot = robot
        self.transport = transport
        self.port = port
        self.url = None
        self._stop = threading.Event()
        self._thread = None
        self._fds = []
        self._listener = None
        self._conn = None
        self._lock = threading.Lock()

    def start(self) -> str:
        if self.transport == "pty":
            master, slave = os.openpty()
            tty.setraw(slave)
            self._master, self._slave = master, slave
            self._fds = [master, slave]
            self.url = os.ttyname(slave)
        else:
            lst = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            lst.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                lst.bind(("127.0.0.1", self.port))
            except OSError as exc:
                lst.close()
                raise OSError(f"cannot listen on 127.0.0.1:{self.port}: {exc.strerror or exc}") from None
            lst.listen(1)
            lst.setblocking(False)
            self._listener = lst
            self.port = lst.getsockname()[1]
            self.url = f"socket://127.0.0.1:{self.port}"
        self._thread = threading.Thread(target=self._serve, name="virtual-robot", daemon=True)
        self._thread.start()
        return self.url

    def _serve(self) -> None:
        robot = self.robot
        try:
            while not self._stop.is_set():
                rfd = self._read_fd()
                wait = 0.01
                nd = robot.next_due()
                if nd is not None:
                    wait = min(wait, nd)
                readable = []
                if rfd is not None:
                    readable, _, _ = select.select([rfd], [], [], wait)
                else:
                    time.sleep(wait)
                if self._listener is not None and self._listener in readable:
                    self._accept()
                    continue
                if readable:
                    data = self._read(rfd)
                    with self._lock:
                        if data:
                            robot.receive(data)
                with self._lock:
                    robot.tick()
                    out = robot.pending()
                if out:
                    self._write(out)
        finally:
            self._close_all()

    def _read_fd(self):
        if self.transport == "pty":
            return self._master
        return self._conn if self._conn is not None else self._listener

    def _accept(self):
        try:
            conn, _ = self._listener.accept()
        except BlockingIOError:
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn = conn

    def _read(self, fd) -> bytes:
        try:
            if self.transport == "pty":
                return os.read(fd, 4096)
            data = fd.recv(4096)
            if not data:  # the client went away: wait for the next one
                fd.close()
                self._conn = None
            return data
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            if self.transport == "socket" and self._conn is not None:
                self._conn.close()
                self._conn = None
            return b""

    def _write(self, data: bytes) -> None:
        try:
            if self.transport == "pty":
                os.write(self._master, data)
            elif self._conn is not None:
                self._conn.sendall(data)
        except OSError:
            pass  # nobody is listening: the bytes are lost, as on a real link

    def _close_all(self) -> None:
        for fd in self._fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self._fds = []
        for s in (self._conn, self._listener):
            if s is not None:
                s.close()
        self._conn = self._listener = None

    def stop(self) -> None:
        """Stop serving, join the thread and close the pty or socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def __enter__(self):
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc):
        self.stop()
        return False
