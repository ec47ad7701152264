// Test bench: the robot core on the simulated plant with a millisecond
// clock the test drives, and the serial output captured as lines.
#ifndef MSSLAM_HARNESS_H
#define MSSLAM_HARNESS_H

#include <cstdio>
#include <string>
#include <vector>

#include "protocol.h"
#include "robot.h"
#include "sim_plant.h"

namespace bench {

// "<seq> <body>*HH\n" with the right CRC.
inline std::string frame(unsigned seq, const std::string& body) {
    std::string text = std::to_string(seq) + " " + body;
    char hh[4];
    std::snprintf(hh, sizeof hh, "%02X", msslam::crc8((const uint8_t*)text.data(), text.size()));
    return text + "*" + hh + "\n";
}

struct Bench {
    msslam::RobotParams params;
    std::string out;
    msslam::SimPlant plant;
    msslam::Robot robot;
    uint32_t now;

    static std::string*& sink() {
        static std::string* s = nullptr;
        return s;
    }
    static void capture(const char* data, uint8_t n) { sink()->append(data, n); }

    explicit Bench(uint32_t seed = 1, uint32_t settle_ms = 1000)
        : plant(params, seed, &Bench::capture), robot(plant, params, "msslam-fw"), now(0) {
        sink() = &out;
        params.compass.offset_x = msslam::SimPlant::MAG_OFFSET_X;
        params.compass.offset_y = msslam::SimPlant::MAG_OFFSET_Y;
        run_ms(settle_ms);  // standing still: the gyro bias gets estimated
    }

    void step() {
        ++now;
        plant.update(now);
        robot.tick(now);
    }
    void run_ms(uint32_t ms) {
        for (uint32_t i = 0; i < ms; ++i) step();
    }
    void send(const std::string& bytes) {
        for (unsigned char c : bytes) robot.receive(c, now);
    }
    // Complete lines written so far (each with its '\n'), removed from the capture.
    std::vector<std::string> take_lines() {
        std::vector<std::string> lines;
        size_t start = 0, nl;
        while ((nl = out.find('\n', start)) != std::string::npos) {
            lines.push_back(out.substr(start, nl + 1 - start));
            start = nl + 1;
        }
        out.erase(0, start);
        return lines;
    }
    // Send `bytes`, then run until the robot is idle again (at most max_ms).
    std::vector<std::string> exchange(const std::string& bytes, uint32_t max_ms = 30000) {
        send(bytes);
        for (uint32_t i = 0; i < max_ms && robot.state() != msslam::Robot::IDLE; ++i) step();
        return take_lines();
    }
};

// The fields of a reply line after its seq, or empty if the line is not a
// valid frame (checked with the firmware's own parser).
inline std::vector<std::string> fields(const std::string& line, unsigned* seq = nullptr) {
    std::vector<std::string> f;
    if (line.empty() || line.back() != '\n' || line.size() > msslam::MAX_LINE) return f;
    msslam::Frame fr;
    uint16_t es;
    if (msslam::check_line(line.data(), (uint8_t)(line.size() - 1), false, fr, &es) != msslam::LINE_OK) return f;
    if (seq) *seq = fr.seq;
    std::string body = line.substr(0, line.find('*'));
    size_t sp = body.find(' ');
    body = body.substr(sp + 1);
    size_t start = 0;
    while (true) {
        size_t e = body.find(' ', start);
        f.push_back(body.substr(start, e == std::string::npos ? std::string::npos : e - start));
        if (e == std::string::npos) break;
        start = e + 1;
    }
    return f;
}

}  // namespace bench

#endif
