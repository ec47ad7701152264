"""The robot link protocol, version 1 (``firmware/PROTOCOL.md``; thesis §3.1.1, §3.2).

One frame is one ASCII line ``<seq> <CMD> [args...]*HH\\n``: ``HH`` is the
CRC-8/SMBUS (polynomial 0x07, init 0, no reflection, no final xor) of every
byte before the ``*``, as two upper-case hex digits. Replies echo the seq:
``<seq> OK <CMD> [results...]``, ``<seq> ERR <code> <word>`` and, for SCAN,
``<seq> DATA <sensor> <t_ms> <values...>`` lines before the ``OK SCAN <n>``.

This module is the codec both ends of the link use in Python: the host
(:class:`~msslam_teach.io.serial_robot.SerialRobot`) and the virtual robot
(:mod:`msslam_teach.io.virtual_robot`). It is pure: bytes in, values out.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from msslam_teach.io.types import RangeScan, Reading, Scan

PROTOCOL_VERSION = 1
MAX_LINE = 96
"""Longest frame in bytes, the ``\\n`` included (a ``\\r`` before it is not counted)."""
MAX_SEQ = 65535
IR_PER_LINE = 12
"""At most this many IR ranges on one DATA line."""

ERR_CRC, ERR_FRAME, ERR_UNKNOWN, ERR_RANGE, ERR_LONG, ERR_BUSY = 1, 2, 3, 4, 5, 6
ERROR_WORDS = {ERR_CRC: "crc", ERR_FRAME: "frame", ERR_UNKNOWN: "unknown", ERR_RANGE: "range", ERR_LONG: "long", ERR_BUSY: "busy"}

COMMANDS = ("PING", "DRIVE", "TURN", "SCAN", "STOP", "STATUS", "CONFIG")
SCAN_SENSORS = ("ir", "joist", "light", "compass")
MAX_DRIVE = 200.0
"""Largest DRIVE distance, inches."""
MAX_TURN = 6.2832
"""Largest TURN angle, radians (one full turn)."""
CONFIG_KEYS = {"deadman": (100, 60000, 2000), "ir_beams": (1, 360, 180)}
"""``key: (min, max, default)`` of every CONFIG setting (integers)."""

_NUMBER = re.compile(rb"-?[0-9]+(\.[0-9]+)?\Z")
_INTEGER = re.compile(rb"-?[0-9]+\Z")
_SEQ = re.compile(rb"([0-9]{1,5}) ")
_HEX = b"0123456789ABCDEF"


def _crc_table() -> tuple:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _crc_table()


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS of ``data``: polynomial x^8 + x^2 + x + 1 (0x07), init 0.

    ``crc8(b"123456789") == 0xF4`` (the catalogue's check value).
    """
    if isinstance(data, str):
        data = data.encode("ascii")
    crc = 0
    for b in data:
        crc = _TABLE[crc ^ b]
    return crc


class FrameError(ValueError):
    """A frame the receiver must answer with ``<seq> ERR <code> <word>``.

    Attributes
    ----------
    code : int
        1 crc, 2 frame, 3 unknown, 4 range, 5 long (6 busy is never raised
        by the codec).
    seq : int
        The frame's seq if it was readable, else 0.
    """

    def __init__(self, code: int, seq: int, detail: str):
        self.code = int(code)
        self.word = ERROR_WORDS[self.code]
        self.seq = int(seq)
        super().__init__(f"{self.word} (ERR {self.code}): {detail}")

    def reply(self) -> bytes:
        """The error reply frame for this error."""
        return encode_frame(self.seq, "ERR", str(self.code), self.word)


@dataclass(frozen=True)
class Frame:
    """A parsed frame: its seq and its space-separated fields after the seq."""

    seq: int
    fields: tuple
    crc: int

    @property
    def kind(self) -> str:
        return self.fields[0] if self.fields else ""


def format_number(value: float, decimals: int = 4) -> str:
    """A float in the protocol's number grammar ``-?[0-9]+(.[0-9]+)?``.

    Rounded to ``decimals`` places, trailing zeros dropped; ``-0`` is ``0``.
    """
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"a protocol number must be finite, got {value!r}")
    text = f"{value:.{int(decimals)}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    if text in ("-0", ""):
        text = "0"
    return text


