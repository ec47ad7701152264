// The robot core: reads frames, dispatches commands, runs motions and scans
// as a state machine (nothing blocks the loop), keeps the reply cache that
// makes retries idempotent and the dead-man timer (PROTOCOL.md sections 3, 5, 6).
// Pure C++: the board, simavr and the host tests all run this same code.
#ifndef MSSLAM_ROBOT_H
#define MSSLAM_ROBOT_H

#include <stdint.h>

#include "hal.h"
#include "motion.h"
#include "protocol.h"
#include "sensors.h"

namespace msslam {

// IR ranges kept in 10 bits each (0..1022 tenths of an inch, 1023 = out of
// range, -1 on the link): 360 beams in 450 bytes instead of 720.
class PackedRanges {
public:
    static const uint16_t OUT_OF_RANGE = 1023;
    void set(uint16_t i, int16_t tenths);
    int16_t get(uint16_t i) const;

private:
    uint8_t b_[(MAX_IR_BEAMS * 10 + 7) / 8 + 1];
};

// The readings of the last SCAN, kept so a repeated SCAN frame is answered
// with the very same lines (the text is rebuilt from these numbers: 15 IR
// lines would not fit the ATmega328P's 2 KB of RAM as text).
struct ScanRecord {
    uint8_t sensors;  // SensorBit mask asked for
    uint16_t n_beams;
    PackedRanges ranges;
    uint32_t ir_t0;   // time of the first beam; each line's first beam at ir_t0 + ir_dt[line]
    uint16_t ir_dt[(MAX_IR_BEAMS + IR_PER_LINE - 1) / IR_PER_LINE];
    uint32_t joist_t, light_t, compass_t;
    uint8_t joist;
    bool light_seen;
    float light_bearing, compass;
};

// The values of a one-line OK reply, from which its text is rebuilt: the
// reply cache keeps these 14 bytes instead of up to 96 bytes of text.
struct ReplyValues {
    uint8_t cmd;      // CommandId
    uint8_t a;        // STATUS motors; CONFIG key
    uint16_t b;       // STATUS deadman; CONFIG value
    uint16_t c;       // STATUS last_seq
    uint32_t u;       // STATUS uptime; DRIVE/TURN duration, ms
    float f;          // DRIVE inches; TURN radians
};

class Robot {
public:
    Robot(Hal& hal, const RobotParams& params, const char* name);
    // One byte from the serial link, received at `now` ms.
    void receive(uint8_t byte, uint32_t now);
    // Run the motion, the scan, the dead-man timer and the joist detector; call every loop.
    void tick(uint32_t now);

    enum State : uint8_t { IDLE, DRIVING, TURNING, SCANNING };
    State state() const { return (State)state_; }
    bool motors_on() const { return motor_l_ != 0 || motor_r_ != 0; }
    uint16_t deadman_ms() const { return deadman_.interval(); }
    uint16_t ir_beams() const { return ir_beams_; }
    float gyro_bias() const { return gyro_.bias(); }

private:
    void handle_line(uint32_t now);
    void execute(const Frame& f, const Command& c, uint32_t now);
    void start_motion(const Command& c, uint32_t now);
    void end_motion(uint32_t now);
    void scan_step(uint32_t now);
    void send_scan(uint16_t seq);
    void send_line(const char* line, uint8_t n);
    void send_error(uint16_t seq, uint8_t code);
    void set_motors(int8_t l, int8_t r);
    // Build and send the one-line OK reply for `v`.
    void send_reply(uint16_t seq, const ReplyValues& v);
    void remember(uint16_t seq, uint8_t crc, bool is_scan, const ReplyValues* v);

    Hal& hal_;
    const RobotParams& p_;
    const char* name_;
    LineBuffer line_;
    char out_[ReplyWriter::CAPACITY];

    // the last executed command and its reply (PROTOCOL.md section 5)
    bool cache_valid_;
    bool cache_scan_;
    uint16_t cache_seq_;
    uint8_t cache_crc_;
    ReplyValues cache_;
    uint16_t last_seq_;

    // the running command
    uint8_t state_;
    uint16_t run_seq_;
    uint8_t run_crc_;
    float target_;
    uint32_t t_start_, t_limit_;
    int8_t motor_l_, motor_r_;

    Deadman deadman_;
    Odometry odo_;
    Gyro gyro_;
    JoistDetector joist_;
    uint32_t next_joist_ms_, next_still_ms_;
    uint16_t ir_beams_;

    // the scan in progress
    uint8_t scan_phase_;
    uint16_t scan_i_;
    uint32_t scan_next_ms_;
    LightSweep sweep_;
    ScanRecord rec_;
};

}  // namespace msslam

#endif
