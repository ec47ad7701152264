// The robot core end to end on the simulated plant: commands, replies that
// say what really happened, idempotent retries, busy, STOP, the dead-man
// timer and SCAN.
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "check.h"
#include "harness.h"

using namespace msslam;
using bench::Bench;
using bench::fields;
using bench::frame;

// Every line the robot writes is a valid frame of at most 96 bytes.
static void check_all_valid(const std::vector<std::string>& lines) {
    for (const auto& l : lines) {
        CHECK_MSG(l.size() <= MAX_LINE, l);
        CHECK_MSG(!fields(l).empty(), l);
    }
}

TEST(ping_status_config) {
    Bench b;
    auto l = b.exchange(frame(1, "PING"));
    CHECK_EQ(l.size(), (size_t)1);
    CHECK_STR(l[0], frame(1, "OK PING 1 msslam-fw"));
    l = b.exchange(frame(2, "CONFIG deadman 750"));
    CHECK_STR(l[0], frame(2, "OK CONFIG deadman 750"));
    CHECK_EQ((int)b.robot.deadman_ms(), 750);
    l = b.exchange(frame(3, "CONFIG ir_beams 0090"));
    CHECK_STR(l[0], frame(3, "OK CONFIG ir_beams 90"));
    b.run_ms(10);
    l = b.exchange(frame(4, "STATUS"));
    auto f = fields(l[0]);
    CHECK_EQ(f.size(), (size_t)6);
    CHECK_STR(f[1], "STATUS");
    CHECK_STR(f[2], "0");    // motors
    CHECK_STR(f[3], "750");  // deadman
    CHECK_EQ(std::atoi(f[4].c_str()), (int)b.now);
    CHECK_STR(f[5], "3");    // the command before this one
}

TEST(drive_reports_the_encoder_distance_and_moves_the_plant) {
    Bench b;
    float x0 = b.plant.x(), y0 = b.plant.y();
    auto l = b.exchange(frame(10, "DRIVE 5"));
    check_all_valid(l);
    CHECK_EQ(l.size(), (size_t)1);
    auto f = fields(l[0]);
    CHECK_STR(f[1], "DRIVE");
    double actual = std::atof(f[2].c_str());
    int t_ms = std::atoi(f[3].c_str());
    CHECK_NEAR(actual, 5.0, 0.06);              // stops within a tick of the target
    CHECK_NEAR(t_ms, 5.0 / 12.0 * 1000, 60);    // about 12 in/s
    double moved = std::hypot(b.plant.x() - x0, b.plant.y() - y0);
    CHECK_NEAR(moved, 5.0, 0.4);                // the true motion differs by the encoder's error
    CHECK(!b.robot.motors_on());
    // backwards
    l = b.exchange(frame(11, "DRIVE -2.5"));
    CHECK_NEAR(std::atof(fields(l[0])[2].c_str()), -2.5, 0.06);
    CHECK_NEAR(std::hypot(b.plant.x() - x0, b.plant.y() - y0), 2.5, 0.4);
    // zero: done at once
    l = b.exchange(frame(12, "DRIVE 0"));
    CHECK_STR(l[0], frame(12, "OK DRIVE 0 0"));
}

TEST(turn_reports_the_gyro_angle_with_its_bias_removed) {
    Bench b(7, 2000);
    CHECK_NEAR(b.robot.gyro_bias(), SimPlant::GYRO_ZERO + SimPlant::GYRO_BIAS, 0.5);
    float th0 = b.plant.theta();
    auto l = b.exchange(frame(20, "TURN 1.5708"));
    auto f = fields(l[0]);
    CHECK_STR(f[1], "TURN");
    double actual = std::atof(f[2].c_str());
    CHECK_NEAR(actual, 1.5708, 0.01);
    CHECK_NEAR(wrap_angle(b.plant.theta() - th0), 1.5708, 0.03);  // the true turn
    l = b.exchange(frame(21, "TURN -3.1416"));
    CHECK_NEAR(std::atof(fields(l[0])[2].c_str()), -3.1416, 0.01);
    CHECK_NEAR(wrap_angle(b.plant.theta() - th0 + 1.5708f), 0.0, 0.05);
}

TEST(back_to_back_turns_right_after_power_up) {
    // found in simavr: a gyro reading taken in the very tick a turn ended
    // (the robot still rotating) poisoned the young bias estimate, and the
    // next turn saw no rotation at all. Now the bias waits for the robot to settle.
    Bench b(5, 40);
    float th0 = b.plant.theta();
    double sum = 0;
    for (int i = 0; i < 4; ++i) {
        auto f = fields(b.exchange(frame(25 + i, "TURN 0.5")).at(0));
        double a = std::atof(f[2].c_str());
        CHECK_NEAR(a, 0.5, 0.02);
        CHECK(std::atoi(f[3].c_str()) < 400);  // not the stall timeout
        sum += a;
    }
    CHECK_NEAR(wrap_angle(b.plant.theta() - th0 - (float)sum), 0.0, 0.03);
    b.run_ms(1500);
    CHECK_NEAR(b.robot.gyro_bias(), SimPlant::GYRO_ZERO + SimPlant::GYRO_BIAS, 0.5);
}

