// A simulated robot body ("plant") inside the firmware, for simavr (which
// emulates the ATmega328P but no motors or sensors) and for the host tests.
//
// What is simulated, and only this: the physics. The motors move a true
// pose in the thesis' default room (§3.3: 100 x 100 in with its inner walls,
// joists 16 in apart and 2 in wide, beacon at (80, 80)); from that pose the
// plant produces the *raw* signals a real robot's sensors give — encoder
// ticks with slip, gyro ADC counts with a bias and noise, an IR ADC count
// through the inverse of the sensor's power law, a TSL235 frequency, a
// capacitive charge time, magnetometer counts with a hard-iron offset. The
// firmware's own odometry, gyro integration, bias removal and sensor
// conversions then run on those raw signals exactly as on the board. Robot
// collisions are not modelled (the thesis avoids them by the route, §3.3.2).
#ifndef MSSLAM_SIM_PLANT_H
#define MSSLAM_SIM_PLANT_H

#include <stdint.h>

#include "hal.h"

namespace msslam {

class SimPlant : public Hal {
public:
    typedef void (*Writer)(const char* data, uint8_t n);
    // `seed` drives every noise draw (xorshift32): same seed, same run.
    // `writer` sends bytes to the host (the UART, or a test's capture).
    SimPlant(const RobotParams& params, uint32_t seed, Writer writer);

    void write(const char* data, uint8_t n) override { writer_(data, n); }
    void set_motors(int8_t left, int8_t right) override;
    uint32_t encoder_ticks() override { return ticks_; }
    int16_t gyro_raw() override;
    void ir_servo(float angle) override { ir_angle_ = angle; }
    uint16_t ir_adc() override;
    void light_servo(float angle) override { light_angle_ = angle; }
    uint32_t light_hz() override;
    uint16_t joist_charge_us() override;
    void magnetometer(int16_t& x, int16_t& y) override;
    void update(uint32_t now_ms) override;

    // the true state, for the host tests
    float x() const { return x_; }
    float y() const { return y_; }
    float theta() const { return th_; }
    int8_t left() const { return left_; }
    int8_t right() const { return right_; }
    // True distance from (x, y) along `angle` to the nearest wall, or -1.
    static float ray_to_wall(float x, float y, float angle);
    static bool over_joist(float x, float y);

    // Plant constants (the "true" robot, unknown to the core)
    static const int16_t GYRO_ZERO = 512;        // ADC counts at rest, before bias
    static const int16_t GYRO_BIAS = 7;          // the bias the core must remove
    static const int16_t MAG_FIELD = 300;        // counts
    static const int16_t MAG_OFFSET_X = 40, MAG_OFFSET_Y = -25;  // hard iron

private:
    float noise(float amplitude);  // zero-mean, triangular on [-a, a]
    uint32_t next();

    const RobotParams& p_;
    Writer writer_;
    uint32_t rng_;
    float x_, y_, th_;
    int8_t left_, right_;
    float slip_;          // this motion's speed error, fraction
    float enc_scale_;     // this motion's encoder error, fraction
    float enc_acc_;       // encoder ticks not yet counted
    uint32_t ticks_;
    float omega_;         // true turn rate now, rad/s
    float ir_angle_, light_angle_;
    uint32_t last_ms_;
    bool started_;
};

}  // namespace msslam

#endif
