#include "sensors.h"

#include <math.h>

namespace msslam {

float wrap_angle(float a) {
    const float two_pi = 2.0f * PI_F;
    if (!(a == a)) return 0.0f;
    a = fmodf(a, two_pi);  // (-2pi, 2pi)
    if (a > PI_F) a -= two_pi;
    if (a <= -PI_F) a += two_pi;
    return a;
}

float ir_beam_angle(uint16_t i, uint16_t n, float fov) {
    return ((float)i - 0.5f * (float)(n - 1)) * fov / (float)n;
}

float ir_inches(uint16_t adc, const IrCalibration& cal) {
    if (adc > 1023) adc = 1023;
    float volts = (float)adc * cal.vref / 1023.0f;
    if (volts < cal.min_volts || volts <= 0.0f) return -1.0f;
    float d = cal.a * powf(volts, -cal.b);
    if (d > cal.max_range) return -1.0f;
    return d;
}

int16_t ir_tenths(uint16_t adc, const IrCalibration& cal) {
    float d = ir_inches(adc, cal);
    if (d < 0.0f) return -1;
    float t = d * 10.0f + 0.5f;
    return t > 9999.0f ? (int16_t)9999 : (int16_t)t;
}

uint16_t ir_adc_for(float inches, const IrCalibration& cal) {
    if (inches <= 0.0f) return 1023;
    float volts = powf(inches / cal.a, -1.0f / cal.b);
    float counts = volts * 1023.0f / cal.vref + 0.5f;
    if (counts > 1023.0f) return 1023;
    if (counts < 0.0f) return 0;
    return (uint16_t)counts;
}

float light_intensity(uint32_t hz, const LightCalibration& cal) {
    float e = ((float)hz - cal.dark_hz) / cal.hz_per_unit;
    return e > 0.0f ? e : 0.0f;
}

void LightSweep::begin(uint8_t n_steps) {
    n_ = n_steps;
    count_ = 0;
    best_ = 0;
    first_ = last_ = best_v_ = before_ = after_ = 0.0f;
}

void LightSweep::add(float v) {
    if (count_ == 0) {
        first_ = v;
        best_v_ = v;
        best_ = 0;
    } else {
        if (count_ == best_ + 1) after_ = v;
        if (v > best_v_) {
            best_v_ = v;
            best_ = count_;
            before_ = last_;
        }
    }
    last_ = v;
    ++count_;
}

bool LightSweep::bearing(float seen_level, float& out) const {
    if (count_ < 3 || best_v_ < seen_level) return false;
    float a = best_ == 0 ? last_ : before_;                // circular neighbours
    float c = best_ + 1 == count_ ? first_ : after_;
    float b = best_v_;
    float denom = a - 2.0f * b + c;
    float offset = denom < 0.0f ? 0.5f * (a - c) / denom : 0.0f;
    if (offset > 0.5f) offset = 0.5f;
    if (offset < -0.5f) offset = -0.5f;
    out = wrap_angle(2.0f * PI_F * ((float)best_ + offset) / (float)count_);
    return true;
}

bool JoistDetector::update(uint16_t charge_us, const JoistCalibration& cal) {
    if (charge_us >= cal.on_us) state_ = true;
    else if (charge_us <= cal.off_us) state_ = false;
    return state_;
}

float compass_heading(int16_t mx, int16_t my, const CompassCalibration& cal) {
    // The world field (along +x) seen from a robot at heading theta is
    // (B cos theta, -B sin theta) in its own frame.
    float x = (float)mx - cal.offset_x;
    float y = (float)my - cal.offset_y;
    return wrap_angle(atan2f(-y, x));
}

}  // namespace msslam