TEST(a_repeated_frame_is_answered_from_the_cache_and_not_executed_again) {
    Bench b;
    std::string drive = frame(30, "DRIVE 4");
    auto first = b.exchange(drive);
    float x = b.plant.x(), y = b.plant.y();
    b.run_ms(50);
    auto again = b.exchange(drive);
    CHECK_EQ(again.size(), (size_t)1);
    CHECK_STR(again[0], first[0]);
    CHECK_EQ(b.plant.x(), x);  // did not move
    CHECK_EQ(b.plant.y(), y);
    // the same seq with another command (a new host session): executed
    auto other = b.exchange(frame(30, "DRIVE 2"));
    CHECK_NEAR(std::atof(fields(other[0])[2].c_str()), 2.0, 0.06);
    CHECK(std::hypot(b.plant.x() - x, b.plant.y() - y) > 1.5);
    // error replies are not remembered: a bad frame then the good one with its seq
    b.exchange(frame(31, "DRIVE 900"));
    auto ok = b.exchange(frame(31, "PING"));
    CHECK_STR(ok[0], frame(31, "OK PING 1 msslam-fw"));
}

TEST(busy_while_moving_and_stop_ends_the_motion) {
    Bench b;
    std::string drive = frame(40, "DRIVE 50");
    b.send(drive);
    b.run_ms(500);
    CHECK(b.robot.motors_on());
    CHECK(b.robot.state() == Robot::DRIVING);
    b.send(drive);  // the host's retry
    b.send(frame(41, "PING"));
    b.send(frame(42, "STATUS"));
    auto l = b.take_lines();
    CHECK_EQ(l.size(), (size_t)3);
    if (l.size() == 3) {
        CHECK_STR(l[0], frame(40, "ERR 6 busy"));
        CHECK_STR(l[1], frame(41, "ERR 6 busy"));
        CHECK_STR(l[2], frame(42, "ERR 6 busy"));
    }
    b.run_ms(500);
    b.send(frame(43, "STOP"));
    l = b.take_lines();
    CHECK(!b.robot.motors_on());
    CHECK_EQ(l.size(), (size_t)2);
    if (l.size() == 2) {
        CHECK_STR(l[0], frame(43, "OK STOP"));
        auto f = fields(l[1]);
        CHECK_STR(f[1], "DRIVE");
        CHECK_NEAR(std::atof(f[2].c_str()), 12.0, 1.0);  // 1 s at 12 in/s, not 50
        CHECK_NEAR(std::atoi(f[3].c_str()), 1000, 5);
    }
    // the cut-short DRIVE is the last executed: its retry gets the short reply again
    auto again = b.exchange(drive);
    CHECK_STR(again[0], l.size() == 2 ? l[1] : "");
}

TEST(deadman_stops_the_motors_when_the_host_goes_silent) {
    Bench b;
    b.exchange(frame(50, "CONFIG deadman 300"));
    b.send(frame(51, "DRIVE 100"));
    uint32_t t0 = b.now;
    b.run_ms(299);
    CHECK(b.robot.motors_on());
    b.run_ms(2);
    CHECK(!b.robot.motors_on());
    auto l = b.take_lines();
    CHECK_EQ(l.size(), (size_t)1);
    auto f = fields(l[0]);
    CHECK_STR(f[1], "DRIVE");
    CHECK_NEAR(std::atof(f[2].c_str()), 12.0 * 0.3, 0.5);
    CHECK_NEAR(std::atoi(f[3].c_str()), 300, 2);
    CHECK(b.now - t0 <= 301);
    auto s = fields(b.exchange(frame(52, "STATUS"))[0]);
    CHECK_STR(s[2], "0");
    CHECK_STR(s[5], "51");
}

TEST(frames_keep_a_long_motion_alive) {
    // any valid frame feeds the dead-man timer: retries every 200 ms keep a
    // 3 s drive going with a 300 ms interval
    Bench b;
    b.exchange(frame(60, "CONFIG deadman 300"));
    std::string drive = frame(61, "DRIVE 36");
    b.send(drive);
    for (int i = 0; i < 40 && b.robot.state() != Robot::IDLE; ++i) {
        b.run_ms(200);
        b.send(drive);
    }
    auto l = b.take_lines();
    std::string last = l.empty() ? "" : l.back();
    auto f = fields(last);
    CHECK_STR(f.size() > 1 ? f[1] : "", "DRIVE");
    CHECK_NEAR(std::atof(f.size() > 2 ? f[2].c_str() : "0"), 36.0, 0.06);
}

TEST(deadman_also_stops_a_turn) {
    Bench b;
    b.exchange(frame(70, "CONFIG deadman 250"));
    b.send(frame(71, "TURN 6"));
    b.run_ms(400);
    CHECK(!b.robot.motors_on());
    auto f = fields(b.take_lines().at(0));
    CHECK_STR(f[1], "TURN");
    CHECK_NEAR(std::atof(f[2].c_str()), 2.0 * 0.25, 0.05);
}

