"""The virtual robot: protocol answers, the seq cache, faults, busy, STOP, the dead-man timer, transports."""

import socket

import numpy as np
import pytest

from msslam_teach.cli import main
from msslam_teach.io import protocol as P
from msslam_teach.io.virtual_robot import LinkFaults, VirtualRobot, VirtualRobotServer, corrupt_line
from msslam_teach.sim.robot import Simulator
from msslam_teach.world.builtin import load_map

# every test here must stop the threads it starts (fixture in conftest.py)
pytestmark = pytest.mark.usefixtures("no_leftover_threads")


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def ask(robot, seq, *fields):
    robot.receive(P.encode_frame(seq, *fields))
    robot.tick()
    out = robot.pending(now=float("inf"))
    return [P.parse_reply(P.parse_frame(l)) for l in out.splitlines(keepends=True)]


def test_commands_and_replies():
    robot = VirtualRobot(Simulator(load_map("default"), seed=0))
    (r,) = ask(robot, 1, "PING")
    assert (r.seq, r.command, r.values) == (1, "PING", ("1", "virtual"))
    (r,) = ask(robot, 2, "DRIVE", "5")
    assert r.command == "DRIVE" and abs(float(r.values[0]) - 5) < 4 and r.values[1] == "833"  # 5 in at 6 in/s
    reps = ask(robot, 3, "SCAN")
    assert reps[-1].command == "SCAN" and int(reps[-1].values[0]) == len(reps) - 1
    assert {x.sensor for x in reps[:-1]} == {"ir", "joist", "light", "compass"}
    assert [x.sensor for x in ask(robot, 4, "SCAN", "compass")[:-1]] == ["compass"]
    (r,) = ask(robot, 5, "CONFIG", "ir_beams", "24")
    assert r.values == ("ir_beams", "24")
    ir = [x for x in ask(robot, 6, "SCAN", "ir")[:-1]]
    assert len(ir) == 2 and ir[0].values[1] == "24"
    (r,) = ask(robot, 7, "STATUS")
    assert r.values[0] == "0" and r.values[1] == "2000" and r.values[3] == "6"
    (r,) = ask(robot, 8, "JUMP")
    assert (r.kind, r.code, r.seq) == ("ERR", 3, 8)


def test_repeat_is_answered_from_the_cache_and_not_executed():
    robot = VirtualRobot(Simulator(load_map("default"), seed=0))
    first = ask(robot, 10, "DRIVE", "5")
    pose = robot.sim.true_pose()
    again = ask(robot, 10, "DRIVE", "5")
    assert again == first and np.array_equal(robot.sim.true_pose(), pose)
    assert robot.executions[(10, "DRIVE")] == 1 and robot.stats["repeats"] == 1
    # the same seq with another body (a new session) is a new command
    ask(robot, 10, "DRIVE", "4")
    assert robot.executions[(10, "DRIVE")] == 2
    scan1 = ask(robot, 11, "SCAN")
    assert ask(robot, 11, "SCAN") == scan1 and robot.sim.step_index == 1


def test_bad_frames_and_long_lines_are_answered_with_errors():
    robot = VirtualRobot(Simulator(load_map("default"), seed=0))
    robot.receive(b"12 PING*00\n" + b"7 SCAN " + b"x" * 500 + b"\n" + b"\x00\xff\n" + b"\n")
    out = [P.parse_reply(P.parse_frame(l)) for l in robot.pending(now=float("inf")).splitlines(keepends=True)]
    assert [(r.seq, r.code) for r in out] == [(12, 1), (7, 5), (0, 2)]
    assert sum(robot.executions.values()) == 0


def test_corrupt_line_changes_one_byte_and_never_a_newline():
    rng = np.random.default_rng(0)
    line = P.encode_frame(5, "OK", "DRIVE", "4.98", "1020")
    for _ in range(500):
        bad = corrupt_line(line, rng)
        diff = [i for i in range(len(line)) if bad[i] != line[i]]
        assert len(diff) == 1 and diff[0] < len(line) - 1 and bad.count(b"\n") == 1
        with pytest.raises(P.FrameError):
            P.parse_frame(bad)


def test_faults_are_seeded_and_counted():
    def session(seed):
        robot = VirtualRobot(Simulator(load_map("default"), seed=0), faults=LinkFaults(drop=0.2, corrupt=0.2, seed=seed))
        for seq in range(50):
            robot.receive(P.encode_frame(seq, "PING"))
        return dict(robot.stats), robot.pending(now=float("inf"))

    a, b, c = session(1), session(1), session(2)
    assert a == b and a != c
    stats = a[0]
    assert 3 <= stats["dropped_in"] <= 20 and 3 <= stats["corrupted_in"] <= 20 and stats["frames_in"] == 50