def parse_number(field) -> float:
    """A protocol number (``-?digits[.digits]``, no exponent, no inf/nan) as a float."""
    raw = field.encode("ascii") if isinstance(field, str) else bytes(field)
    if not _NUMBER.match(raw):
        raise ValueError(f"{raw!r} is not a protocol number (expected -?digits[.digits])")
    return float(raw)


def encode_frame(seq: int, *fields) -> bytes:
    """``seq`` and ``fields`` as one framed line ``<seq> f1 f2 ...*HH\\n``.

    Raises
    ------
    ValueError
        If ``seq`` is not in 0..65535, a field is empty or holds a space,
        ``*`` or a non-printable character, or the line exceeds 96 bytes.
    """
    if isinstance(seq, bool) or not isinstance(seq, (int, np.integer)) or not 0 <= int(seq) <= MAX_SEQ:
        raise ValueError(f"seq must be an integer in 0..{MAX_SEQ}, got {seq!r}")
    parts = [str(int(seq))]
    for f in fields:
        text = f if isinstance(f, str) else format_number(f) if isinstance(f, float) else str(f)
        if not text or any(c in text for c in " *") or not all(0x21 <= ord(c) <= 0x7E for c in text):
            raise ValueError(f"frame field {text!r} must be non-empty printable ASCII without spaces or '*'")
        parts.append(text)
    body = " ".join(parts).encode("ascii")
    line = body + b"*" + f"{crc8(body):02X}".encode("ascii") + b"\n"
    if len(line) > MAX_LINE:
        raise ValueError(f"frame of {len(line)} bytes is longer than the protocol's {MAX_LINE}: {line[:40]!r}...")
    return line


def readable_seq(content: bytes) -> int:
    """The seq at the start of ``content`` if it is readable (1–5 digits, <= 65535, then a space), else 0."""
    m = _SEQ.match(content)
    if m is None:
        return 0
    value = int(m.group(1))
    return value if value <= MAX_SEQ else 0


def parse_frame(line: bytes) -> Frame | None:
    """Check and split one received line (protocol §"Checking a frame").

    Parameters
    ----------
    line : bytes
        One line, with or without its ``\\n`` (and optional ``\\r``).

    Returns
    -------
    Frame, or None for an empty line (which is ignored, never answered).

    Raises
    ------
    FrameError
        In the order the spec fixes: too long (5), binary / no ``*HH`` (2),
        bad CRC (1), bad fields or seq (2).
    """
    content = bytes(line)
    if content.endswith(b"\n"):
        content = content[:-1]
    if content.endswith(b"\r"):
        content = content[:-1]
    seq = readable_seq(content)
    if len(content) + 1 > MAX_LINE:
        raise FrameError(ERR_LONG, seq, f"line of {len(content) + 1} bytes, at most {MAX_LINE}")
    if not content:
        return None
    if any(b < 0x20 or b > 0x7E for b in content):
        raise FrameError(ERR_FRAME, seq, "non-printable byte in the line")
    star = content.find(b"*")
    if star < 0 or len(content) != star + 3 or any(c not in _HEX for c in content[star + 1 :]):
        raise FrameError(ERR_FRAME, seq, "the line must end in '*' and two upper-case hex digits")
    body = content[:star]
    crc = int(content[star + 1 :], 16)
    if crc8(body) != crc:
        raise FrameError(ERR_CRC, seq, f"CRC {crc:02X} sent, {crc8(body):02X} computed")
    tokens = body.split(b" ")
    if len(tokens) < 2 or any(not t for t in tokens):
        raise FrameError(ERR_FRAME, seq, "fields must be separated by single spaces, seq then command")
    if not (1 <= len(tokens[0]) <= 5 and tokens[0].isdigit() and int(tokens[0]) <= MAX_SEQ):
        raise FrameError(ERR_FRAME, 0, f"seq {tokens[0]!r} is not an integer in 0..{MAX_SEQ}")
    return Frame(int(tokens[0]), tuple(t.decode("ascii") for t in tokens[1:]), crc)


# -- commands (what the robot receives) -------------------------------------


@dataclass(frozen=True)
class Command:
    """A checked command: ``name`` and its typed ``args``."""

    seq: int
    name: str
    args: tuple
    crc: int = 0


