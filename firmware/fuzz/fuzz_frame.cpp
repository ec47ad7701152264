// libFuzzer target: arbitrary bytes into the frame parser and into the whole
// robot core (on the simulated plant, with time passing between lines).
// Besides ASan/UBSan findings, it aborts when an invariant breaks:
//  - the parser returns only OK, empty, or the error codes 1..5;
//  - an accepted command's argument is within its range;
//  - every line the robot writes is a whole, valid frame of <= 96 bytes;
//  - every non-empty input line gets at least one reply line;
//  - once the robot is idle again, its motors are off.
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include <string>

#include "protocol.h"
#include "robot.h"
#include "sim_plant.h"

using namespace msslam;

static std::string out;
static void capture(const char* data, uint8_t n) { out.append(data, n); }

// Check and count the robot's output lines, then forget them.
static size_t drain_output() {
    size_t start = 0, nl, lines = 0;
    while ((nl = out.find('\n', start)) != std::string::npos) {
        size_t len = nl + 1 - start;
        if (len > MAX_LINE) abort();
        Frame f;
        uint16_t seq;
        if (check_line(out.data() + start, (uint8_t)(len - 1), false, f, &seq) != LINE_OK) abort();
        ++lines;
        start = nl + 1;
    }
    if (start != out.size()) abort();  // the robot writes whole lines only
    out.clear();
    return lines;
}

static void check_parser(const uint8_t* data, size_t size) {
    LineBuffer lb;
    for (size_t i = 0; i < size; ++i) {
        if (!lb.push(data[i])) continue;
        if (lb.length() > MAX_LINE) abort();
        Frame f;
        uint16_t seq = 0;
        uint8_t r = check_line(lb.data(), lb.length(), lb.overflowed(), f, &seq);
        if (r == LINE_OK) {
            if (f.n_fields == 0) abort();
            Command c;
            uint8_t e = parse_command(f, c);
            if (e != ERR_NONE && e != ERR_UNKNOWN && e != ERR_RANGE) abort();
            if (e == ERR_NONE && (c.id == CMD_DRIVE || c.id == CMD_TURN)) {
                float limit = c.id == CMD_DRIVE ? MAX_DRIVE_IN : MAX_TURN_RAD;
                if (!(fabsf(c.value) <= limit)) abort();
            }
            if (e == ERR_NONE && c.id == CMD_CONFIG) {
                if (c.config_key == CFG_DEADMAN && (c.config_value < DEADMAN_MIN || c.config_value > DEADMAN_MAX)) abort();
                if (c.config_key == CFG_IR_BEAMS && (c.config_value < IR_BEAMS_MIN || c.config_value > IR_BEAMS_MAX)) abort();
            }
        } else if (r != LINE_EMPTY && (r < ERR_CRC || r > ERR_LONG)) {
            abort();
        }
        lb.clear();
    }
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    check_parser(data, size);

    RobotParams params;
    // servos that settle at once: a SCAN takes ~220 ticks instead of ~2300,
    // so the fuzzer spends its time on input, not on waiting (logic unchanged)
    params.servo_step_ms = 1;
    params.servo_return_ms = 1;
    params.light_step_ms = 1;
    SimPlant plant(params, 1, capture);
    Robot robot(plant, params, "fuzz");
    out.clear();
    uint32_t now = 0;
    size_t answered_lines = 0, replies = 0;
    LineBuffer shadow;  // counts the non-empty lines the robot sees
    for (size_t i = 0; i < size; ++i) {
        robot.receive(data[i], now);
        if (shadow.push(data[i])) {
            if (shadow.length() > 0 || shadow.overflowed()) ++answered_lines;
            shadow.clear();
            for (int k = 0; k < 3; ++k) {  // a little time between lines: motions are often still running
                ++now;
                plant.update(now);
                robot.tick(now);
            }
        }
    }
    replies += drain_output();
    // let a running motion or scan finish, 5 ms a loop; the dead-man and
    // stall timeouts bound it (at most 60 s of dead-man, 35 s of stall)
    for (uint32_t k = 0; k < 40000 && robot.state() != Robot::IDLE; ++k) {
        now += 5;
        plant.update(now);
        robot.tick(now);
    }
    if (robot.state() != Robot::IDLE) abort();
    if (robot.motors_on()) abort();
    replies += drain_output();
    if (replies < answered_lines) abort();
    return 0;
}
