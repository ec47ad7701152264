"""Atheris fuzz target for the Python link codec and the virtual robot's frame handling.

Run by tests/test_protocol.py for a bounded number of inputs::

    python tests/fuzz_protocol_codec.py -runs=6000 -seed=1

Properties: ``parse_frame`` only ever raises :class:`FrameError`; a frame it
accepts re-encodes to the same bytes; commands and replies fail only with
``FrameError`` / ``ValueError``; whatever bytes arrive, the virtual robot
never raises and every line it sends is a valid frame.
"""

import sys

import atheris

with atheris.instrument_imports():
    from msslam_teach.io import protocol
    from msslam_teach.io.virtual_robot import VirtualRobot
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.world.builtin import load_map

ROBOT = VirtualRobot(Simulator(load_map("default"), seed=0))


def check(data: bytes) -> None:
    try:
        frame = protocol.parse_frame(data)
    except protocol.FrameError as exc:
        assert exc.code in (1, 2, 5), exc.code
        assert 0 <= exc.seq <= protocol.MAX_SEQ
        assert protocol.parse_frame(exc.reply()) is not None
        frame = None
    if frame is not None:
        content = data.rstrip(b"\n").removesuffix(b"\r") + b"\n"
        if not content.startswith(b"0") or content.startswith(b"0 "):
            assert protocol.encode_frame(frame.seq, *frame.fields) == content, (data, frame)
        for parse in (lambda f: protocol.parse_command(f), lambda f: protocol.parse_reply(f)):
            try:
                parse(frame)
            except ValueError:
                pass
    ROBOT.receive(data if len(data) < 400 else data[:400])
    out = ROBOT.pending(now=float("inf"))
    for line in out.splitlines(keepends=True):
        assert line.endswith(b"\n") and protocol.parse_frame(line) is not None, line


def main():
    atheris.Setup(sys.argv, lambda data: check(bytes(data) + b"\n" if not data.endswith(b"\n") else bytes(data)))
    atheris.Fuzz()


if __name__ == "__main__":
    main()
