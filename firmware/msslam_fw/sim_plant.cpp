#include "sim_plant.h"

#include <math.h>

#ifdef __AVR__
#include <avr/pgmspace.h>  // the wall table stays in flash on the ATmega328P
#define WALL(k, j) ((float)(int8_t)pgm_read_byte(&WALLS[k][j]))
#else
#define PROGMEM
#define WALL(k, j) ((float)WALLS[k][j])
#endif

namespace msslam {

namespace {
// The thesis' default room (§3.3.3), the same walls as the library's
// built-in "default" map: x1, y1, x2, y2 in inches.
const int8_t WALLS[][4] PROGMEM = {
    {0, 0, 100, 0},   {100, 0, 100, 100}, {100, 100, 0, 100}, {0, 100, 0, 0},   // the room
    {0, 72, 25, 72},  {25, 72, 25, 82},                                         // L-shaped wall
    {58, 28, 72, 28}, {72, 28, 72, 42},   {72, 42, 58, 42},   {58, 42, 58, 28},  // box
    {20, 40, 30, 30}, {30, 30, 40, 40},                                         // V-shaped wall
};
const uint8_t N_WALLS = sizeof(WALLS) / sizeof(WALLS[0]);
const float BEACON_X = 80.0f, BEACON_Y = 80.0f;
const float LIGHT_RANGE = 100.0f;  // thesis §3.3.2
// joists Js = 16 in apart (gap), Jw = 2 in wide, offset Jd = 9 in: period Js + Jw
const float JOIST_PERIOD = 18.0f, JOIST_WIDTH = 2.0f, JOIST_OFFSET = 9.0f;
const float HALF_TRACK = 3.0f;     // inches from the centre to a wheel (6 x 6 in robot)
const float START_X = 10.0f, START_Y = 10.0f, START_TH = 1.5707963f;
}  // namespace

SimPlant::SimPlant(const RobotParams& params, uint32_t seed, Writer writer)
    : p_(params),
      writer_(writer),
      rng_(seed ? seed : 0x9E3779B9u),
      x_(START_X),
      y_(START_Y),
      th_(START_TH),
      left_(0),
      right_(0),
      slip_(0.0f),
      enc_scale_(0.0f),
      enc_acc_(0.0f),
      ticks_(0),
      omega_(0.0f),
      ir_angle_(0.0f),
      light_angle_(0.0f),
      last_ms_(0),
      started_(false) {}

uint32_t SimPlant::next() {
    rng_ ^= rng_ << 13;
    rng_ ^= rng_ >> 17;
    rng_ ^= rng_ << 5;
    return rng_;
}

float SimPlant::noise(float a) {
    float u1 = (float)(next() >> 8) / 16777216.0f;
    float u2 = (float)(next() >> 8) / 16777216.0f;
    return a * (u1 + u2 - 1.0f);
}

void SimPlant::set_motors(int8_t left, int8_t right) {
    if (left != left_ || right != right_) {
        // every new motion slips and miscounts a little differently
        slip_ = noise(0.03f);
        enc_scale_ = noise(0.04f);
    }
    left_ = left;
    right_ = right;
}

void SimPlant::update(uint32_t now_ms) {
    if (!started_) {
        started_ = true;
        last_ms_ = now_ms;
        return;
    }
    uint32_t ms = now_ms - last_ms_;
    last_ms_ = now_ms;
    if (ms == 0) return;
    if (ms > 1000) ms = 1000;
    float dt = (float)ms * 0.001f;
    float wheel = 0.0f;  // inches each wheel turned
    omega_ = 0.0f;
    if (left_ != 0 && left_ == right_) {
        float v = (float)left_ * p_.drive_in_per_s * (1.0f + slip_);
        x_ += v * dt * cosf(th_);
        y_ += v * dt * sinf(th_);
        wheel = fabsf(v) * dt;
    } else if (left_ != 0 && left_ == -right_) {
        omega_ = (float)right_ * p_.turn_rad_per_s * (1.0f + slip_);
        th_ = wrap_angle(th_ + omega_ * dt);
        wheel = fabsf(omega_) * HALF_TRACK * dt;
    }
    if (x_ < 0.5f) x_ = 0.5f;
    if (x_ > 99.5f) x_ = 99.5f;
    if (y_ < 0.5f) y_ = 0.5f;
    if (y_ > 99.5f) y_ = 99.5f;
    enc_acc_ += wheel * (1.0f + enc_scale_) / p_.inches_per_tick;
    uint32_t whole = (uint32_t)enc_acc_;
    ticks_ += whole;
    enc_acc_ -= (float)whole;
}

int16_t SimPlant::gyro_raw() {
    float counts = omega_ / p_.gyro_rad_per_s_per_count + noise(2.0f);
    return (int16_t)(GYRO_ZERO + GYRO_BIAS + (int16_t)lroundf(counts));
}

float SimPlant::ray_to_wall(float px, float py, float angle) {
    float dx = cosf(angle), dy = sinf(angle);
    float best = -1.0f;
    for (uint8_t k = 0; k < N_WALLS; ++k) {
        float ax = WALL(k, 0), ay = WALL(k, 1);
        float ex = WALL(k, 2) - ax, ey = WALL(k, 3) - ay;
        float denom = dx * ey - dy * ex;
        if (fabsf(denom) < 1e-9f) continue;
        float qx = ax - px, qy = ay - py;
        float t = (qx * ey - qy * ex) / denom;
        float s = (qx * dy - qy * dx) / denom;
        if (t > 0.0f && s >= 0.0f && s <= 1.0f && (best < 0.0f || t < best)) best = t;
    }
    return best;
}

uint16_t SimPlant::ir_adc() {
    float d = ray_to_wall(x_, y_, th_ + ir_angle_);
    if (d < 0.0f || d > 150.0f) return (uint16_t)(0.15f * 1023.0f / p_.ir.vref);  // sees nothing
    d += noise(1.5f);  // thesis §3.3.2: about 1 in of range noise
    return ir_adc_for(d, p_.ir);
}

uint32_t SimPlant::light_hz() {
    float dx = BEACON_X - x_, dy = BEACON_Y - y_;
    float dist = sqrtf(dx * dx + dy * dy);
    float toward = atan2f(dy, dx);
    float e = 0.05f;  // ambient light
    float wall = ray_to_wall(x_, y_, toward);
    if (dist <= LIGHT_RANGE && (wall < 0.0f || wall > dist)) {
        float rel = wrap_angle(toward - th_ - light_angle_);
        float c = cosf(rel);
        if (c > 0.0f) {
            float c2 = c * c, c4 = c2 * c2;
            e += 24.0f * c4 * c4 / (1.0f + (dist / 30.0f) * (dist / 30.0f));
        }
    }
    float hz = p_.light.dark_hz + e * p_.light.hz_per_unit + noise(3.0f);
    return hz > 0.0f ? (uint32_t)hz : 0u;
}

bool SimPlant::over_joist(float px, float py) {
    (void)px;  // the default joists run along x (angle 0)
    float across = fmodf(py + JOIST_OFFSET, JOIST_PERIOD);
    if (across < 0.0f) across += JOIST_PERIOD;
    return across < JOIST_WIDTH;
}

uint16_t SimPlant::joist_charge_us() {
    float us = (over_joist(x_, y_) ? 75.0f : 35.0f) + noise(8.0f);
    return (uint16_t)(us + 0.5f);
}

void SimPlant::magnetometer(int16_t& mx, int16_t& my) {
    mx = (int16_t)lroundf(MAG_FIELD * cosf(th_) + MAG_OFFSET_X + noise(3.0f));
    my = (int16_t)lroundf(-MAG_FIELD * sinf(th_) + MAG_OFFSET_Y + noise(3.0f));
}

}  // namespace msslam
