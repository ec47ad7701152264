"""The robot firmware (issue 7, items 4 and 5): it builds for the ATmega328P
and fits with room to spare, its C++ modules pass their host tests under
AddressSanitizer and UBSan, the frame parser survives a bounded libFuzzer
run, and the real firmware ELF, run in simavr behind a UART-pty bridge,
answers :class:`SerialRobot` like the lab robot.

Without the AVR toolchain, simavr or clang each test skips and says which
tool is missing; with ``MSSLAM_REQUIRE_ALL=1`` (CI) a missing tool fails.
"""

from __future__ import annotations

import math
import os
import re
import selectors
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from msslam_teach.io.protocol import encode_command, encode_frame, parse_frame, parse_reply
from msslam_teach.io.serial_robot import SerialRobot

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware"
BUILD = FW / "build"
BOARD_ELF = BUILD / "uno" / "msslam_fw.elf"
SIM_ELF = BUILD / "sim" / "msslam_fw.elf"
BRIDGE = BUILD / "msslam-simavr"
REQUIRE_ALL = os.environ.get("MSSLAM_REQUIRE_ALL") == "1"
FLASH_BYTES, RAM_BYTES = 32768, 2048
DEBIAN_PACKAGES = "gcc-avr avr-libc arduino-core-avr arduino-mk simavr libsimavr-dev clang"

AVR_TOOLS = {"make": "make", "avr-gcc": "gcc-avr", "avr-size": "binutils-avr", "avr-nm": "binutils-avr"}
AVR_FILES = {"/usr/share/arduino/Arduino.mk": "arduino-mk", "/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h": "arduino-core-avr"}
SIMAVR_FILES = {"/usr/include/simavr/sim_avr.h": "libsimavr-dev"}


def need(what: str, tools=(), files=None) -> None:
    """Skip (or, with MSSLAM_REQUIRE_ALL=1, fail) naming the missing tools and why."""
    tools = dict(tools) if not isinstance(tools, dict) else tools
    missing = [f"{t} (Debian package {pkg})" for t, pkg in tools.items() if shutil.which(t) is None]
    missing += [f"{p} (Debian package {pkg})" for p, pkg in (files or {}).items() if not Path(p).exists()]
    if not missing:
        return
    msg = f"firmware test '{what}' needs {', '.join(missing)}; install with `apt-get install {DEBIAN_PACKAGES}` (.ci/run does)"
    if REQUIRE_ALL:
        pytest.fail(f"{msg} — MSSLAM_REQUIRE_ALL=1, so a missing tool is a failure, not a skip")
    pytest.skip(msg)


def run_make(*targets, timeout=900, **env):
    environ = dict(os.environ, **{k: str(v) for k, v in env.items()})
    proc = subprocess.run(["make", "-C", str(FW), *targets], capture_output=True, text=True, timeout=timeout, env=environ)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"make {' '.join(targets)} failed ({proc.returncode}):\n{out[-4000:]}"
    return out


def test_a_missing_tool_skips_with_its_package_or_fails_in_ci(monkeypatch):
    tool = {"no-such-avr-tool-xyz": "gcc-avr"}
    monkeypatch.setattr(sys.modules[__name__], "REQUIRE_ALL", False)
    with pytest.raises(pytest.skip.Exception, match=r"'build' needs no-such-avr-tool-xyz \(Debian package gcc-avr\)"):
        need("build", tool)
    monkeypatch.setattr(sys.modules[__name__], "REQUIRE_ALL", True)
    with pytest.raises(pytest.fail.Exception, match="MSSLAM_REQUIRE_ALL=1, so a missing tool is a failure"):
        need("build", tool, {"/no/such/Arduino.mk": "arduino-mk"})
    need("build", {"sh": "dash"})  # present: neither


# ---------------------------------------------------------------- build


@pytest.fixture(scope="module")
def firmware_build():
    need("build", {**AVR_TOOLS, "g++": "g++"}, AVR_FILES)
    out = run_make("firmware", "sim-firmware", "size")
    print(out)
    return out


SIZE_LINE = re.compile(r"^(\S+): flash (\d+) of (\d+) bytes \(([\d.]+)%\), RAM (\d+) of (\d+) bytes \(([\d.]+)%\)$", re.M)


def test_firmware_builds_and_fits_the_atmega328p(firmware_build):
    sizes = {Path(m.group(1)).parent.name: (int(m.group(2)), int(m.group(5))) for m in SIZE_LINE.finditer(firmware_build)}
    assert set(sizes) == {"uno", "sim"}, firmware_build
    for build, (flash, ram) in sizes.items():
        print(f"{build}: flash {flash} B = {100 * flash / FLASH_BYTES:.1f}% of 32 KB, RAM {ram} B = {100 * ram / RAM_BYTES:.1f}% of 2 KB")
        assert 4000 < flash < 0.75 * FLASH_BYTES, (build, flash)
        assert 300 < ram < 0.75 * RAM_BYTES, (build, ram)
    # the sizes printed are avr-size's own numbers
    sections = subprocess.run(["avr-size", "-A", str(BOARD_ELF)], capture_output=True, text=True, check=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\w+)\s+(\d+)", sections, re.M)}
    assert sizes["uno"] == (sec[".text"] + sec[".data"], sec[".data"] + sec[".bss"])


