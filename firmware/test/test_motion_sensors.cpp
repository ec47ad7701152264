// Dead-man timer, odometry, gyro integration with bias removal, and the
// sensor conversions, each on its own with numbers worked out by hand.
#include <cmath>

#include "check.h"
#include "motion.h"
#include "sensors.h"
#include "sim_plant.h"

using namespace msslam;

TEST(deadman_expires_after_its_interval_also_across_clock_wrap) {
    Deadman d(500);
    d.feed(1000);
    CHECK(!d.expired(1000));
    CHECK(!d.expired(1499));
    CHECK(d.expired(1500));
    d.set_interval(100);
    CHECK(d.expired(1100));
    // the millisecond clock wraps after 49.7 days
    d.feed(0xFFFFFFF0u);
    CHECK(!d.expired(0x00000010u));  // 32 ms later
    CHECK(d.expired(0x00000060u));   // 112 ms later
}

TEST(odometry_counts_distance_with_the_driven_direction) {
    Odometry o(0.05f);
    o.begin(1000, 1);
    CHECK_NEAR(o.distance(1100), 5.0, 1e-5);
    o.begin(1000, -1);
    CHECK_NEAR(o.distance(1040), -2.0, 1e-5);
    o.begin(0xFFFFFFFFu - 9, 1);  // the tick counter wraps
    CHECK_NEAR(o.distance(10), 1.0, 1e-5);
}

TEST(gyro_bias_is_the_mean_of_stationary_readings) {
    Gyro g(0.01f);
    CHECK(!g.calibrated());
    for (int i = 0; i < 64; ++i) g.add_stationary((int16_t)(519 + (i % 2 ? 1 : -1)));  // mean 519
    CHECK(g.calibrated());
    CHECK_NEAR(g.bias(), 519.0, 1e-4);
    CHECK_NEAR(g.rate(619), 1.0, 1e-5);  // 100 counts above the bias at 0.01 rad/s per count
}

TEST(gyro_integrates_rate_over_time_eq_2_3) {
    Gyro g(0.01f);
    for (int i = 0; i < 64; ++i) g.add_stationary(519);
    g.begin(1000);
    // 100 counts above the bias for 1.5 s, sampled every ms: 1 rad/s * 1.5 s
    for (uint32_t t = 1001; t <= 2500; ++t) g.update(619, t);
    CHECK_NEAR(g.angle(), 1.5, 1e-3);
    // a reading at the bias adds nothing however long
    for (uint32_t t = 2501; t <= 9000; t += 10) g.update(519, t);
    CHECK_NEAR(g.angle(), 1.5, 1e-3);
    // without the bias removed the same rest would have drifted 519 * 0.01 * 6.5 s
    Gyro raw(0.01f);
    raw.begin(0);
    raw.update(519, 6500);
    CHECK(std::fabs(raw.angle()) > 30.0f);
}

TEST(ir_voltage_to_distance_power_law) {
    IrCalibration cal;
    // d = 24 * V^-1.2: 1 V -> 24 in; the ADC count for 1 V is 1023/5 = 204.6
    CHECK_NEAR(ir_inches(205, cal), 24.0 * std::pow(205 * 5.0 / 1023.0, -1.2), 1e-3);
    CHECK_NEAR(ir_inches(205, cal), 23.95, 0.1);
    // below the sensor's floor, or beyond 100 in: nothing in range
    CHECK(ir_inches(40, cal) < 0);  // 0.196 V
    CHECK_EQ((int)ir_tenths(40, cal), -1);
    CHECK_EQ((int)ir_tenths(0, cal), -1);
    // round trip through the inverse within the ADC's quantization
    for (float d = 8.0f; d <= 99.0f; d += 3.7f) {
        float back = ir_inches(ir_adc_for(d, cal), cal);
        CHECK_NEAR(back, d, 0.025 * d);  // one count is ~2 % of range at 100 in
    }
    CHECK_EQ((int)ir_tenths(ir_adc_for(24.0f, cal), cal) / 10, 23);
}

TEST(tsl235_frequency_to_intensity) {
    LightCalibration cal;  // 5 Hz dark, 1000 Hz per uW/cm^2
    CHECK_NEAR(light_intensity(5, cal), 0.0, 1e-6);
    CHECK_NEAR(light_intensity(2005, cal), 2.0, 1e-5);
    CHECK_NEAR(light_intensity(0, cal), 0.0, 1e-6);  // never negative
}

