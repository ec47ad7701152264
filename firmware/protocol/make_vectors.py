"""Regenerate vectors.json, the link protocol's shared test vectors.

Run from the repository root: ``python firmware/protocol/make_vectors.py``.
The Python tests (tests/test_protocol.py) check that the committed file
equals what this script writes, and the firmware's host tests read it.
"""

from __future__ import annotations

import json
from pathlib import Path

from msslam_teach.io.protocol import FrameError, crc8, encode_frame, parse_command, parse_frame, parse_reply


def frame(body: str) -> bytes:
    return body.encode("ascii") + b"*" + f"{crc8(body.encode('ascii')):02X}".encode("ascii") + b"\n"


def with_crc(body: str, crc: int) -> bytes:
    return body.encode("ascii") + b"*" + f"{crc:02X}".encode("ascii") + b"\n"


def entry(name: str, line: bytes) -> dict:
    out = {"name": name, "hex": line.hex()}
    try:
        out["line"] = line.decode("ascii")
    except UnicodeDecodeError:
        pass
    return out


def good_command(name, body):
    line = frame(body)
    cmd = parse_command(parse_frame(line))
    out = entry(name, line)
    out.update({"crc": crc8(body.encode("ascii")), "seq": cmd.seq, "command": cmd.name, "args": body.split(" ")[2:]})
    return out


def bad(name, line):
    out = entry(name, line)
    try:
        frm = parse_frame(line)
        parse_command(frm)
    except FrameError as exc:
        out.update({"error": exc.code, "word": exc.word, "seq": exc.seq, "reply": exc.reply().decode("ascii")})
        return out
    raise AssertionError(f"vector {name} parsed without an error")


def reply(name, body):
    line = frame(body)
    r = parse_reply(parse_frame(line))
    out = entry(name, line)
    out.update({"crc": crc8(body.encode("ascii")), "seq": r.seq, "kind": r.kind, "fields": body.split(" ")[1:]})
    return out


def lower_hex_crc() -> bytes:
    """A frame with the right CRC written in lower-case hex (which is malformed)."""
    for seq in range(24, 100):
        body = f"{seq} STATUS"
        hexed = f"{crc8(body.encode('ascii')):02x}"
        if any(c in "abcdef" for c in hexed):
            return body.encode("ascii") + b"*" + hexed.encode("ascii") + b"\n"
    raise AssertionError("no seq gives a CRC with a hex letter")