def test_board_build_has_no_simulated_plant_and_the_sim_build_has_one(firmware_build):
    def symbols(elf):
        return subprocess.run(["avr-nm", "-C", str(elf)], capture_output=True, text=True, check=True).stdout

    board, sim = symbols(BOARD_ELF), symbols(SIM_ELF)
    assert "SimPlant" not in board
    assert "SimPlant::ir_adc" in sim
    for elf_syms in (board, sim):  # the same core in both
        assert "msslam::parse_command(" in elf_syms and "msslam::Robot::send_scan(" in elf_syms


# ---------------------------------------------------------------- host tests and fuzzing


def test_host_unit_tests_pass_under_asan_and_ubsan():
    need("host-test", {"make": "make", "g++": "g++", "python3": "python3"})
    out = run_make("host-test")
    m = re.search(r"^(\d+) passed, (\d+) failed$", out, re.M)
    assert m, out[-3000:]
    assert int(m.group(2)) == 0 and int(m.group(1)) >= 30, out[-3000:]
    assert "runtime error" not in out and "AddressSanitizer" not in out


def test_fuzzing_the_frame_parser_finds_no_crash():
    need("fuzz", {"make": "make", "clang++": "clang"})
    crashes = BUILD / "fuzz" / "crashes"
    if crashes.exists():
        shutil.rmtree(crashes)
    out = run_make("fuzz", FUZZ_TIME=20)
    runs = re.search(r"Done (\d+) runs in (\d+) second", out)
    assert runs, out[-3000:]
    print(f"libFuzzer: {runs.group(1)} runs in {runs.group(2)} s")
    assert int(runs.group(1)) > 1000  # it really ran (about 1500 inputs/s on a free core)
    assert not any(crashes.iterdir()), list(crashes.iterdir())
    assert "ERROR: libFuzzer" not in out and "deadly signal" not in out


# ---------------------------------------------------------------- firmware in the loop


