#include "robot.h"

#include <math.h>
#include <string.h>

namespace msslam {

namespace {
enum ScanPhase : uint8_t { PH_IR, PH_LIGHT_START, PH_LIGHT, PH_DONE };
// true once the wrapping clock `now` has reached `when`
bool reached(uint32_t now, uint32_t when) { return (int32_t)(now - when) >= 0; }
const uint16_t STILL_SAMPLE_MS = 10;  // gyro bias: one stationary reading every 10 ms
const uint16_t JOIST_SAMPLE_MS = 20;  // joist detector: one charge-time reading every 20 ms
const uint16_t SETTLE_MS = 200;       // after a motion the robot still rolls and rocks: no bias samples
}  // namespace

void PackedRanges::set(uint16_t i, int16_t tenths) {
    uint16_t v = tenths < 0 ? OUT_OF_RANGE : tenths > 1022 ? 1022 : (uint16_t)tenths;
    uint16_t bit = (uint16_t)(i * 10u);
    uint8_t* p = b_ + (bit >> 3);
    uint8_t shift = bit & 7;
    uint32_t w = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16);
    w = (w & ~((uint32_t)0x3FF << shift)) | ((uint32_t)v << shift);
    p[0] = (uint8_t)w;
    p[1] = (uint8_t)(w >> 8);
    p[2] = (uint8_t)(w >> 16);
}

int16_t PackedRanges::get(uint16_t i) const {
    uint16_t bit = (uint16_t)(i * 10u);
    const uint8_t* p = b_ + (bit >> 3);
    uint32_t w = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16);
    uint16_t v = (uint16_t)((w >> (bit & 7)) & 0x3FF);
    return v == OUT_OF_RANGE ? (int16_t)-1 : (int16_t)v;
}

Robot::Robot(Hal& hal, const RobotParams& params, const char* name)
    : hal_(hal),
      p_(params),
      name_(name),
      cache_valid_(false),
      cache_scan_(false),
      cache_seq_(0),
      cache_crc_(0),
      last_seq_(0),
      state_(IDLE),
      run_seq_(0),
      run_crc_(0),
      target_(0.0f),
      t_start_(0),
      t_limit_(0),
      motor_l_(0),
      motor_r_(0),
      deadman_(DEADMAN_DEFAULT),
      odo_(params.inches_per_tick),
      gyro_(params.gyro_rad_per_s_per_count),
      next_joist_ms_(0),
      next_still_ms_(0),
      ir_beams_(IR_BEAMS_DEFAULT),
      scan_phase_(PH_DONE),
      scan_i_(0),
      scan_next_ms_(0) {
    memset(&rec_, 0, sizeof(rec_));
    memset(&cache_, 0, sizeof(cache_));
    out_[0] = 0;
}

void Robot::receive(uint8_t byte, uint32_t now) {
    if (line_.push(byte)) {
        handle_line(now);
        line_.clear();
    }
}

void Robot::send_line(const char* line, uint8_t n) {
    if (n) hal_.write(line, n);
}

void Robot::send_error(uint16_t seq, uint8_t code) { send_line(out_, write_error(out_, seq, code)); }

void Robot::set_motors(int8_t l, int8_t r) {
    motor_l_ = l;
    motor_r_ = r;
    hal_.set_motors(l, r);
}

void Robot::remember(uint16_t seq, uint8_t crc, bool is_scan, const ReplyValues* v) {
    cache_valid_ = true;
    cache_scan_ = is_scan;
    cache_seq_ = seq;
    cache_crc_ = crc;
    if (v) cache_ = *v;
    last_seq_ = seq;
}

void Robot::send_reply(uint16_t seq, const ReplyValues& v) {
    ReplyWriter w(out_);
    w.begin(seq);
    w.text("OK");
    w.text(command_name(v.cmd));
    switch (v.cmd) {
        case CMD_PING:
            w.u32(PROTOCOL_VERSION);
            w.text(name_);
            break;
        case CMD_DRIVE:
            w.number(v.f, 3);
            w.u32(v.u);
            break;
        case CMD_TURN:
            w.number(v.f, 4);
            w.u32(v.u);
            break;
        case CMD_STATUS:
            w.u32(v.a);
            w.u32(v.b);
            w.u32(v.u);
            w.u32(v.c);
            break;
        case CMD_CONFIG:
            w.text(v.a == CFG_DEADMAN ? "deadman" : "ir_beams");
            w.u32(v.b);
            break;
        default:  // STOP
            break;
    }
    send_line(out_, w.finish());
}

