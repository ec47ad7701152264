"""SerialRobot over the virtual robot: the route, log replay, a lossy link, clear errors."""

import json
import os

import numpy as np
import pytest

from msslam_teach.cli import main
from msslam_teach.experiments.baselines import DeadReckoning
from msslam_teach.experiments.runner import run
from msslam_teach.io.log import LogReplay, read_log
from msslam_teach.io.serial_robot import NoReplyError, PortBusyError, PortNotFoundError, SerialRobot, read_link_stats
from msslam_teach.io.virtual_robot import LinkFaults, VirtualRobot, VirtualRobotServer
from msslam_teach.sim.robot import Simulator
from msslam_teach.world.builtin import load_map
from msslam_teach.world.route import plan_route

# every test here must stop the threads it starts (fixture in conftest.py)
pytestmark = pytest.mark.usefixtures("no_leftover_threads")


@pytest.fixture(scope="module")
def world():
    return load_map("default")


def test_default_route_over_the_pty_and_its_log_replays_to_the_same_estimates(world, tmp_path):
    log = tmp_path / "lab.jsonl"
    controls = plan_route(world.route, world.start, 5.0).controls()
    with VirtualRobotServer(VirtualRobot(Simulator(world, seed=4)), "pty") as server:
        assert server.url.startswith("/dev/")
        with SerialRobot(server.url, timeout=0.5, retries=3, log=log, log_header={"map": world.to_dict(), "sensors": ["ir"]}) as robot:
            assert robot.name == "virtual"
            live = run(DeadReckoning(world.start), robot, controls=controls)
    assert len(live.estimates) == len(controls) == 64
    replay = run(DeadReckoning(world.start), LogReplay(log))
    assert np.array_equal(replay.estimates, live.estimates)
    # and the link carried the simulator's numbers (to its 6 decimals)
    direct = run(DeadReckoning(world.start), Simulator(world, seed=4))
    assert np.abs(direct.estimates - live.estimates).max() < 1e-3
    header, steps, _ = read_log(log)
    assert header["robot"] == "virtual" and len(steps) == 64
    assert steps[10][1].get("ir").data.ranges.shape == (180,)
    stats = read_link_stats(log)
    assert stats["commands"] == {"PING": 1, "TURN": 64, "DRIVE": 64, "SCAN": 64} and set(stats["tries"]) == {1}
    assert main(["replay", str(log), "--json"]) == 0


def test_lossy_link_executes_every_command_exactly_once_and_logs_everything(world, tmp_path):
    log = tmp_path / "lossy.jsonl"
    faults = LinkFaults(drop=0.05, corrupt=0.05, seed=7)
    vr = VirtualRobot(Simulator(world, seed=1), faults=faults)
    controls = plan_route(world.route, world.start, 5.0).controls()[:33]
    with VirtualRobotServer(vr, "pty") as server:
        with SerialRobot(server.url, timeout=0.15, retries=10, log=log, log_header={"map": world.to_dict()}) as robot:
            result = run(DeadReckoning(world.start), robot, controls=controls)
            stats = dict(robot.stats)
    # 1 PING + 33 x (TURN, DRIVE, SCAN) = 100 commands
    assert stats["commands"] == 100
    assert len(vr.executions) == 100 and set(vr.executions.values()) == {1}
    assert [name for _, name in vr.executed] == ["PING"] + ["TURN", "DRIVE", "SCAN"] * 33
    assert stats["retries"] > 0 and vr.stats["dropped_in"] + vr.stats["dropped_out"] > 0 and vr.stats["repeats"] > 0
    _, steps, _ = read_log(log)
    assert len(steps) == 33
    link = read_link_stats(log)
    assert link["commands"] == {"PING": 1, "TURN": 33, "DRIVE": 33, "SCAN": 33} and max(link["tries"]) > 1
    # and the lossy run moved the robot exactly as a clean run with the same seed does
    clean = run(DeadReckoning(world.start), Simulator(world, seed=1), controls=controls)
    assert np.abs(clean.estimates - result.estimates).max() < 1e-3


def test_late_replies_are_dropped_as_stale(world):
    vr = VirtualRobot(Simulator(world, seed=0), faults=LinkFaults(delay=0.25, delay_fraction=0.3, seed=3))
    with VirtualRobotServer(vr, "socket") as server:
        with SerialRobot(server.url, timeout=0.1, retries=8, first_seq=100) as robot:
            for _ in range(10):
                robot.turn(0.1)
                robot.drive(2.0)
            stats = dict(robot.stats)
    assert stats["stale"] > 0 and stats["retries"] > 0
    assert set(vr.executions.values()) == {1} and len(vr.executions) == 21


def test_handshake_waits_for_a_board_that_resets_when_the_port_opens(world):
    vr = VirtualRobot(Simulator(world, seed=0), boot_seconds=0.5)
    with VirtualRobotServer(vr, "pty") as server:
        with SerialRobot(server.url, timeout=0.1, retries=2, handshake_timeout=3.0) as robot:
            assert robot.name == "virtual" and robot.stats["retries"] >= 2 and robot.stats["bad_lines"] >= 1
    assert vr.stats["ignored_booting"] >= 2 and vr.executions.total() == 1


def test_busy_robot_keeps_the_host_waiting(world):
    vr = VirtualRobot(Simulator(world, seed=0), time_scale=0.1)  # 30 in take 0.5 s, ten timeouts
    with VirtualRobotServer(vr, "pty") as server:
        with SerialRobot(server.url, timeout=0.05, retries=2) as robot:
            got = robot.drive(30.0)
            assert robot.stats["busy"] >= 1 and abs(got - 30.0) < 8
            assert robot.status()["motors"] == 0
    assert vr.executions[(vr.executed[1][0], "DRIVE")] == 1


