#include "motion.h"

namespace msslam {

Gyro::Gyro(float rad_per_s_per_count)
    : scale_(rad_per_s_per_count), bias_(0.0f), sum_(0), count_(0), have_bias_(false), angle_(0.0f), last_ms_(0) {}

void Gyro::add_stationary(int16_t raw) {
    sum_ += raw;
    ++count_;
    if (!have_bias_) bias_ = (float)sum_ / (float)count_;  // a first estimate while the window fills
    if (count_ == 64) {
        bias_ = (float)sum_ / 64.0f;
        have_bias_ = true;
        sum_ = 0;
        count_ = 0;
    }
}

void Gyro::begin(uint32_t now_ms) {
    // the bias window just pauses while the robot moves
    angle_ = 0.0f;
    last_ms_ = now_ms;
}

void Gyro::update(int16_t raw, uint32_t now_ms) {
    uint32_t dt = now_ms - last_ms_;
    if (dt == 0) return;
    angle_ += rate(raw) * (float)dt * 0.001f;
    last_ms_ = now_ms;
}

}  // namespace msslam