TEST(scan_reports_every_sensor_against_the_true_pose) {
    Bench b(3, 1000);
    // drive to (10, 50) facing +y, where the beacon at (80, 80) is in view
    b.exchange(frame(80, "DRIVE 40"));
    auto l = b.exchange(frame(81, "SCAN"), 10000);
    check_all_valid(l);
    CHECK_EQ(l.size(), (size_t)(15 + 3 + 1));  // 15 IR lines, joist, light, compass, OK
    auto last = fields(l.back());
    CHECK_STR(last[0] + " " + last[1] + " " + last[2], "OK SCAN 18");
    std::vector<int> ranges(180, -2);
    for (const auto& line : l) {
        auto f = fields(line);
        if (f[0] != "DATA" || f[1] != "ir") continue;
        int first = std::atoi(f[3].c_str());
        CHECK_STR(f[4], "180");
        for (size_t k = 5; k < f.size(); ++k) ranges[first + (int)(k - 5)] = std::atoi(f[k].c_str());
    }
    int checked = 0;
    for (int i = 0; i < 180; ++i) {
        CHECK(ranges[i] != -2);
        float a = b.plant.theta() + ir_beam_angle((uint16_t)i, 180);
        float truth = SimPlant::ray_to_wall(b.plant.x(), b.plant.y(), a);
        if (truth > 0 && truth < 95) {
            CHECK_NEAR(ranges[i] / 10.0, truth, 1.6 + 0.03 * truth);  // +-1.5 in noise + ADC quantization
            ++checked;
        } else if (truth > 105) {
            CHECK_EQ(ranges[i], -1);
        }
    }
    CHECK(checked > 100);
    for (const auto& line : l) {
        auto f = fields(line);
        if (f[0] != "DATA") continue;
        if (f[1] == "joist") CHECK_STR(f[3], SimPlant::over_joist(b.plant.x(), b.plant.y()) ? "1" : "0");
        if (f[1] == "compass") CHECK_NEAR(wrap_angle((float)std::atof(f[3].c_str()) - b.plant.theta()), 0.0, 0.05);
        if (f[1] == "light") {
            float truth = wrap_angle(std::atan2(80.0f - b.plant.y(), 80.0f - b.plant.x()) - b.plant.theta());
            CHECK_NEAR(wrap_angle((float)std::atof(f[3].c_str()) - truth), 0.0, 0.1);  // thesis sigma 0.1 rad
        }
    }
    // the repeat: the very same lines, without scanning again
    uint32_t before = b.now;
    auto again = b.exchange(frame(81, "SCAN"));
    CHECK(b.now == before);
    CHECK_EQ(again.size(), l.size());
    for (size_t i = 0; i < again.size() && i < l.size(); ++i) CHECK_STR(again[i], l[i]);
}

TEST(scan_of_one_sensor_and_other_beam_counts) {
    Bench b;
    auto l = b.exchange(frame(90, "SCAN joist"));
    CHECK_EQ(l.size(), (size_t)2);
    CHECK_STR(fields(l[0])[3], "1");  // the start (10, 10) is over a joist
    CHECK_STR(l[1], frame(90, "OK SCAN 1"));
    b.exchange(frame(91, "DRIVE 5"));
    l = b.exchange(frame(92, "SCAN joist"));
    CHECK_STR(fields(l[0])[3], "0");  // (10, 15) is not
    // at the start the V-shaped wall hides the beacon: no light line
    Bench c;
    l = c.exchange(frame(93, "SCAN light"));
    CHECK_EQ(l.size(), (size_t)1);
    CHECK_STR(l[0], frame(93, "OK SCAN 0"));
    c.exchange(frame(94, "CONFIG ir_beams 360"));
    l = c.exchange(frame(95, "SCAN ir"));
    check_all_valid(l);
    CHECK_EQ(l.size(), (size_t)31);
    CHECK_STR(l.back(), frame(95, "OK SCAN 30"));
    CHECK_STR(fields(l[29])[3], "348");
    CHECK_EQ(fields(l[29]).size(), (size_t)(5 + 12));
    c.exchange(frame(96, "CONFIG ir_beams 1"));
    l = c.exchange(frame(97, "SCAN ir"));
    CHECK_EQ(l.size(), (size_t)2);
    auto f = fields(l[0]);
    CHECK_EQ(f.size(), (size_t)6);
    CHECK_NEAR(std::atoi(f[5].c_str()) / 10.0, 62.0, 2.5);  // straight ahead: the L wall
}

TEST(packed_ranges_keep_every_value) {
    PackedRanges p;
    for (uint16_t i = 0; i < MAX_IR_BEAMS; ++i) p.set(i, (int16_t)((i * 37) % 1023) - 1);
    for (uint16_t i = 0; i < MAX_IR_BEAMS; ++i) {
        int expect = (int)((i * 37) % 1023) - 1;
        CHECK_EQ((int)p.get(i), expect);
    }
    p.set(5, 5000);  // past 102.2 in: the most the 10 bits hold
    CHECK_EQ((int)p.get(5), 1022);
    CHECK_EQ((int)p.get(4), (int)((4 * 37) % 1023) - 1);
    CHECK_EQ((int)p.get(6), (int)((6 * 37) % 1023) - 1);
}