def test_disconnect_gives_a_clear_error_and_keeps_the_log(world, tmp_path):
    log = tmp_path / "cut.jsonl"
    vr = VirtualRobot(Simulator(world, seed=0), faults=LinkFaults(disconnect_at=5))
    controls = plan_route(world.route, world.start, 5.0).controls()
    with VirtualRobotServer(vr, "pty") as server:
        robot = SerialRobot(server.url, timeout=0.05, retries=2, log=log, log_header={"map": world.to_dict()})
        with pytest.raises(NoReplyError, match="did not answer TURN"):
            run(DeadReckoning(world.start), robot, controls=controls)
        robot.close()
    _, steps, _ = read_log(log)
    assert len(steps) == 5


def test_missing_port_is_a_clear_error():
    with pytest.raises(PortNotFoundError, match="does not exist"):
        SerialRobot("/dev/ttyNO_SUCH_PORT_7")


def test_busy_port_is_a_clear_error(world):
    with VirtualRobotServer(VirtualRobot(Simulator(world, seed=0)), "pty") as server:
        with SerialRobot(server.url, timeout=0.2) as robot:
            with pytest.raises(PortBusyError, match="busy"):
                SerialRobot(server.url, timeout=0.2)
            assert robot.ping() < 1.0


def test_robot_that_never_answers():
    master, slave = os.openpty()
    try:
        path = os.ttyname(slave)
        with pytest.raises(NoReplyError, match="no robot answered PING"):
            SerialRobot(path, timeout=0.05, retries=2, handshake_timeout=0.2)
    finally:
        os.close(master)
        os.close(slave)
    # loop:// hears only its own frames, which are not replies
    with pytest.raises(NoReplyError):
        SerialRobot("loop://", timeout=0.05, retries=2, handshake_timeout=0.1)


def test_host_checks_requests_before_sending(world):
    with VirtualRobotServer(VirtualRobot(Simulator(world, seed=0)), "socket") as server:
        with SerialRobot(server.url, timeout=0.2) as robot:
            with pytest.raises(ValueError, match="200"):
                robot.drive(250)
            with pytest.raises(ValueError, match="6.2832"):
                robot.turn(7)
            assert robot.configure("deadman", 500) == 500 and robot.status()["deadman_ms"] == 500
            with pytest.raises(ValueError, match="ERR 4 range"):
                robot.configure("deadman", 5)
    with pytest.raises(ValueError, match="retries"):
        SerialRobot("loop://", retries=0)


def test_cli_exits_2_with_one_line_for_a_missing_port_or_a_silent_robot(capsys):
    assert main(["robot", "/dev/ttyNO_SUCH_PORT_7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err and "Traceback" not in err
    assert main(["robot", "loop://", "--timeout", "0.05", "--retries", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no robot answered PING" in err


def test_cli_drives_a_route_on_the_virtual_robot(world, tmp_path, capsys):
    log = tmp_path / "cli.jsonl"
    with VirtualRobotServer(VirtualRobot(Simulator(world, seed=0)), "socket") as server:
        assert main(["robot", server.url, "--route", "--steps", "6", "--log", str(log), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["robot"] == "virtual" and out["steps"] == 6 and out["link"]["commands"] == 1 + 1 + 1 + 18
    assert len(read_log(log)[1]) == 6


def test_link_figure_and_widget():
    import matplotlib.pyplot as plt

    from msslam_teach.viz.lab_panels import link_panel, plot_link_session

    fig, axes, s = plot_link_session(drop=0.1, corrupt=0.1, steps=4, seed=2)
    assert len(s["tries"]) == 12 and s["executions"] == 1 and s["tries"].max() > 1
    # one bar a command, as tall as its tries, hatched by command
    shown = [p for p in axes[0].patches if p.get_visible()]
    assert [p.get_height() for p in shown] == list(s["tries"])
    assert [p.get_hatch() for p in shown[:3]] == ["//", "..", None]
    assert s["truth"].shape == (4, 3) and np.abs(s["estimates"] - s["truth"]).max() < 5
    plt.close(fig)
    panel = link_panel(steps=2)
    drop, corrupt = panel.children[0].children
    assert panel.controls == {"drop": drop, "corrupt": corrupt}
    assert not drop.continuous_update and not corrupt.continuous_update
    drop.value = 0.2
    assert panel.redraws == 2 and panel.session["executions"] <= 1
    plt.close("all")


def test_a_link_too_bad_for_a_scan_stops_the_session_with_a_clear_mark():
    import matplotlib.pyplot as plt

    from msslam_teach.viz.lab_panels import plot_link_session

    # 30 % of frames lost and 30 % damaged, 3 tries a command: the first TURN
    # never gets its reply (the fault stream is seeded, so this repeats)
    fig, axes, s = plot_link_session(drop=0.3, corrupt=0.3, steps=3, seed=0, timeout=0.02, retries=3)
    assert s["failed"] == "TURN" and s["retries"] == 3
    assert s["estimates"].shape == (0, 3) and len(s["tries"]) == len(s["commands"]) == 0
    assert "TURN got no reply in 3 tries" in axes[0].get_title()
    shown = [p for p in axes[0].patches if p.get_visible()]
    assert [p.get_height() for p in shown] == [3]  # the failed command's bar: all the tries allowed
    plt.close(fig)