static void sweep_with_peak_at(LightSweep& s, float peak, uint8_t n, float amplitude) {
    s.begin(n);
    for (uint8_t i = 0; i < n; ++i) {
        float a = 2.0f * PI_F * i / n;
        float c = std::cos(a - peak);
        s.add(c > 0 ? amplitude * std::pow(c, 8.0f) : 0.0f);
    }
}

TEST(light_bearing_from_a_sweep_is_interpolated_between_steps) {
    LightSweep s;
    float bearing = 0;
    for (float truth : {0.0f, 0.3f, 1.2f, 2.9f, -2.9f, -1.0f, 3.1f}) {
        sweep_with_peak_at(s, truth, 36, 2.0f);
        CHECK(s.bearing(0.5f, bearing));
        CHECK_NEAR(wrap_angle(bearing - truth), 0.0, 0.03);  // steps are 0.17 rad apart
    }
    // too dim: not seen
    sweep_with_peak_at(s, 1.0f, 36, 0.3f);
    CHECK(!s.bearing(0.5f, bearing));
}

TEST(joist_detector_has_hysteresis) {
    JoistCalibration cal;  // on at >= 60 us, off at <= 45 us
    JoistDetector j;
    CHECK(!j.update(50, cal));  // in the band: stays off
    CHECK(j.update(60, cal));
    CHECK(j.update(50, cal));   // in the band: stays on
    CHECK(j.update(46, cal));
    CHECK(!j.update(45, cal));
    CHECK(!j.update(59, cal));
    // noise of +-8 us around the off level never switches it on
    JoistDetector k;
    for (int i = 0; i < 1000; ++i) CHECK(!k.update((uint16_t)(35 + (i * 37) % 17 - 8), cal));
}

TEST(compass_heading_with_hard_iron_offset_removed) {
    CompassCalibration cal;
    cal.offset_x = 40;
    cal.offset_y = -25;
    for (float th : {0.0f, 0.5f, 1.5708f, 3.0f, -2.0f, -0.1f}) {
        int16_t mx = (int16_t)std::lround(300 * std::cos(th) + 40);
        int16_t my = (int16_t)std::lround(-300 * std::sin(th) - 25);
        CHECK_NEAR(wrap_angle(compass_heading(mx, my, cal) - th), 0.0, 0.005);
    }
    CompassCalibration none;
    // without the offset the same reading is wrong by several degrees
    int16_t mx = (int16_t)std::lround(300 * std::cos(1.0) + 40), my = (int16_t)std::lround(-300 * std::sin(1.0) - 25);
    CHECK(std::fabs(wrap_angle(compass_heading(mx, my, none) - 1.0f)) > 0.05);
}

TEST(wrap_and_beam_angles) {
    CHECK_NEAR(wrap_angle(3.0f * PI_F), PI_F, 1e-5);
    CHECK_NEAR(wrap_angle(-PI_F), PI_F, 1e-5);
    CHECK_NEAR(wrap_angle(7.0f), 7.0 - 2 * M_PI, 1e-5);
    // 180 beams: 1 degree apart from -89.5 to +89.5 degrees (PROTOCOL.md 3.1)
    CHECK_NEAR(ir_beam_angle(0, 180) * 180 / M_PI, -89.5, 1e-3);
    CHECK_NEAR(ir_beam_angle(179, 180) * 180 / M_PI, 89.5, 1e-3);
    CHECK_NEAR(ir_beam_angle(0, 1), 0.0, 1e-6);
}

TEST(plant_geometry_matches_the_default_room) {
    // from the start (10, 10) looking along +y: the L-shaped wall at y = 72 (x 0..25), 62 in away
    CHECK_NEAR(SimPlant::ray_to_wall(10, 10, (float)M_PI / 2), 62.0, 1e-3);
    CHECK_NEAR(SimPlant::ray_to_wall(10, 10, (float)M_PI), 10.0, 1e-3);
    CHECK_NEAR(SimPlant::ray_to_wall(50, 35, 0.0f), 8.0, 1e-3);  // the box's left side x = 58
    // joists: Js 16, Jw 2, Jd 9 -> over a joist where (y + 9) mod 18 < 2
    CHECK(SimPlant::over_joist(10, 10));
    CHECK(SimPlant::over_joist(50, 27.5f));
    CHECK(!SimPlant::over_joist(10, 15));
    CHECK(!SimPlant::over_joist(10, 11));
}