def build() -> dict:
    crc_samples = ["123456789", "", "0 PING", "1 PING", "42 DRIVE 12.5", "7 OK PING 1 msslam-fw", "65535 STOP"]
    good = [
        good_command("ping", "1 PING"),
        good_command("ping seq 0", "0 PING"),
        good_command("ping largest seq", "65535 PING"),
        good_command("drive", "2 DRIVE 5"),
        good_command("drive fraction", "3 DRIVE 12.5"),
        good_command("drive backwards", "4 DRIVE -3.25"),
        good_command("drive at the limit", "5 DRIVE 200"),
        good_command("turn", "6 TURN 1.5708"),
        good_command("turn negative", "7 TURN -0.7854"),
        good_command("turn at the limit", "8 TURN -6.2832"),
        good_command("scan all", "9 SCAN"),
        good_command("scan ir", "10 SCAN ir"),
        good_command("scan joist", "11 SCAN joist"),
        good_command("scan light", "12 SCAN light"),
        good_command("scan compass", "13 SCAN compass"),
        good_command("stop", "14 STOP"),
        good_command("status", "15 STATUS"),
        good_command("config deadman", "16 CONFIG deadman 500"),
        good_command("config ir_beams", "17 CONFIG ir_beams 90"),
        good_command("seq with leading zeros", "00018 PING"),
    ]
    crlf = frame("19 PING")[:-1] + b"\r\n"
    g = entry("carriage return before newline", crlf)
    g.update({"crc": crc8(b"19 PING"), "seq": 19, "command": "PING", "args": []})
    good.append(g)
    longest = "20 DRIVE 1." + "0" * (95 - 3 - len("20 DRIVE 1."))
    g = good_command("longest line (96 bytes)", longest)
    assert len(frame(longest)) == 96
    good.append(g)

    ping = frame("21 PING")
    flipped = bytearray(frame("22 DRIVE 5"))
    flipped[3] ^= 0x01  # 'D' -> 'E'
    bads = [
        bad("wrong crc", with_crc("23 PING", crc8(b"23 PING") ^ 0x5A)),
        bad("one bit flipped in the body", bytes(flipped)),
        bad("crc in lower-case hex", lower_hex_crc()),
        bad("unreadable seq with a bad crc", with_crc("x1 PING", crc8(b"x1 PING") ^ 1)),
        bad("no star", b"25 PING\n"),
        bad("one hex digit", ping[:-2] + b"\n"),
        bad("three hex digits", ping[:-1] + b"0\n"),
        bad("text after the crc", ping[:-1] + b" \n"),
        bad("binary garbage", b"\x00\xff\xfe\x81\x12\n"),
        bad("binary byte inside a frame", b"26 PI\x80NG*00\n"),
        bad("tab instead of space", frame("27\tPING")),
        bad("double space", frame("28  PING")),
        bad("leading space", frame(" 29 PING")),
        bad("trailing space", frame("30 PING ")),
        bad("seq only", frame("31")),
        bad("no seq", frame("PING")),
        bad("seq not a number", frame("3a PING")),
        bad("seq too large", frame("65536 PING")),
        bad("seq of six digits", frame("100000 PING")),
        bad("negative seq", frame("-1 PING")),
        bad("unknown command", frame("32 JUMP")),
        bad("lower-case command", frame("33 ping")),
        bad("drive without distance", frame("34 DRIVE")),
        bad("drive not a number", frame("35 DRIVE five")),
        bad("drive too far", frame("36 DRIVE 200.01")),
        bad("drive with exponent", frame("37 DRIVE 1e2")),
        bad("drive nan", frame("38 DRIVE nan")),
        bad("drive two arguments", frame("39 DRIVE 1 2")),
        bad("drive bare dot", frame("40 DRIVE .5")),
        bad("drive plus sign", frame("41 DRIVE +5")),
        bad("turn too far", frame("42 TURN 6.3")),
        bad("turn missing", frame("43 TURN")),
        bad("scan unknown sensor", frame("44 SCAN sonar")),
        bad("scan two sensors", frame("45 SCAN ir joist")),
        bad("ping with an argument", frame("46 PING 1")),
        bad("stop with an argument", frame("47 STOP now")),
        bad("config unknown key", frame("48 CONFIG speed 5")),
        bad("config deadman too small", frame("49 CONFIG deadman 99")),
        bad("config deadman too large", frame("50 CONFIG deadman 60001")),
        bad("config not an integer", frame("51 CONFIG deadman 500.5")),
        bad("config missing value", frame("52 CONFIG deadman")),
        bad("config ir_beams zero", frame("53 CONFIG ir_beams 0")),
        bad("line of 97 bytes", frame("54 DRIVE 1." + "0" * (96 - 3 - len("54 DRIVE 1.")))),
        bad("very long line", b"55 SCAN " + b"x" * 300 + b"*00\n"),
        bad("long binary line", bytes(range(1, 10)) * 20 + b"\n"),
    ]
    assert len(bytes.fromhex(bads[-3]["hex"])) == 97
    replies = [
        reply("ping reply", "1 OK PING 1 msslam-fw"),
        reply("virtual ping reply", "1 OK PING 1 virtual"),
        reply("drive reply", "2 OK DRIVE 4.98 1020"),
        reply("turn reply", "6 OK TURN 1.5623 850"),
        reply("scan joist data", "11 DATA joist 15300 1"),
        reply("scan light data", "12 DATA light 15320 -0.42"),
        reply("scan compass data", "13 DATA compass 15340 3.1"),
        reply("scan ir data", "10 DATA ir 15200 0 180 -1 -1 995 1000 0 12 9999 450 451 452 453 454"),
        reply("scan terminator", "10 OK SCAN 15"),
        reply("stop reply", "14 OK STOP"),
        reply("status reply", "15 OK STATUS 0 2000 123456 14"),
        reply("config reply", "16 OK CONFIG deadman 500"),
        reply("error reply", "23 ERR 1 crc"),
        reply("busy reply", "60 ERR 6 busy"),
    ]
    return {
        "protocol": "msslam-teach robot link",
        "version": 1,
        "generated_by": "firmware/protocol/make_vectors.py",
        "max_line": 96,
        "crc": {
            "name": "CRC-8/SMBUS",
            "poly": 7,
            "init": 0,
            "reflect": False,
            "xorout": 0,
            "samples": [{"input": s, "crc": crc8(s.encode("ascii"))} for s in crc_samples],
        },
        "errors": {"1": "crc", "2": "frame", "3": "unknown", "4": "range", "5": "long", "6": "busy"},
        "commands": good,
        "bad_frames": bads,
        "replies": replies,
        "empty_lines": [entry("empty line", b"\n"), entry("carriage return only", b"\r\n")],
    }


def render() -> str:
    return json.dumps(build(), indent=1) + "\n"


if __name__ == "__main__":
    path = Path(__file__).with_name("vectors.json")
    path.write_text(render(), encoding="ascii")
    print(f"wrote {path}")
