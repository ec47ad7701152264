"""The lab robot over a serial link: a RobotSource on pyserial (thesis §3.1.1, §3.2).

:class:`SerialRobot` speaks ``firmware/PROTOCOL.md`` to the thesis robot
(over its BlueSMiRF Bluetooth module or a USB cable), to the firmware in
simavr, or to the virtual robot. Every algorithm and exercise runs on it
unchanged, because it is just another :class:`RobotSource`: ``turn`` and
``drive`` return what the gyro and the encoder measured, ``scan`` the
readings.

The link is unreliable, so every command is an *exchange*: send the frame,
wait for the reply with the same seq, drop stale or damaged lines, send the
same frame again on a timeout or a bad CRC, give up after ``retries`` tries.
The robot answers a repeated seq from its cache, so a retry never moves the
robot twice.
"""

from __future__ import annotations

import json
import math
import random
import time
from collections import Counter
from pathlib import Path

import numpy as np
import serial

from msslam_teach.io.log import LogWriter
from msslam_teach.io.protocol import (
    ERR_BUSY,
    ERR_CRC,
    ERR_FRAME,
    ERR_LONG,
    MAX_DRIVE,
    MAX_SEQ,
    MAX_TURN,
    PROTOCOL_VERSION,
    FrameError,
    decode_scan,
    encode_command,
    parse_frame,
    parse_number,
    parse_reply,
)
from msslam_teach.io.source import RobotSource
from msslam_teach.io.types import Control, Scan


class RobotLinkError(OSError):
    """The link to the robot failed; the message says what to check."""


class PortNotFoundError(RobotLinkError):
    """The serial port does not exist."""


class PortBusyError(RobotLinkError):
    """Another program has the serial port open."""


class NoReplyError(RobotLinkError):
    """The robot did not answer a command within its tries."""


class ProtocolMismatchError(RobotLinkError):
    """The robot speaks another protocol version."""


def _open_port(url: str, baudrate: int, exclusive: bool):
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=0.01, write_timeout=2.0, exclusive=exclusive)
    except serial.SerialException as exc:
        text = str(exc)
        errno = getattr(exc, "errno", None)
        if "exclusively lock" in text or errno == 16 or "Errno 16" in text or "Resource temporarily unavailable" in text:
            raise PortBusyError(f"serial port '{url}' is busy: another program (a terminal, the Arduino IDE, another notebook) has it open") from None
        if errno == 2 or "Errno 2" in text or "No such file" in text:
            raise PortNotFoundError(f"serial port '{url}' does not exist: is the robot plugged in or paired (rfcomm bind), and is the name right?") from None
        if "Connection refused" in text or "Errno 111" in text:
            raise RobotLinkError(f"nothing is listening at '{url}': start the robot (msslam-teach virtual-robot --socket PORT) first") from None
        if "Permission denied" in text or "Errno 13" in text:
            raise RobotLinkError(f"no permission to open serial port '{url}': add yourself to the dialout group") from None
        raise RobotLinkError(f"cannot open serial port '{url}': {text}") from None
    except ValueError as exc:
        raise ValueError(f"serial port '{url}': {exc}") from None


