// Sensor conversions on the robot (thesis §3.2, §3.3.2, App. A): raw
// readings from the ADC, a frequency counter or a charge timer turned into
// the units of the link protocol. Pure C++; the constants are per-robot
// calibration values, collected in one struct so a lab can refit them.
#ifndef MSSLAM_SENSORS_H
#define MSSLAM_SENSORS_H

#include <stdint.h>

namespace msslam {

const float PI_F = 3.14159265f;

// Wrap an angle to (-pi, pi].
float wrap_angle(float a);

// Beam i of n points (i - (n-1)/2) * fov/n from the heading (PROTOCOL.md 3.1).
float ir_beam_angle(uint16_t i, uint16_t n, float fov = PI_F);

// Infrared distance sensor of the Sharp long-range kind: its output voltage
// falls with distance as a power law, d = a * V^-b (inches, volts). Readings
// below `min_volts` (farther than the sensor can see) or farther than
// `max_range` (thesis §3.3.2: 100 in) are "nothing within range".
struct IrCalibration {
    float a = 24.0f;          // inches at 1 V
    float b = 1.2f;           // power-law exponent
    float vref = 5.0f;        // ADC reference, volts (10-bit ADC)
    float min_volts = 0.25f;  // below this the sensor sees nothing
    float max_range = 100.0f; // inches
};
// Distance in inches for a 10-bit ADC count, or a negative value out of range.
float ir_inches(uint16_t adc, const IrCalibration& cal);
// The protocol's range: integer tenths of an inch 0..9999, or -1 out of range.
int16_t ir_tenths(uint16_t adc, const IrCalibration& cal);
// The ADC count the sensor gives at `inches` (the inverse, for the simulated plant).
uint16_t ir_adc_for(float inches, const IrCalibration& cal);

// TSL235 light-to-frequency converter (thesis App. A): its output frequency
// grows linearly with irradiance, f = f_dark + k * E.
struct LightCalibration {
    float dark_hz = 5.0f;        // output in the dark
    float hz_per_unit = 1000.0f; // Hz per unit of irradiance (uW/cm^2)
    float seen_level = 0.5f;     // a peak below this: the beacon is not seen
};
// Irradiance (uW/cm^2, never negative) for a measured frequency.
float light_intensity(uint32_t hz, const LightCalibration& cal);

// Bearing of the light beacon from one sweep of the light sensor's servo
// over a full turn in `n` equal steps: the brightest step, refined by a
// parabola through it and its two neighbours (the sweep is circular).
class LightSweep {
public:
    void begin(uint8_t n_steps);
    void add(float intensity);  // the next step's reading, in order
    // True and the bearing (rad, (-pi, pi], from the heading) if the peak
    // reached `seen_level`; false when the beacon was not seen.
    bool bearing(float seen_level, float& out) const;
    static float step_angle(uint8_t i, uint8_t n) { return wrap_angle(2.0f * PI_F * (float)i / (float)n); }

private:
    uint8_t n_, count_, best_;
    float first_, last_, best_v_, before_, after_;
};

// Capacitive floor-joist sensor (thesis Ch. 4): the charge time of a plate
// grows over the denser wood of a joist. A threshold with hysteresis turns
// it into over a joist / not, so noise near the edge does not flicker.
struct JoistCalibration {
    uint16_t on_us = 60;   // at or above: over a joist
    uint16_t off_us = 45;  // at or below: not over a joist
};
class JoistDetector {
public:
    JoistDetector() : state_(false) {}
    bool update(uint16_t charge_us, const JoistCalibration& cal);
    bool over_joist() const { return state_; }

private:
    bool state_;
};

// Two-axis magnetometer: heading from the field in the robot's frame, after
// the hard-iron offset is taken away (the offset is fitted on the host,
// issue item 6, and written here). Counter-clockwise from +x.
struct CompassCalibration {
    float offset_x = 0.0f, offset_y = 0.0f;  // raw counts
};
float compass_heading(int16_t mx, int16_t my, const CompassCalibration& cal);

}  // namespace msslam

#endif