def _arg_number(frame, raw, lo, hi, what) -> float:
    try:
        value = parse_number(raw)
    except ValueError:
        raise FrameError(ERR_RANGE, frame.seq, f"{what} {raw!r} is not a number") from None
    if not lo <= value <= hi:
        raise FrameError(ERR_RANGE, frame.seq, f"{what} {raw} is outside {lo:g}..{hi:g}")
    return value


def parse_command(frame: Frame) -> Command:
    """Check a received frame's command and arguments (errors 3 unknown, 4 range)."""
    name, args = frame.fields[0], frame.fields[1:]
    if name not in COMMANDS:
        raise FrameError(ERR_UNKNOWN, frame.seq, f"unknown command {name!r}; expected one of {', '.join(COMMANDS)}")

    def count(n_min, n_max):
        if not n_min <= len(args) <= n_max:
            raise FrameError(ERR_RANGE, frame.seq, f"{name} takes {n_min}..{n_max} arguments, got {len(args)}")

    if name in ("PING", "STOP", "STATUS"):
        count(0, 0)
        typed = ()
    elif name == "DRIVE":
        count(1, 1)
        typed = (_arg_number(frame, args[0], -MAX_DRIVE, MAX_DRIVE, "distance"),)
    elif name == "TURN":
        count(1, 1)
        typed = (_arg_number(frame, args[0], -MAX_TURN, MAX_TURN, "angle"),)
    elif name == "SCAN":
        count(0, 1)
        if args and args[0] not in SCAN_SENSORS:
            raise FrameError(ERR_RANGE, frame.seq, f"SCAN sensor {args[0]!r}; expected one of {', '.join(SCAN_SENSORS)}")
        typed = tuple(args)
    else:  # CONFIG
        count(2, 2)
        key, raw = args
        if key not in CONFIG_KEYS:
            raise FrameError(ERR_RANGE, frame.seq, f"CONFIG key {key!r}; expected one of {', '.join(CONFIG_KEYS)}")
        lo, hi, _ = CONFIG_KEYS[key]
        if not _INTEGER.match(raw.encode("ascii")):
            raise FrameError(ERR_RANGE, frame.seq, f"CONFIG {key} value {raw!r} is not an integer")
        value = int(raw)
        if not lo <= value <= hi:
            raise FrameError(ERR_RANGE, frame.seq, f"CONFIG {key} {value} is outside {lo}..{hi}")
        typed = (key, value)
    return Command(frame.seq, name, typed, frame.crc)


def encode_command(seq: int, name: str, *args) -> bytes:
    """A command frame; float arguments are written with 6 decimals."""
    if name not in COMMANDS:
        raise ValueError(f"unknown command {name!r}; expected one of {', '.join(COMMANDS)}")
    fields = [format_number(a, 6) if isinstance(a, (float, np.floating)) else str(a) for a in args]
    return encode_frame(seq, name, *fields)


# -- replies (what the host receives) ---------------------------------------


@dataclass(frozen=True)
class Reply:
    """A reply frame: ``kind`` is ``OK``, ``ERR`` or ``DATA``.

    For ``OK``: ``command`` and ``values`` (the result fields as strings).
    For ``ERR``: ``code`` and ``word``. For ``DATA``: ``sensor``, ``t_ms`` and
    ``values``.
    """

    seq: int
    kind: str
    command: str = ""
    values: tuple = ()
    code: int = 0
    word: str = ""
    sensor: str = ""
    t_ms: int = 0


def parse_reply(frame: Frame) -> Reply:
    """Classify a checked frame as a reply; ``ValueError`` if it is not one."""
    f = frame.fields
    kind = f[0]
    if kind == "OK" and len(f) >= 2:
        return Reply(frame.seq, "OK", command=f[1], values=tuple(f[2:]))
    if kind == "ERR" and len(f) == 3 and f[1].isdigit():
        return Reply(frame.seq, "ERR", code=int(f[1]), word=f[2])
    if kind == "DATA" and len(f) >= 3 and f[2].isdigit():
        return Reply(frame.seq, "DATA", sensor=f[1], t_ms=int(f[2]), values=tuple(f[3:]))
    raise ValueError(f"frame {frame.seq} {' '.join(f)!r} is not a reply (OK, ERR or DATA)")