void Robot::handle_line(uint32_t now) {
    Frame f;
    uint16_t err_seq = 0;
    uint8_t r = check_line(line_.data(), line_.length(), line_.overflowed(), f, &err_seq);
    if (r == LINE_EMPTY) return;
    if (r != LINE_OK) {
        send_error(err_seq, r);
        return;
    }
    deadman_.feed(now);  // any frame passing the checks 1-6 is a sign of life
    Command c;
    if (state_ != IDLE) {
        if (f.seq == run_seq_ && f.crc == run_crc_) {
            send_error(f.seq, ERR_BUSY);  // a retry of the running command: still working
            return;
        }
        uint8_t e = parse_command(f, c);
        if (e != ERR_NONE) {
            send_error(f.seq, e);
        } else if (c.id == CMD_STOP) {
            // stop at once, answer, then let the motion send its own reply
            set_motors(0, 0);
            ReplyValues v = {CMD_STOP, 0, 0, 0, 0, 0.0f};
            send_reply(f.seq, v);
            remember(f.seq, f.crc, false, &v);
            if (state_ == DRIVING || state_ == TURNING) end_motion(now);
        } else {
            send_error(f.seq, ERR_BUSY);
        }
        return;
    }
    if (cache_valid_ && f.seq == cache_seq_ && f.crc == cache_crc_) {
        // a repeat: the same reply again, not executed again
        if (cache_scan_) send_scan(cache_seq_);
        else send_reply(cache_seq_, cache_);
        return;
    }
    uint8_t e = parse_command(f, c);
    if (e != ERR_NONE) {
        send_error(f.seq, e);  // error replies are not remembered
        return;
    }
    execute(f, c, now);
}

void Robot::execute(const Frame& f, const Command& c, uint32_t now) {
    ReplyValues v = {c.id, 0, 0, 0, 0, 0.0f};
    switch (c.id) {
        case CMD_PING:
            break;
        case CMD_STOP:
            set_motors(0, 0);
            break;
        case CMD_STATUS:
            v.a = motors_on() ? 1 : 0;
            v.b = deadman_.interval();
            v.u = now;
            v.c = last_seq_;
            break;
        case CMD_CONFIG:
            v.a = c.config_key;
            if (c.config_key == CFG_DEADMAN) deadman_.set_interval(c.config_value);
            else ir_beams_ = c.config_value;
            v.b = c.config_value;
            break;
        default:  // DRIVE, TURN, SCAN run over many loops and reply when done
            run_seq_ = f.seq;
            run_crc_ = f.crc;
            start_motion(c, now);
            return;
    }
    send_reply(f.seq, v);
    remember(f.seq, f.crc, false, &v);
}

void Robot::start_motion(const Command& c, uint32_t now) {
    t_start_ = now;
    target_ = c.value;
    if (c.id == CMD_SCAN) {
        state_ = SCANNING;
        rec_.sensors = c.sensors;
        rec_.n_beams = ir_beams_;
        rec_.light_seen = false;
        if (c.sensors & SENSE_JOIST) {
            rec_.joist_t = now;
            rec_.joist = joist_.update(hal_.joist_charge_us(), p_.joist) ? 1 : 0;
        }
        if (c.sensors & SENSE_COMPASS) {
            int16_t mx, my;
            hal_.magnetometer(mx, my);
            rec_.compass_t = now;
            rec_.compass = compass_heading(mx, my, p_.compass);
        }
        scan_i_ = 0;
        if (c.sensors & SENSE_IR) {
            scan_phase_ = PH_IR;
            hal_.ir_servo(ir_beam_angle(0, rec_.n_beams));
            scan_next_ms_ = now + p_.servo_return_ms;
        } else {
            scan_phase_ = PH_LIGHT_START;
        }
        return;
    }
    float mag = fabsf(c.value);
    int8_t dir = c.value < 0.0f ? -1 : 1;
    if (c.id == CMD_DRIVE) {
        state_ = DRIVING;
        odo_.begin(hal_.encoder_ticks(), dir);
        t_limit_ = (uint32_t)(2000.0f * mag / p_.drive_in_per_s) + 1000u;
        if (mag > 0.0f) set_motors(dir, dir);
    } else {
        state_ = TURNING;
        gyro_.begin(now);
        t_limit_ = (uint32_t)(2000.0f * mag / p_.turn_rad_per_s) + 1000u;
        // counter-clockwise: left side back, right side forward
        if (mag > 0.0f) set_motors((int8_t)-dir, dir);
    }
    if (mag == 0.0f) end_motion(now);
}

void Robot::end_motion(uint32_t now) {
    set_motors(0, 0);
    next_still_ms_ = now + SETTLE_MS;
    ReplyValues v = {CMD_TURN, 0, 0, 0, now - t_start_, gyro_.angle()};
    if (state_ == DRIVING) {
        v.cmd = CMD_DRIVE;
        v.f = odo_.distance(hal_.encoder_ticks());
    }
    state_ = IDLE;
    send_reply(run_seq_, v);
    remember(run_seq_, run_crc_, false, &v);
}

