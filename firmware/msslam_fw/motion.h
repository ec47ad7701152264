// Dead reckoning on the robot: the dead-man timer, odometry from wheel
// encoder ticks and heading change from a rate gyro with its bias removed
// (thesis §2.2.1 "Gyroscope", "Encoder", eq. 2.3). Pure C++.
#ifndef MSSLAM_MOTION_H
#define MSSLAM_MOTION_H

#include <stdint.h>

namespace msslam {

// Stops the motors when `interval` ms pass without a valid frame
// (PROTOCOL.md section 6). Times are a wrapping 32-bit millisecond clock.
class Deadman {
public:
    explicit Deadman(uint16_t interval_ms) : interval_(interval_ms), last_(0) {}
    void feed(uint32_t now) { last_ = now; }
    void set_interval(uint16_t ms) { interval_ = ms; }
    uint16_t interval() const { return interval_; }
    // True once `interval` ms have passed since the last feed.
    bool expired(uint32_t now) const { return (uint32_t)(now - last_) >= interval_; }

private:
    uint16_t interval_;
    uint32_t last_;
};

// Distance from a single-channel wheel encoder: it counts ticks but not
// their direction, so the sign comes from the direction the motors were
// driven. `inches_per_tick` = pi * wheel diameter / ticks per revolution.
class Odometry {
public:
    explicit Odometry(float inches_per_tick) : per_tick_(inches_per_tick), start_(0), dir_(1) {}
    // Start measuring a motion at encoder count `ticks`, driving forward (+1) or back (-1).
    void begin(uint32_t ticks, int8_t direction) {
        start_ = ticks;
        dir_ = direction < 0 ? -1 : 1;
    }
    // Signed inches since begin() (the counter may wrap).
    float distance(uint32_t ticks) const { return (float)dir_ * per_tick_ * (float)(uint32_t)(ticks - start_); }
    float inches_per_tick() const { return per_tick_; }

private:
    float per_tick_;
    uint32_t start_;
    int8_t dir_;
};

// Heading change from a rate gyro: the zero-rate reading (bias) is the mean
// of readings taken while the robot stands still (thesis §2.2.1: "measure the
// baseline of the gyroscope while not moving"), then theta_t = theta_{t-1} +
// (raw - bias) * scale * dt (eq. 2.3, rectangle rule).
class Gyro {
public:
    // `rad_per_s_per_count`: sensitivity; positive counts = counter-clockwise.
    explicit Gyro(float rad_per_s_per_count);
    // A reading taken while standing still (not moving, and not just
    // stopped: the caller waits for the robot to settle); every 64 of them
    // give a new bias, and until the first 64 their running mean is used.
    void add_stationary(int16_t raw);
    float bias() const { return bias_; }
    bool calibrated() const { return have_bias_; }
    // Start integrating at time `now_ms`.
    void begin(uint32_t now_ms);
    // Add the rate `raw` held since the previous call.
    void update(int16_t raw, uint32_t now_ms);
    float angle() const { return angle_; }
    float rate(int16_t raw) const { return ((float)raw - bias_) * scale_; }

private:
    float scale_;
    float bias_;
    int32_t sum_;
    uint8_t count_;
    bool have_bias_;
    float angle_;
    uint32_t last_ms_;
};

}  // namespace msslam

#endif