class SerialRobot(RobotSource):
    """A robot on a serial port (or any pyserial URL) speaking protocol v1.

    Parameters
    ----------
    port_or_url : str
        ``/dev/rfcomm0``, ``/dev/ttyUSB0``, a pty path, ``socket://127.0.0.1:PORT``
        or ``loop://`` — anything :func:`serial.serial_for_url` opens.
    baudrate : int
        115200 for the BlueSMiRF of the thesis robot.
    timeout : float
        Seconds to wait for a reply before sending the frame again.
    retries : int
        Tries per command before :class:`NoReplyError`.
    log : str, Path or None
        Write every step (turn, drive, scan) to this JSON Lines log, the
        format of :class:`~msslam_teach.io.log.LogWriter`, with the exchanges
        of the step under ``"link"``; :class:`~msslam_teach.io.log.LogReplay`
        and ``msslam-teach replay`` read it.
    log_header : dict, optional
        Extra header fields, e.g. ``{"map": world.to_dict(), "sensors": [...]}``
        (``replay`` needs the map).
    handshake_timeout : float
        Seconds to keep sending PING after opening (boards reset on open).
    ir_fov, ir_max_range : float
        The IR scanner's field of view (rad) and range (in), for the
        :class:`RangeScan` readings.
    first_seq : int, optional
        The first seq; by default a random one (see PROTOCOL.md §5).
    busy_timeout : float
        Longest wait for a motion the robot reports ``busy``, s.
    exclusive : bool
        Lock the port so a second program cannot open it.

    Attributes
    ----------
    stats : Counter
        ``commands``, ``sent`` (frames, retries included), ``retries``,
        ``timeouts``, ``bad_lines`` (failed CRC or framing), ``stale``
        (other seqs), ``busy``, ``error_replies``.
    round_trips : list of float
        Seconds from the first send of each command to its complete reply.
    exchanges : list of dict
        Every completed exchange of the session: ``seq``, ``cmd``, ``tries``
        and ``rtt_ms`` (the handshake's PING first).
    name : str
        The robot's name from the PING handshake.
    """

    def __init__(
        self,
        port_or_url: str,
        baudrate: int = 115200,
        timeout: float = 1.0,
        retries: int = 5,
        log=None,
        log_header: dict | None = None,
        handshake_timeout: float = 5.0,
        ir_fov: float = math.pi,
        ir_max_range: float = 100.0,
        first_seq: int | None = None,
        busy_timeout: float = 60.0,
        exclusive: bool = True,
    ):
        if not isinstance(port_or_url, str) or not port_or_url:
            raise ValueError(f"port_or_url must be a port name or URL, got {port_or_url!r}")
        for label, v in (("timeout", timeout), ("handshake_timeout", handshake_timeout), ("busy_timeout", busy_timeout)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"{label} must be > 0 seconds, got {v!r}")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 1:
            raise ValueError(f"retries must be an integer >= 1, got {retries!r}")
        if first_seq is not None and (not isinstance(first_seq, int) or not 0 <= first_seq <= MAX_SEQ):
            raise ValueError(f"first_seq must be 0..{MAX_SEQ}, got {first_seq!r}")
        self.url = port_or_url
        self.timeout = float(timeout)
        self.retries = retries
        self.handshake_timeout = float(handshake_timeout)
        self.busy_timeout = float(busy_timeout)
        self.ir_fov = float(ir_fov)
        self.ir_max_range = float(ir_max_range)
        self._seq = random.SystemRandom().randrange(MAX_SEQ + 1) if first_seq is None else first_seq
        self.stats = Counter()
        self.round_trips = []
        self._buf = bytearray()
        self._pending = {}
        self._exchanges = []
        self.exchanges = []
        self._log = None
        self._ser = _open_port(port_or_url, baudrate, exclusive)
        try:
            self.name = self._handshake()
            if log is not None:
                header = {"source": "serial", "port": port_or_url, "robot": self.name, "protocol": PROTOCOL_VERSION}
                header.update(log_header or {})
                self._log = _LinkLogWriter(log, header)
        except BaseException:
            self._ser.close()
            raise

    # -- the link -------------------------------------------------------
    def _next_seq(self) -> int:
        seq = self._seq
        self._seq = (self._seq + 1) % (MAX_SEQ + 1)
        return seq

    def _readline(self, deadline: float):
        """One line (bytes, ``\\n`` included) or None at the deadline."""
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                line = bytes(self._buf[: nl + 1])
                del self._buf[: nl + 1]
                return line
            if len(self._buf) > 4096:  # no newline in a long stretch: noise
                self.stats["bad_lines"] += 1
                self._buf.clear()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                self._set_timeout(min(remaining, 0.05))
                chunk = self._ser.read(1)  # wait (a slice of the deadline) for the first byte
                if chunk:
                    self._set_timeout(0)  # then take whatever else has arrived, without waiting
                    chunk += self._ser.read(4096)
            except serial.SerialException as exc:
                raise RobotLinkError(f"the link to the robot on '{self.url}' failed: {exc}") from None
            if chunk:
                self._buf.extend(chunk)

    def _set_timeout(self, seconds: float) -> None:
        if self._ser.timeout != seconds:  # changing it reconfigures the port
            self._ser.timeout = seconds

    def _write(self, frame: bytes) -> None:
        try:
            self._ser.write(frame)
            self._ser.flush()
        except (serial.SerialException, OSError) as exc:
            raise RobotLinkError(f"cannot write to the robot on '{self.url}': {exc}") from None
        self.stats["sent"] += 1

    def command(self, name: str, *args, tries: int | None = None):
        """One exchange: send ``name args`` until its reply arrives.

        Returns
        -------
        (values, data) : (tuple of str, list of Reply)
            The OK reply's result fields, and the DATA replies (SCAN only).

        Raises
        ------
        NoReplyError
            After ``tries`` (default :attr:`retries`) tries without a reply.
        ValueError
            If the robot rejects the command (``ERR 3 unknown``, ``ERR 4 range``).
        """
        tries = self.retries if tries is None else tries
        seq = self._next_seq()
        frame = encode_command(seq, name, *args)
        self.stats["commands"] += 1
        t_start = time.monotonic()
        busy_until = t_start + self.busy_timeout
        attempt = 0
        data = {}  # DATA lines of this seq, kept across tries: a retry's cached reply fills the gaps
        while attempt < tries:
            attempt += 1
            if attempt > 1:
                self.stats["retries"] += 1
            self._write(frame)
            deadline = time.monotonic() + self.timeout
            result = self._await(seq, name, deadline, data, busy_until)
            if result == "busy":
                attempt -= 1  # the robot is alive and still moving: not a failed try
                continue
            if isinstance(result, tuple):
                rtt = time.monotonic() - t_start
                self.round_trips.append(rtt)
                exchange = {"seq": seq, "cmd": name, "tries": attempt, "rtt_ms": round(rtt * 1000, 3)}
                self._exchanges.append(exchange)
                self.exchanges.append(exchange)
                return result[0], result[1]
        raise NoReplyError(
            f"the robot on '{self.url}' did not answer {name} (seq {seq}) after {tries} tries of {self.timeout:g} s: "
            "is it switched on, in range and running the msslam firmware?"
        )

    def _await(self, seq, name, deadline, data, busy_until):
        """Read until the reply to ``seq``; returns (values, data), "retry" or "busy"."""
        while True:
            line = self._readline(deadline)
            if line is None:
                self.stats["timeouts"] += 1
                return "retry"
            try:
                frame = parse_frame(line)
                if frame is None:
                    continue
                reply = parse_reply(frame)
            except FrameError as exc:
                self.stats["bad_lines"] += 1
                if exc.code == ERR_CRC and exc.seq == seq:
                    return "retry"  # our reply, damaged: ask again at once
                continue
            except ValueError:
                self.stats["bad_lines"] += 1
                continue
            if reply.seq != seq:
                self.stats["stale"] += 1
                continue
            if reply.kind == "DATA":
                first = reply.values[0] if reply.sensor == "ir" and reply.values else ""
                data[(reply.sensor, first)] = reply
                continue
            if reply.kind == "ERR":
                self.stats["error_replies"] += 1
                if reply.code == ERR_BUSY:
                    self.stats["busy"] += 1
                    if time.monotonic() > busy_until:
                        raise NoReplyError(f"the robot on '{self.url}' was still busy with {name} after {self.busy_timeout:g} s")
                    # wait a little for the motion, then retry (which also feeds the dead-man timer)
                    self._readline_quiet(min(self.timeout, 0.2))
                    return "busy"
                if reply.code in (ERR_CRC, ERR_FRAME, ERR_LONG):
                    return "retry"  # the frame was damaged on its way
                raise ValueError(f"the robot rejected {name} (seq {seq}): ERR {reply.code} {reply.word}")
            if reply.command != name:
                self.stats["stale"] += 1
                continue
            if name == "SCAN":
                try:
                    n = int(reply.values[0])
                except (IndexError, ValueError):
                    self.stats["bad_lines"] += 1
                    continue
                if len(data) != n:
                    self.stats["incomplete_scans"] += 1
                    return "retry"
            return reply.values, list(data.values())

    def _readline_quiet(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                chunk = self._ser.read(max(1, self._ser.in_waiting))
            except serial.SerialException:
                return
            if chunk:
                self._buf.extend(chunk)
            else:
                time.sleep(0.01)

    def _handshake(self) -> str:
        self._write(b"\n")  # ends any half line in the robot's buffer
        tries = max(self.retries, int(math.ceil(self.handshake_timeout / self.timeout)))
        try:
            values, _ = self.command("PING", tries=tries)
        except NoReplyError:
            raise NoReplyError(
                f"no robot answered PING on '{self.url}' within {tries * self.timeout:g} s: is it switched on, "
                "paired and flashed with the msslam firmware (make -C firmware upload)?"
            ) from None
        if len(values) < 2 or values[0] != str(PROTOCOL_VERSION):
            raise ProtocolMismatchError(f"the robot on '{self.url}' speaks protocol {values[0] if values else '?'}, this host speaks {PROTOCOL_VERSION}")
        return values[1]

    # -- RobotSource -----------------------------------------------------
    def _flush_step(self, scan=None) -> None:
        p = self._pending
        if not p and scan is None:
            return
        control = Control(
            turn=p.get("turn", 0.0), drive=p.get("drive", 0.0), turn_requested=p.get("turn_requested", 0.0), drive_requested=p.get("drive_requested", 0.0)
        )
        if self._log is not None:
            self._log.write_step(control, Scan(scan or ()), link=self._exchanges)
        self._pending = {}
        self._exchanges = []

    def turn(self, angle: float) -> float:
        """TURN: returns the gyro-measured turn, rad (|angle| <= 6.2832)."""
        angle = float(angle)
        if not np.isfinite(angle) or abs(angle) > MAX_TURN:
            raise ValueError(f"turn angle must be within +-{MAX_TURN} rad, got {angle!r}")
        if "turn" in self._pending or "drive" in self._pending:
            self._flush_step()
        values, _ = self.command("TURN", angle)
        actual = parse_number(values[0])
        self._pending.update(turn=actual, turn_requested=angle)
        return actual

    def drive(self, distance: float) -> float:
        """DRIVE: returns the encoder-measured distance, in (|distance| <= 200)."""
        distance = float(distance)
        if not np.isfinite(distance) or abs(distance) > MAX_DRIVE:
            raise ValueError(f"drive distance must be within +-{MAX_DRIVE:g} in, got {distance!r}")
        if "drive" in self._pending:
            self._flush_step()
        values, _ = self.command("DRIVE", distance)
        actual = parse_number(values[0])
        self._pending.update(drive=actual, drive_requested=distance)
        return actual

    def scan(self, sensor: str | None = None) -> Scan:
        """SCAN every sensor (or one); ends the step in the log."""
        _, data = self.command("SCAN", *(() if sensor is None else (sensor,)))
        scan = decode_scan(data, fov=self.ir_fov, max_range=self.ir_max_range)
        self._flush_step(scan)
        return scan

    # -- the other commands -------------------------------------------------
    def ping(self) -> float:
        """PING once; returns the round-trip time, s."""
        self.command("PING")
        return self.round_trips[-1]

    def stop(self) -> None:
        """STOP: motors off at once."""
        self.command("STOP")

    def status(self) -> dict:
        """STATUS: ``{"motors", "deadman_ms", "uptime_ms", "last_seq"}``."""
        values, _ = self.command("STATUS")
        keys = ("motors", "deadman_ms", "uptime_ms", "last_seq")
        if len(values) != 4:
            raise RobotLinkError(f"STATUS reply has {len(values)} fields, expected 4: {values!r}")
        return {k: int(v) for k, v in zip(keys, values)}

    def configure(self, key: str, value: int) -> int:
        """CONFIG ``key`` (``deadman`` ms, ``ir_beams``); returns the value in force."""
        values, _ = self.command("CONFIG", key, int(value))
        return int(values[1])

    def close(self) -> None:
        """Write the last step to the log, close the log and the port."""
        try:
            self._flush_step()
        finally:
            if self._log is not None:
                self._log.close()
            if self._ser is not None and self._ser.is_open:
                self._ser.close()


class _LinkLogWriter(LogWriter):
    """A :class:`LogWriter` whose step lines also carry the step's exchanges."""

    def write_step(self, control, scan, truth=None, link=None) -> None:
        super().write_step(control, scan, truth, extra={"link": list(link or [])})


def read_link_stats(path) -> dict:
    """Exchanges recorded in a serial-robot log: counts of commands, tries and round trips."""
    tries, rtts, cmds = [], [], Counter()
    with open(Path(path), encoding="utf-8") as fh:
        next(fh)
        for text in fh:
            for ex in json.loads(text).get("link", []):
                tries.append(ex["tries"])
                rtts.append(ex["rtt_ms"])
                cmds[ex["cmd"]] += 1
    return {"commands": dict(cmds), "tries": tries, "rtt_ms": rtts}
