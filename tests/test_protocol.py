"""The link codec against the shared vectors, an independent CRC, and a bounded fuzz run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from msslam_teach.io import protocol as P
from msslam_teach.io.types import RangeScan, Reading, Scan
from msslam_teach.simconfig import NoiseConfig

ROOT = Path(__file__).resolve().parents[1]
VECTORS = ROOT / "firmware" / "protocol" / "vectors.json"


def bitwise_crc8(data: bytes) -> int:
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


@pytest.fixture(scope="module")
def vectors():
    return json.loads(VECTORS.read_text())


def test_crc_check_value_and_agreement_with_a_bitwise_crc():
    assert P.crc8(b"123456789") == 0xF4
    assert P.crc8(b"") == 0
    rng = np.random.default_rng(5)
    for _ in range(200):
        data = rng.integers(0, 256, size=int(rng.integers(0, 100)), dtype=np.uint8).tobytes()
        assert P.crc8(data) == bitwise_crc8(data)


def test_crc_catches_every_single_byte_change():
    line = b"123 DRIVE 12.5"
    base = P.crc8(line)
    for pos in range(len(line)):
        for x in range(1, 256):
            changed = bytearray(line)
            changed[pos] ^= x
            assert P.crc8(bytes(changed)) != base


def test_vectors_file_is_what_the_generator_writes():
    sys.path.insert(0, str(VECTORS.parent))
    try:
        import make_vectors
    finally:
        sys.path.pop(0)
    assert VECTORS.read_text() == make_vectors.render()


def test_crc_samples(vectors):
    assert vectors["crc"]["samples"][0] == {"input": "123456789", "crc": 0xF4}
    for s in vectors["crc"]["samples"]:
        assert bitwise_crc8(s["input"].encode()) == s["crc"]


def test_good_commands_parse(vectors):
    assert len(vectors["commands"]) >= 20
    for v in vectors["commands"]:
        line = bytes.fromhex(v["hex"])
        assert len(line) <= P.MAX_LINE + (1 if line.endswith(b"\r\n") else 0)
        body = line.rstrip(b"\r\n").rsplit(b"*", 1)[0]
        assert bitwise_crc8(body) == v["crc"], v["name"]
        cmd = P.parse_command(P.parse_frame(line))
        assert (cmd.seq, cmd.name) == (v["seq"], v["command"]), v["name"]
        assert len(cmd.args) == len(v["args"])


def test_bad_frames_get_their_error_and_seq(vectors):
    codes = set()
    for v in vectors["bad_frames"]:
        line = bytes.fromhex(v["hex"])
        with pytest.raises(P.FrameError) as info:
            P.parse_command(P.parse_frame(line))
        assert (info.value.code, info.value.seq) == (v["error"], v["seq"]), v["name"]
        assert info.value.reply() == v["reply"].encode()
        codes.add(v["error"])
    assert codes == {1, 2, 3, 4, 5}


def test_replies_and_empty_lines(vectors):
    for v in vectors["replies"]:
        r = P.parse_reply(P.parse_frame(bytes.fromhex(v["hex"])))
        assert (r.seq, r.kind) == (v["seq"], v["kind"])
    for v in vectors["empty_lines"]:
        assert P.parse_frame(bytes.fromhex(v["hex"])) is None


def test_numbers():
    assert P.format_number(-0.00001, 4) == "0"
    assert P.format_number(12.5) == "12.5" and P.format_number(3.0) == "3"
    assert P.parse_number("-3.25") == -3.25
    for bad in ("1e3", "+1", ".5", "nan", "inf", "1.", "", "--1"):
        with pytest.raises(ValueError):
            P.parse_number(bad)
    with pytest.raises(ValueError, match="finite"):
        P.format_number(float("nan"))


@pytest.mark.parametrize(
    "seq,fields,needle",
    [(-1, ("PING",), "seq"), (65536, ("PING",), "seq"), (1, ("A B",), "spaces"), (1, ("A*",), "spaces"), (1, ("",), "non-empty"), (1, ("x" * 95,), "longer")],
)
def test_encode_frame_rejects_bad_input(seq, fields, needle):
    with pytest.raises(ValueError, match=needle):
        P.encode_frame(seq, *fields)


def test_scan_round_trip_and_line_length():
    noise = NoiseConfig()
    angles = noise.beam_angles()
    rng = np.random.default_rng(2)
    ranges = rng.uniform(0, 100, angles.size)
    ranges[::7] = np.inf
    scan = Scan(
        [Reading("ir", 12.0, RangeScan(angles, ranges, 100.0)), Reading("joist", 12.0, 1.0), Reading("light", 12.0, -0.4213), Reading("compass", 12.0, 3.0)]
    )
    lines = P.encode_scan(65535, scan, 4294967295)
    assert len(lines) == 15 + 3 + 1 and all(len(l) <= P.MAX_LINE for l in lines)
    replies = [P.parse_reply(P.parse_frame(l)) for l in lines]
    assert replies[-1].command == "SCAN" and replies[-1].values == ("18",)
    back = P.decode_scan(replies[:-1][::-1] + replies[:3])  # any order, duplicates count once
    ir = back.get("ir").data
    assert np.allclose(ir.angles, angles, atol=1e-12)
    assert np.array_equal(np.isinf(ir.ranges), np.isinf(ranges))
    ok = np.isfinite(ranges)
    assert np.abs(ir.ranges[ok] - ranges[ok]).max() <= 0.05 + 1e-9
    assert back.get("light").data == pytest.approx(-0.4213) and back.get("joist").t == pytest.approx(4294967.295)
    worst = P.encode_frame(65535, "DATA", "ir", "4294967295", "179", "180", *["9999"] * 12)
    assert len(worst) == P.MAX_LINE
    with pytest.raises(ValueError, match="missing"):
        P.decode_scan(replies[1:-1])


def test_bounded_fuzz_run_finds_no_failure(tmp_path, vectors):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    for i, v in enumerate(vectors["commands"] + vectors["bad_frames"] + vectors["replies"]):
        (corpus / f"v{i}").write_bytes(bytes.fromhex(v["hex"]))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "fuzz_protocol_codec.py"), "-runs=6000", "-seed=1", "-max_len=200", str(corpus)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Done 6000 runs" in proc.stderr