@pytest.fixture()
def bridge(firmware_build):
    """Start the simulated-plant firmware ELF in simavr: ``start(*bridge_args) -> pty path``.

    Every bridge started is stopped after the test, whatever happens; its
    stderr (the simulated vs wall time, faults injected) is printed.
    """
    need("simavr", {"cc": "gcc", "simavr": "simavr"}, SIMAVR_FILES)
    run_make("bridge")
    procs = []

    def start(*args):
        proc = subprocess.Popen([str(BRIDGE), "-t", "300", *args, str(SIM_ELF)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(FW))
        procs.append(proc)
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        line = proc.stdout.readline() if sel.select(timeout=20) else ""
        sel.close()
        assert line.startswith("pty /dev/"), f"bridge did not report its pty: {line!r} {proc.poll()}"
        return line.split()[1]

    started = time.monotonic()
    try:
        yield start
    finally:
        errors = []
        for proc in procs:
            proc.terminate()
            try:
                _, err = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            print(f"simavr session of {time.monotonic() - started:.2f} s:", err.strip())
            if proc.returncode != 0 or "real time" not in err:
                errors.append(err)
    assert not errors, errors


@pytest.fixture()
def simavr(bridge):
    """The pty of a firmware in simavr on a clean link."""
    return bridge()


def read_reply(port, seq, deadline_s=10.0):
    """Lines from ``port`` until the OK/ERR reply with ``seq``: (reply, all lines)."""
    lines = []
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        raw = port.readline()
        if not raw:
            continue
        lines.append(raw)
        frame = parse_frame(raw)
        if frame is None:
            continue
        reply = parse_reply(frame)
        if reply.seq == seq and reply.kind in ("OK", "ERR"):
            return reply, lines
    raise AssertionError(f"no reply for seq {seq} within {deadline_s} s; got {lines!r}")


def test_simavr_serial_robot_handshake_and_round_trips(simavr):
    t0 = time.monotonic()
    with SerialRobot(simavr, timeout=1.0, retries=5, first_seq=500) as robot:
        handshake_s = time.monotonic() - t0
        assert robot.name == "msslam-fw-sim"
        rtt = robot.ping()
        assert 0 < rtt < 0.5
        d = robot.drive(5.0)
        assert d == pytest.approx(5.0, abs=0.1)  # stops at the encoder target
        a = robot.turn(math.pi / 2)
        assert a == pytest.approx(math.pi / 2, abs=0.02)  # gyro, bias removed
        scan = robot.scan()
        ir = scan.get("ir").data
        assert len(ir.ranges) == 180
        finite = ir.ranges[ir.ranges < 1e9]
        assert len(finite) > 120 and finite.min() > 0 and finite.max() <= 100
        # start (10, 10) facing +y, 5 in ahead, a quarter turn left: facing -x at (10, 15),
        # the wall x = 0 is 10 in straight ahead (beams 89 and 90 at -0.5 and +0.5 degrees)
        ahead = ir.ranges[89:91]
        assert ahead == pytest.approx([10.0, 10.0], abs=2.0)
        compass = scan.get("compass").data
        assert abs(math.remainder(compass - math.pi, 2 * math.pi)) < 0.1
        assert scan.get("joist").data == 0.0  # y = 15 is between joists
        status = robot.status()
        assert status["motors"] == 0 and status["deadman_ms"] == 2000
        assert status["last_seq"] == 504  # PING 500, PING 501, DRIVE 502, TURN 503, SCAN 504
        print(f"handshake {handshake_s:.3f} s, PING round trip {rtt * 1000:.1f} ms, round trips {[round(t, 3) for t in robot.round_trips]}")


def test_simavr_rejects_corrupted_and_malformed_frames(simavr):
    with serial.Serial(simavr, 115200, timeout=0.2) as port:
        port.write(b"\n")
        good = encode_command(7, "PING")
        corrupted = good.replace(b"PING", b"PINF")  # one byte changed, the CRC kept
        cases = [
            (corrupted, 7, (1, "crc")),
            (b"\x00\x01\xfe\xffgarbage\x80\n", 0, (2, "frame")),
            (b"8 DRIVE " + b"1" * 150 + b"*00\n", 8, (5, "long")),
            (encode_frame(9, "DRIVE"), 9, (4, "range")),
            (encode_frame(10, "DRIVE", "500"), 10, (4, "range")),
            (encode_frame(11, "CONFIG", "deadman", "5"), 11, (4, "range")),
            (encode_frame(12, "JUMP"), 12, (3, "unknown")),
            (b"13 PING\n", 13, (2, "frame")),
        ]
        for frame, seq, (code, word) in cases:
            port.write(frame)
            reply, lines = read_reply(port, seq)
            assert (reply.kind, reply.code, reply.word) == ("ERR", code, word), (frame, lines)
        # and the firmware is fine afterwards
        port.write(good)
        reply, _ = read_reply(port, 7)
        assert (reply.kind, reply.command, reply.values) == ("OK", "PING", ("1", "msslam-fw-sim"))


def test_simavr_deadman_stops_the_motors_when_the_host_is_silent(simavr):
    with SerialRobot(simavr, timeout=1.0, first_seq=1000) as robot:
        assert robot.configure("deadman", 400) == 400
        assert robot.status()["motors"] == 0
    # a host that sends DRIVE 100 and then nothing (crashed, out of range)
    with serial.Serial(simavr, 115200, timeout=0.2) as port:
        t0 = time.monotonic()
        port.write(encode_command(2000, "DRIVE", 100.0))
        reply, _ = read_reply(port, 2000, deadline_s=5.0)
        waited = time.monotonic() - t0
    assert reply.kind == "OK" and reply.command == "DRIVE"
    distance, t_ms = float(reply.values[0]), int(reply.values[1])
    # stopped after 400 ms at 12 in/s, far short of 100 in
    assert 400 <= t_ms <= 420
    assert distance == pytest.approx(12.0 * 0.4, abs=0.6)
    assert 0.35 < waited < 3.0  # wall time: simavr may run below real time on a busy machine
    with SerialRobot(simavr, timeout=1.0, first_seq=3000) as robot:
        status = robot.status()
    assert status["motors"] == 0
    assert status["deadman_ms"] == 400
    assert status["last_seq"] == 3000  # the handshake PING; before it the DRIVE 2000
    print(f"dead-man: DRIVE 100 stopped after {t_ms} ms at {distance} in; reply {waited:.3f} s after sending")


def test_simavr_lossy_link_executes_every_command_exactly_once(bridge):
    # 10 % of lines dropped and 10 % corrupted, in both directions
    pty = bridge("-d", "0.1", "-c", "0.1", "-s", "11")
    with SerialRobot(pty, timeout=1.0, retries=12, first_seq=40000, handshake_timeout=15.0) as robot:
        before = robot.scan("compass").get("compass").data
        turns = [robot.turn(0.5) for _ in range(8)]
        drives = [robot.drive(2.0) for _ in range(4)]
        after = robot.scan("compass").get("compass").data
        stats = dict(robot.stats)
    print(f"lossy link: {stats}")
    assert turns == pytest.approx([0.5] * 8, abs=0.02)
    assert drives == pytest.approx([2.0] * 4, abs=0.1)
    # the magnetometer saw the robot turn by the sum of the replies: a TURN
    # executed twice would add 0.5 rad, one never executed would lack it
    assert abs(math.remainder(after - before - sum(turns), 2 * math.pi)) < 0.06
    assert stats["retries"] + stats["bad_lines"] + stats["timeouts"] > 0  # the faults did happen