def beam_angles(n_beams: int, fov: float = np.pi) -> np.ndarray:
    """Beam ``i`` of ``n`` points ``(i - (n-1)/2) * fov/n`` from the heading (rad)."""
    n = int(n_beams)
    return (np.arange(n) - (n - 1) / 2.0) * (float(fov) / n)


def encode_scan(seq: int, scan: Scan, t_ms: int, sensors=SCAN_SENSORS) -> list:
    """The DATA lines and the ``OK SCAN n`` terminator for ``scan`` (the robot's side).

    IR ranges are sent as integer tenths of an inch (``-1`` out of range),
    at most :data:`IR_PER_LINE` per line; angles are implied by the beam
    count (see :func:`beam_angles`).
    """
    lines = []
    t = str(int(t_ms))
    for reading in scan:
        if reading.sensor not in sensors:
            continue
        if reading.sensor == "ir":
            rs = reading.data.ranges
            tenths = np.where(np.isfinite(rs), np.clip(np.round(rs * 10.0), 0, 9999), -1).astype(int)
            n = len(tenths)
            for first in range(0, n, IR_PER_LINE):
                chunk = tenths[first : first + IR_PER_LINE]
                lines.append(encode_frame(seq, "DATA", "ir", t, str(first), str(n), *map(str, chunk.tolist())))
        elif reading.sensor in ("joist", "light", "compass"):
            lines.append(encode_frame(seq, "DATA", reading.sensor, t, format_number(reading.data, 4 if reading.sensor == "joist" else 5)))
    lines.append(encode_frame(seq, "OK", "SCAN", str(len(lines))))
    return lines


def decode_scan(data: list, fov: float = np.pi, max_range: float = 100.0) -> Scan:
    """Readings from the DATA replies of one SCAN (the host's side).

    Parameters
    ----------
    data : list of Reply
        The DATA replies, in any order; IR pieces are put together by their
        first beam. Duplicates (a line received twice) count once.
    fov : float
        The IR field of view, rad (180° by default).
    max_range : float
        The IR range limit, in, for :class:`RangeScan`.

    Raises
    ------
    ValueError
        If a value is not a number, an IR piece does not fit its beam count,
        or beams are missing.
    """
    readings = {}
    ir_pieces = {}
    ir_meta = None
    for r in data:
        if r.sensor == "ir":
            if len(r.values) < 3:
                raise ValueError(f"DATA ir needs <first_beam> <n_beams> and ranges, got {r.values!r}")
            first, n = int(r.values[0]), int(r.values[1])
            ranges = [int(v) for v in r.values[2:]]
            if ir_meta is not None and ir_meta[0] != n:
                raise ValueError(f"DATA ir lines disagree on the beam count ({ir_meta[0]} and {n})")
            if first < 0 or first + len(ranges) > n or len(ranges) > IR_PER_LINE:
                raise ValueError(f"DATA ir piece at beam {first} with {len(ranges)} ranges does not fit {n} beams")
            ir_meta = (n, r.t_ms)
            ir_pieces[first] = ranges
        elif r.sensor in ("joist", "light", "compass"):
            if len(r.values) != 1:
                raise ValueError(f"DATA {r.sensor} takes one value, got {r.values!r}")
            readings[r.sensor] = Reading(r.sensor, r.t_ms / 1000.0, parse_number(r.values[0]))
        else:
            raise ValueError(f"DATA for unknown sensor {r.sensor!r}; expected one of {', '.join(SCAN_SENSORS)}")
    out = []
    if ir_meta is not None:
        n, t_ms = ir_meta
        tenths = np.full(n, -2, dtype=int)
        for first, ranges in ir_pieces.items():
            tenths[first : first + len(ranges)] = ranges
        if (tenths == -2).any():
            raise ValueError(f"DATA ir is missing {(tenths == -2).sum()} of {n} beams")
        ranges = np.where(tenths >= 0, tenths / 10.0, np.inf)
        out.append(Reading("ir", t_ms / 1000.0, RangeScan(angles=beam_angles(n, fov), ranges=ranges, max_range=float(max_range))))
    for name in ("joist", "light", "compass"):
        if name in readings:
            out.append(readings[name])
    return Scan(out)
