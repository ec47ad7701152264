// msslam-teach robot firmware: the thin Arduino layer over the pure C++ core
// (robot.cpp, protocol.cpp, motion.cpp, sensors.cpp). This file is the only
// one that touches the Arduino API. It holds the board's hardware layer
// (pins, ADC, encoder interrupt, Timer1 servo pulses) or, built with
// -DMSSLAM_SIM_PLANT=1 for simavr, the simulated plant of sim_plant.h.
// Wiring and calibration: firmware/README.md.
#include "robot.h"
#include "sim_plant.h"

#ifndef MSSLAM_SIM_PLANT
#define MSSLAM_SIM_PLANT 0
#endif

using namespace msslam;

static RobotParams params;  // calibration: edit to match your robot (README)

#if MSSLAM_SIM_PLANT

// simavr: the UART and the clock are the emulated ATmega328P's own; motors
// and sensors are the simulated plant. The PING name says so.
static void serial_write(const char* data, uint8_t n) { Serial.write((const uint8_t*)data, n); }
static SimPlant board(params, 20150601u, serial_write);
static const char NAME[] = "msslam-fw-sim";

static void board_begin() {
    // the plant's magnetometer carries a hard-iron offset; this is its calibration
    params.compass.offset_x = SimPlant::MAG_OFFSET_X;
    params.compass.offset_y = SimPlant::MAG_OFFSET_Y;
}

#else

// Pins (Roboduino / Arduino Uno layout, see README)
const uint8_t PIN_ENCODER = 2;      // wheel encoder, INT0
const uint8_t PIN_LIGHT = 3;        // TSL235 output
const uint8_t PIN_LEFT_DIR = 4, PIN_LEFT_PWM = 5;
const uint8_t PIN_RIGHT_PWM = 6, PIN_RIGHT_DIR = 12;
const uint8_t PIN_CAP_SENSE = 7, PIN_CAP_SEND = 8;  // capacitive plate: 1 MOhm from SEND to SENSE
const uint8_t PIN_SERVO_IR = 9, PIN_SERVO_LIGHT = 10;
const uint8_t PIN_GYRO = A0, PIN_IR = A1, PIN_MAG_X = A2, PIN_MAG_Y = A3;
const uint8_t MOTOR_PWM = 200;      // of 255

static volatile uint32_t encoder_count = 0;

// Two hobby servos on the hardware PWM of Timer1 (pins 9 and 10): mode 14,
// prescaler 8, TOP 39999 gives a 20 ms frame with 0.5 us steps; no interrupt.
static void servos_begin() {
    pinMode(PIN_SERVO_IR, OUTPUT);
    pinMode(PIN_SERVO_LIGHT, OUTPUT);
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11);
    ICR1 = 39999;
    OCR1A = 2944;  // 1472 us: centre
    OCR1B = 1088;  // 544 us: start of the light sweep
}
static void servo_pulse(volatile uint16_t& ocr, float us) {
    if (us < 544.0f) us = 544.0f;
    if (us > 2400.0f) us = 2400.0f;
    ocr = (uint16_t)(us * 2.0f);
}
static void on_encoder() { ++encoder_count; }

class Board : public Hal {
public:
    void write(const char* data, uint8_t n) override { Serial.write((const uint8_t*)data, n); }
    void set_motors(int8_t left, int8_t right) override {
        digitalWrite(PIN_LEFT_DIR, left < 0 ? LOW : HIGH);
        digitalWrite(PIN_RIGHT_DIR, right < 0 ? LOW : HIGH);
        analogWrite(PIN_LEFT_PWM, left ? MOTOR_PWM : 0);
        analogWrite(PIN_RIGHT_PWM, right ? MOTOR_PWM : 0);
    }
    uint32_t encoder_ticks() override {
        noInterrupts();
        uint32_t t = encoder_count;
        interrupts();
        return t;
    }
    int16_t gyro_raw() override { return (int16_t)analogRead(PIN_GYRO); }
    void ir_servo(float angle) override {  // -pi/2..pi/2 over the servo's 544..2400 us
        servo_pulse(OCR1A, 1472.0f + angle * (928.0f / 1.5707963f));
    }
    uint16_t ir_adc() override { return (uint16_t)analogRead(PIN_IR); }
    void light_servo(float angle) override {  // 0..2pi on a 360-degree servo
        servo_pulse(OCR1B, 544.0f + angle * (1856.0f / 6.2831853f));
    }
    uint32_t light_hz() override {
        // the TSL235 gives a square wave: frequency from its high half-period
        unsigned long high_us = pulseIn(PIN_LIGHT, HIGH, 20000UL);
        return high_us ? 500000UL / high_us : 0UL;
    }
    uint16_t joist_charge_us() override {
        pinMode(PIN_CAP_SENSE, OUTPUT);  // discharge the plate
        digitalWrite(PIN_CAP_SENSE, LOW);
        delayMicroseconds(20);
        pinMode(PIN_CAP_SENSE, INPUT);
        unsigned long t0 = micros();
        digitalWrite(PIN_CAP_SEND, HIGH);
        while (!digitalRead(PIN_CAP_SENSE) && micros() - t0 < 2000UL) {
        }
        unsigned long t = micros() - t0;
        digitalWrite(PIN_CAP_SEND, LOW);
        return (uint16_t)t;
    }
    void magnetometer(int16_t& x, int16_t& y) override {
        x = (int16_t)analogRead(PIN_MAG_X) - 512;
        y = (int16_t)analogRead(PIN_MAG_Y) - 512;
    }
    void begin() {
        pinMode(PIN_LEFT_DIR, OUTPUT);
        pinMode(PIN_RIGHT_DIR, OUTPUT);
        pinMode(PIN_LEFT_PWM, OUTPUT);
        pinMode(PIN_RIGHT_PWM, OUTPUT);
        set_motors(0, 0);
        pinMode(PIN_CAP_SEND, OUTPUT);
        pinMode(PIN_LIGHT, INPUT);
        pinMode(PIN_ENCODER, INPUT_PULLUP);
        attachInterrupt(digitalPinToInterrupt(PIN_ENCODER), on_encoder, RISING);
        servos_begin();
    }
};
static Board board;
static const char NAME[] = "msslam-fw";

static void board_begin() { board.begin(); }

#endif

static Robot robot(board, params, NAME);

void setup() {
    board_begin();
    Serial.begin(115200);  // the BlueSMiRF's default rate (thesis §3.2)
}

void loop() {
    uint32_t now = millis();
    board.update(now);
    while (Serial.available() > 0) robot.receive((uint8_t)Serial.read(), now);
    robot.tick(now);
}