def test_disconnect_at_a_step():
    robot = VirtualRobot(Simulator(load_map("default"), seed=0), faults=LinkFaults(disconnect_at=2))
    assert len(ask(robot, 1, "SCAN")) > 1 and len(ask(robot, 2, "SCAN")) > 1
    assert ask(robot, 3, "PING") == [] and robot.stats["ignored_disconnected"] == 1


def test_timed_motion_busy_stop_and_deadman():
    clock = FakeClock()
    robot = VirtualRobot(Simulator(load_map("default"), seed=0), time_scale=1.0, clock=clock)
    assert ask(robot, 1, "DRIVE", "60") == []  # 10 s at 6 in/s: still moving
    assert robot.motors_on
    (r,) = ask(robot, 2, "PING")
    assert (r.kind, r.code, r.seq) == ("ERR", 6, 2)
    (r,) = ask(robot, 1, "DRIVE", "60")  # its own retry: busy too, and it feeds the dead-man timer
    assert r.code == 6
    clock.t += 3.0
    out = ask(robot, 3, "STOP")
    assert [x.command for x in out] == ["DRIVE", "STOP"]
    assert float(out[0].values[0]) == pytest.approx(18.0, abs=4.0) and not robot.motors_on
    # the dead-man: 2 s of silence while driving stops the motors
    assert ask(robot, 4, "DRIVE", "60") == []
    clock.t += 1.5
    robot.tick()
    assert robot.motors_on
    clock.t += 0.6
    robot.tick()
    out = [P.parse_reply(P.parse_frame(l)) for l in robot.pending(now=float("inf")).splitlines(keepends=True)]
    assert out[0].command == "DRIVE" and float(out[0].values[0]) < 20 and not robot.motors_on
    assert robot.stats["deadman_stops"] == 1
    (r,) = ask(robot, 5, "STATUS")
    assert r.values[0] == "0"
    # a motion that runs to its end
    (r,) = ask(robot, 6, "CONFIG", "deadman", "60000")
    ask(robot, 7, "TURN", "1")
    clock.t += 1.01
    robot.tick()
    (r,) = [P.parse_reply(P.parse_frame(l)) for l in robot.pending(now=float("inf")).splitlines(keepends=True)]
    assert r.command == "TURN" and r.values[1] == "1000"


@pytest.mark.parametrize("transport", ["pty", "socket"])
def test_server_answers_and_cleans_up(transport):
    import serial

    with VirtualRobotServer(VirtualRobot(Simulator(load_map("default"), seed=0)), transport) as server:
        port = serial.serial_for_url(server.url, timeout=2)
        try:
            port.write(P.encode_frame(9, "PING"))
            line = port.readline()
        finally:
            port.close()
    assert P.parse_reply(P.parse_frame(line)).values == ("1", "virtual")
    if transport == "socket":
        assert server.url.startswith("socket://127.0.0.1:")


def test_cli_rejects_bad_options_and_a_port_in_use(capsys):
    assert main(["virtual-robot", "--drop", "2"]) == 2
    assert "drop" in capsys.readouterr().err
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert main(["virtual-robot", "--socket", str(port), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert f"127.0.0.1:{port}" in err and "Traceback" not in err


def test_cli_serves_for_a_duration(capsys):
    assert main(["virtual-robot", "--socket", "0", "--duration", "0.2"]) == 0
    assert capsys.readouterr().out.startswith("socket://127.0.0.1:")


def test_cli_prints_the_pty_path(capsys):
    assert main(["virtual-robot", "--pty", "--duration", "0.2", "--drop", "0.1", "--disconnect-at", "3"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("/dev/") and "executed 0 commands" in err


def test_the_robot_drives_the_simulator_it_is_handed():
    sim = Simulator(load_map("default"), seed=5)
    robot = VirtualRobot(sim)
    assert robot.sim is sim and robot.world is sim.world
    (r,) = ask(robot, 1, "DRIVE", "5")
    assert sim.step_index == 0 and not np.array_equal(sim.true_pose(), sim.world.start)  # the caller's simulator moved
    ask(robot, 2, "SCAN")
    assert sim.step_index == 1
    # the same seed gives the same replies, whichever object holds it
    twin = VirtualRobot(Simulator(load_map("default"), seed=5))
    assert ask(twin, 1, "DRIVE", "5") == [r]
    with pytest.raises(ValueError, match="VirtualRobot needs the robot it drives"):
        VirtualRobot("default")
    with pytest.raises(ValueError, match="drop \\(a probability\\) must be a finite number in \\[0, 1\\], got 1.5"):
        LinkFaults(drop=1.5)
