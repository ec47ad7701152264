// The hardware-abstraction layer: everything the robot core asks of the
// board. Three implementations exist:
//  - the board itself (msslam_fw.ino, Arduino API: pins, ADC, interrupts, Servo);
//  - SimPlant (sim_plant.h), motors and sensors simulated in firmware, for
//    simavr, where no motors or sensors exist, and for the host tests;
//  - the host tests' capture of the serial output (test/harness.h).
// Pure C++, no Arduino.h.
#ifndef MSSLAM_HAL_H
#define MSSLAM_HAL_H

#include <stdint.h>

#include "sensors.h"

namespace msslam {

// Per-robot constants: geometry, sensor calibration and timing.
struct RobotParams {
    float inches_per_tick = 0.05f;          // encoder: pi * 2.55 in wheel / 160 ticks per turn
    float gyro_rad_per_s_per_count = 0.0085f;  // about 0.49 deg/s per ADC count
    float drive_in_per_s = 12.0f;           // nominal speeds, for the stall timeout only
    float turn_rad_per_s = 2.0f;
    uint16_t servo_step_ms = 4;             // settle time of the IR servo per 1-degree step
    uint16_t servo_return_ms = 300;         // settle time after swinging back to the start
    uint8_t light_steps = 36;               // light sweep: 36 steps of 10 degrees over a full turn
    uint16_t light_step_ms = 15;
    IrCalibration ir;
    LightCalibration light;
    JoistCalibration joist;
    CompassCalibration compass;
};

class Hal {
public:
    virtual ~Hal() {}
    // Send bytes to the host (blocking until they are queued).
    virtual void write(const char* data, uint8_t n) = 0;
    // Motor directions of the left and right side: -1 back, 0 off, +1 forward.
    virtual void set_motors(int8_t left, int8_t right) = 0;
    // Encoder ticks counted since power-up (single channel: never decreases).
    virtual uint32_t encoder_ticks() = 0;
    // One rate-gyro reading, raw ADC counts (about 512 at rest).
    virtual int16_t gyro_raw() = 0;
    // Point the IR sensor `angle` rad from the heading (-pi/2..pi/2), read it.
    virtual void ir_servo(float angle) = 0;
    virtual uint16_t ir_adc() = 0;
    // Point the light sensor `angle` rad from the heading (0..2pi), read its frequency.
    virtual void light_servo(float angle) = 0;
    virtual uint32_t light_hz() = 0;
    // Charge time of the capacitive joist plate, microseconds.
    virtual uint16_t joist_charge_us() = 0;
    // Magnetometer field in the robot's frame, raw counts.
    virtual void magnetometer(int16_t& x, int16_t& y) = 0;
    // Called once per loop before the core runs (the simulated plant moves here).
    virtual void update(uint32_t now_ms) { (void)now_ms; }
};

}  // namespace msslam

#endif
