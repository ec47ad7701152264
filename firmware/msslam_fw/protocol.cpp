// The robot link protocol codec (firmware/PROTOCOL.md sections 1-4).
#include "protocol.h"

namespace msslam {

const char* error_word(uint8_t code) {
    switch (code) {
        case ERR_CRC: return "crc";
        case ERR_FRAME: return "frame";
        case ERR_UNKNOWN: return "unknown";
        case ERR_RANGE: return "range";
        case ERR_LONG: return "long";
        case ERR_BUSY: return "busy";
        default: return "frame";
    }
}

uint8_t crc8(const uint8_t* data, size_t n, uint8_t crc) {
    for (size_t i = 0; i < n; ++i) {
        crc ^= data[i];
        for (uint8_t bit = 0; bit < 8; ++bit)
            crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    }
    return crc;
}

// ---------------------------------------------------------------- line buffer

void LineBuffer::clear() {
    len_ = 0;
    overflow_ = false;
    buf_[0] = 0;
}

bool LineBuffer::push(uint8_t byte) {
    if (byte == '\n') {
        // One '\r' directly before the '\n' is dropped and not counted.
        if (len_ > 0 && buf_[len_ - 1] == '\r') --len_;
        // Content plus its '\n' over 96 bytes is too long.
        if (len_ + 1 > MAX_LINE) overflow_ = true;
        buf_[len_] = 0;
        return true;
    }
    // Keep MAX_LINE bytes: 95 of content plus room for a '\r' that may
    // turn out to precede the '\n'. Anything past that marks the line too
    // long and is dropped; the first bytes stay for the seq of the reply.
    if (len_ < MAX_LINE) {
        buf_[len_++] = (char)byte;
    } else {
        overflow_ = true;
    }
    return false;
}

// ---------------------------------------------------------------- frame checks

static bool is_digit(char c) { return c >= '0' && c <= '9'; }

static int8_t hex_value(char c) {
    if (c >= '0' && c <= '9') return (int8_t)(c - '0');
    if (c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
    return -1;  // lower case is not accepted
}

// Digits [s, s+n) as a seq, or -1 if not 1..5 digits <= 65535.
static int32_t seq_value(const char* s, uint8_t n) {
    if (n < 1 || n > 5) return -1;
    int32_t v = 0;
    for (uint8_t i = 0; i < n; ++i) {
        if (!is_digit(s[i])) return -1;
        v = v * 10 + (s[i] - '0');
    }
    return v <= 65535 ? v : -1;
}

uint16_t readable_seq(const char* line, uint8_t len) {
    uint8_t n = 0;
    while (n < len && n < 6 && is_digit(line[n])) ++n;
    if (n == 0 || n > 5 || n >= len || line[n] != ' ') return 0;
    int32_t v = seq_value(line, n);
    return v < 0 ? 0 : (uint16_t)v;
}

uint8_t check_line(const char* line, uint8_t len, bool overflowed, Frame& out, uint16_t* err_seq) {
    *err_seq = readable_seq(line, len);
    // 1. too long
    if (overflowed) return ERR_LONG;
    // 2. empty: ignored
    if (len == 0) return LINE_EMPTY;
    // 3. binary garbage
    for (uint8_t i = 0; i < len; ++i) {
        uint8_t c = (uint8_t)line[i];
        if (c < 0x20 || c > 0x7E) return ERR_FRAME;
    }
    // 4. must end in '*' and exactly two upper-case hex digits; the star is
    // the first one (a '*' inside a field is malformed as well).
    uint8_t star = 0;
    while (star < len && line[star] != '*') ++star;
    if (star == len || star + 3 != len) return ERR_FRAME;
    int8_t hi = hex_value(line[star + 1]), lo = hex_value(line[star + 2]);
    if (hi < 0 || lo < 0) return ERR_FRAME;
    uint8_t sent = (uint8_t)((hi << 4) | lo);
    // 5. CRC over every byte before the '*'
    if (crc8((const uint8_t*)line, star) != sent) return ERR_CRC;
    // 6. seq and command separated by single spaces, no empty field
    out.crc = sent;
    out.n_fields = 0;
    uint8_t start = 0;
    bool first = true;
    for (uint8_t i = 0; i <= star; ++i) {
        if (i < star && line[i] != ' ') continue;
        uint8_t flen = (uint8_t)(i - start);
        if (flen == 0) return ERR_FRAME;  // leading, trailing or double space
        if (first) {
            int32_t s = seq_value(line + start, flen);
            if (s < 0) {
                *err_seq = 0;
                return ERR_FRAME;
            }
            out.seq = (uint16_t)s;
            first = false;
        } else {
            if (out.n_fields < MAX_FIELDS) {
                out.field[out.n_fields] = line + start;
                out.field_len[out.n_fields] = flen;
            }
            if (out.n_fields < 255) ++out.n_fields;
        }
        start = (uint8_t)(i + 1);
    }
    if (out.n_fields == 0) return ERR_FRAME;  // a seq and no command
    return LINE_OK;
}

// ---------------------------------------------------------------- numbers

bool parse_number(const char* s, uint8_t n, float& out) {
    uint8_t i = 0;
    bool neg = false;
    if (i < n && s[i] == '-') {
        neg = true;
        ++i;
    }
    const float SAT = 1e7f;
    float v = 0.0f;
    uint8_t int_digits = 0;
    while (i < n && is_digit(s[i])) {
        if (v < SAT) v = v * 10.0f + (float)(s[i] - '0');
        ++i;
        ++int_digits;
    }
    if (int_digits == 0) return false;
    if (i < n && s[i] == '.') {
        ++i;
        uint8_t frac_digits = 0;
        float scale = 0.1f;
        while (i < n && is_digit(s[i])) {
            // digits past the eighth cannot change a float; they are checked, not added
            if (frac_digits < 8) {
                v += scale * (float)(s[i] - '0');
                scale *= 0.1f;
            }
            ++i;
            ++frac_digits;
        }
        if (frac_digits == 0) return false;
    }
    if (i != n) return false;
    if (v > SAT) v = SAT;
    out = neg ? -v : v;
    return true;
}

bool parse_integer(const char* s, uint8_t n, int32_t& out) {
    uint8_t i = 0;
    bool neg = false;
    if (i < n && s[i] == '-') {
        neg = true;
        ++i;
    }
    if (i == n) return false;
    int32_t v = 0;
    for (; i < n; ++i) {
        if (!is_digit(s[i])) return false;
        // saturate at 1e9 before v * 10 could overflow
        v = v < 100000000L ? v * 10 + (s[i] - '0') : 1000000000L;
    }
    out = neg ? -v : v;
    return true;
}

// ---------------------------------------------------------------- commands

static bool field_is(const Frame& f, uint8_t k, const char* word) {
    const char* s = f.field[k];
    uint8_t n = f.field_len[k];
    uint8_t i = 0;
    for (; i < n; ++i)
        if (word[i] == 0 || word[i] != s[i]) return false;
    return word[i] == 0;
}

static const char* const COMMAND_NAMES[] = {"PING", "DRIVE", "TURN", "SCAN", "STOP", "STATUS", "CONFIG"};

const char* command_name(uint8_t id) { return id < 7 ? COMMAND_NAMES[id] : "?"; }

uint8_t parse_command(const Frame& f, Command& out) {
    uint8_t id = 0xFF;
    for (uint8_t k = 0; k < 7; ++k)
        if (field_is(f, 0, COMMAND_NAMES[k])) id = k;
    if (id == 0xFF) return ERR_UNKNOWN;
    out.id = id;
    out.value = 0.0f;
    out.sensors = SENSE_ALL;
    out.config_key = 0;
    out.config_value = 0;
    uint8_t n_args = (uint8_t)(f.n_fields - 1);
    switch (id) {
        case CMD_PING:
        case CMD_STOP:
        case CMD_STATUS:
            return n_args == 0 ? ERR_NONE : ERR_RANGE;
        case CMD_DRIVE:
        case CMD_TURN: {
            if (n_args != 1) return ERR_RANGE;
            float v;
            if (!parse_number(f.field[1], f.field_len[1], v)) return ERR_RANGE;
            float limit = id == CMD_DRIVE ? MAX_DRIVE_IN : MAX_TURN_RAD;
            if (v > limit || v < -limit) return ERR_RANGE;
            out.value = v;
            return ERR_NONE;
        }
        case CMD_SCAN: {
            if (n_args == 0) return ERR_NONE;
            if (n_args != 1) return ERR_RANGE;
            if (field_is(f, 1, "ir")) out.sensors = SENSE_IR;
            else if (field_is(f, 1, "joist")) out.sensors = SENSE_JOIST;
            else if (field_is(f, 1, "light")) out.sensors = SENSE_LIGHT;
            else if (field_is(f, 1, "compass")) out.sensors = SENSE_COMPASS;
            else return ERR_RANGE;
            return ERR_NONE;
        }
        default: {  // CMD_CONFIG
            if (n_args != 2) return ERR_RANGE;
            int32_t lo, hi;
            if (field_is(f, 1, "deadman")) {
                out.config_key = CFG_DEADMAN;
                lo = DEADMAN_MIN;
                hi = DEADMAN_MAX;
            } else if (field_is(f, 1, "ir_beams")) {
                out.config_key = CFG_IR_BEAMS;
                lo = IR_BEAMS_MIN;
                hi = IR_BEAMS_MAX;
            } else {
                return ERR_RANGE;
            }
            int32_t v;
            if (!parse_integer(f.field[2], f.field_len[2], v)) return ERR_RANGE;
            if (v < lo || v > hi) return ERR_RANGE;
            out.config_value = (uint16_t)v;
            return ERR_NONE;
        }
    }
}

// ---------------------------------------------------------------- replies

void ReplyWriter::put(char c) {
    // room must stay for "*HH\n" (4 bytes) within MAX_LINE
    if (len_ + 4 < MAX_LINE) buf_[len_++] = c;
    else ok_ = false;
}

void ReplyWriter::sep() {
    if (len_ > 0) put(' ');
}

void ReplyWriter::begin(uint16_t seq) {
    len_ = 0;
    ok_ = true;
    u32(seq);
}

void ReplyWriter::text(const char* s) {
    sep();
    while (*s) put(*s++);
}

static uint8_t utoa10(uint32_t v, char* tmp) {
    uint8_t n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    return n;  // digits reversed
}

void ReplyWriter::u32(uint32_t v) {
    sep();
    char tmp[10];
    uint8_t n = utoa10(v, tmp);
    while (n) put(tmp[--n]);
}

void ReplyWriter::i32(int32_t v) {
    sep();
    uint32_t mag = v < 0 ? (uint32_t)(-(v + 1)) + 1u : (uint32_t)v;
    if (v < 0) put('-');
    char tmp[10];
    uint8_t n = utoa10(mag, tmp);
    while (n) put(tmp[--n]);
}

void ReplyWriter::number(float v, uint8_t decimals) {
    sep();
    if (!(v == v)) v = 0.0f;  // NaN never leaves the robot
    if (decimals > 6) decimals = 6;
    bool neg = v < 0.0f;
    float mag = neg ? -v : v;
    if (mag > 4.0e9f) mag = 4.0e9f;
    uint32_t scale = 1;
    for (uint8_t k = 0; k < decimals; ++k) scale *= 10;
    uint32_t ip = (uint32_t)mag;
    uint32_t frac = (uint32_t)((mag - (float)ip) * (float)scale + 0.5f);
    if (frac >= scale) {
        ++ip;
        frac -= scale;
    }
    // drop trailing zeros of the fraction
    uint8_t nd = decimals;
    while (nd > 0 && frac % 10 == 0) {
        frac /= 10;
        --nd;
    }
    if (neg && (ip != 0 || nd != 0)) put('-');  // -0 is written 0
    char tmp[10];
    uint8_t n = utoa10(ip, tmp);
    while (n) put(tmp[--n]);
    if (nd) {
        put('.');
        char fd[6];
        for (uint8_t k = 0; k < nd; ++k) {
            fd[nd - 1 - k] = (char)('0' + frac % 10);
            frac /= 10;
        }
        for (uint8_t k = 0; k < nd; ++k) put(fd[k]);
    }
}

uint8_t ReplyWriter::finish() {
    if (!ok_) return 0;
    static const char HEX[] = "0123456789ABCDEF";
    uint8_t c = crc8((const uint8_t*)buf_, len_);
    buf_[len_++] = '*';
    buf_[len_++] = HEX[c >> 4];
    buf_[len_++] = HEX[c & 15];
    buf_[len_++] = '\n';
    buf_[len_] = 0;
    return len_;
}

uint8_t write_error(char* buf, uint16_t seq, uint8_t code) {
    ReplyWriter w(buf);
    w.begin(seq);
    w.text("ERR");
    w.u32(code);
    w.text(error_word(code));
    return w.finish();
}

}  // namespace msslam