void Robot::scan_step(uint32_t now) {
    if (scan_phase_ == PH_IR) {
        if (!reached(now, scan_next_ms_)) return;
        int16_t r = ir_tenths(hal_.ir_adc(), p_.ir);
        rec_.ranges.set(scan_i_, r);
        if (scan_i_ == 0) rec_.ir_t0 = now;
        if (scan_i_ % IR_PER_LINE == 0) rec_.ir_dt[scan_i_ / IR_PER_LINE] = (uint16_t)(now - rec_.ir_t0);
        ++scan_i_;
        if (scan_i_ < rec_.n_beams) {
            hal_.ir_servo(ir_beam_angle(scan_i_, rec_.n_beams));
            scan_next_ms_ = now + p_.servo_step_ms;
        } else {
            scan_phase_ = PH_LIGHT_START;
        }
        return;
    }
    if (scan_phase_ == PH_LIGHT_START) {
        if (!(rec_.sensors & SENSE_LIGHT)) {
            scan_phase_ = PH_DONE;
        } else {
            sweep_.begin(p_.light_steps);
            scan_i_ = 0;
            rec_.light_t = now;
            hal_.light_servo(LightSweep::step_angle(0, p_.light_steps));
            scan_next_ms_ = now + p_.servo_return_ms;
            scan_phase_ = PH_LIGHT;
            return;
        }
    }
    if (scan_phase_ == PH_LIGHT) {
        if (!reached(now, scan_next_ms_)) return;
        sweep_.add(light_intensity(hal_.light_hz(), p_.light));
        ++scan_i_;
        if (scan_i_ < p_.light_steps) {
            hal_.light_servo(LightSweep::step_angle((uint8_t)scan_i_, p_.light_steps));
            scan_next_ms_ = now + p_.light_step_ms;
            return;
        }
        rec_.light_seen = sweep_.bearing(p_.light.seen_level, rec_.light_bearing);
        scan_phase_ = PH_DONE;
    }
    // PH_DONE
    state_ = IDLE;
    send_scan(run_seq_);
    remember(run_seq_, run_crc_, true, 0);  // the ScanRecord is the cache
}

void Robot::send_scan(uint16_t seq) {
    uint8_t lines = 0;
    ReplyWriter w(out_);
    if (rec_.sensors & SENSE_IR) {
        for (uint16_t first = 0; first < rec_.n_beams; first += IR_PER_LINE) {
            w.begin(seq);
            w.text("DATA");
            w.text("ir");
            w.u32(rec_.ir_t0 + rec_.ir_dt[first / IR_PER_LINE]);
            w.u32(first);
            w.u32(rec_.n_beams);
            for (uint16_t i = first; i < first + IR_PER_LINE && i < rec_.n_beams; ++i) w.i32(rec_.ranges.get(i));
            send_line(out_, w.finish());
            ++lines;
        }
    }
    if (rec_.sensors & SENSE_JOIST) {
        w.begin(seq);
        w.text("DATA");
        w.text("joist");
        w.u32(rec_.joist_t);
        w.u32(rec_.joist);
        send_line(out_, w.finish());
        ++lines;
    }
    if ((rec_.sensors & SENSE_LIGHT) && rec_.light_seen) {
        w.begin(seq);
        w.text("DATA");
        w.text("light");
        w.u32(rec_.light_t);
        w.number(rec_.light_bearing, 4);
        send_line(out_, w.finish());
        ++lines;
    }
    if (rec_.sensors & SENSE_COMPASS) {
        w.begin(seq);
        w.text("DATA");
        w.text("compass");
        w.u32(rec_.compass_t);
        w.number(rec_.compass, 4);
        send_line(out_, w.finish());
        ++lines;
    }
    w.begin(seq);
    w.text("OK");
    w.text("SCAN");
    w.u32(lines);
    send_line(out_, w.finish());
}

void Robot::tick(uint32_t now) {
    // dead-man: motors on and no valid frame for `deadman` ms
    if (motors_on() && deadman_.expired(now)) {
        if (state_ == DRIVING || state_ == TURNING) end_motion(now);
        else set_motors(0, 0);
    }
    if (state_ == DRIVING) {
        float d = odo_.distance(hal_.encoder_ticks());
        if (fabsf(d) >= fabsf(target_) || (now - t_start_) >= t_limit_) end_motion(now);
    } else if (state_ == TURNING) {
        gyro_.update(hal_.gyro_raw(), now);
        if (fabsf(gyro_.angle()) >= fabsf(target_) || (now - t_start_) >= t_limit_) end_motion(now);
    } else if (state_ == SCANNING) {
        scan_step(now);
    }
    if (!motors_on() && state_ != TURNING && reached(now, next_still_ms_)) {
        gyro_.add_stationary(hal_.gyro_raw());
        next_still_ms_ = now + STILL_SAMPLE_MS;
    }
    if (reached(now, next_joist_ms_)) {
        joist_.update(hal_.joist_charge_us(), p_.joist);
        next_joist_ms_ = now + JOIST_SAMPLE_MS;
    }
}

}  // namespace msslam
