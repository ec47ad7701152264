// The robot link protocol, version 1 (firmware/PROTOCOL.md): CRC-8, a
// bounded line buffer, the frame checks of PROTOCOL.md section 2, command
// parsing and a reply writer. Pure C++ (no Arduino.h): the same file is
// compiled for the ATmega328P, for the host tests and for the fuzzer.
#ifndef MSSLAM_PROTOCOL_H
#define MSSLAM_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

namespace msslam {

const uint8_t PROTOCOL_VERSION = 1;
// Longest line in bytes, the '\n' included; a '\r' right before it is not counted.
const uint8_t MAX_LINE = 96;
const uint8_t IR_PER_LINE = 12;
const uint16_t MAX_IR_BEAMS = 360;

enum ErrorCode : uint8_t {
    ERR_NONE = 0,
    ERR_CRC = 1,
    ERR_FRAME = 2,
    ERR_UNKNOWN = 3,
    ERR_RANGE = 4,
    ERR_LONG = 5,
    ERR_BUSY = 6,
};

// The word sent after an error code ("crc", "frame", ...).
const char* error_word(uint8_t code);

// CRC-8/SMBUS: polynomial 0x07, initial value 0, no reflection, no final xor.
// Check value: crc8("123456789") == 0xF4. Bitwise, so it costs no RAM table.
uint8_t crc8(const uint8_t* data, size_t n, uint8_t crc = 0);

// Bytes from the serial port, one line at a time, in a fixed 96-byte buffer.
// A line longer than that is not stored past the buffer: the rest up to its
// '\n' is dropped and the line is marked `overflowed()` (answered ERR 5).
class LineBuffer {
public:
    LineBuffer() { clear(); }
    // Add one byte; true when it ended a line (then read it, then clear()).
    bool push(uint8_t byte);
    void clear();
    // The line's content without its '\n' and without one '\r' before it.
    const char* data() const { return buf_; }
    uint8_t length() const { return len_; }
    bool overflowed() const { return overflow_; }

private:
    char buf_[MAX_LINE + 1];
    uint8_t len_;
    bool overflow_;
};

const uint8_t MAX_FIELDS = 4;  // command + up to 3 arguments are kept; more are only counted

// A line that passed the checks 1-6 of PROTOCOL.md section 2.
struct Frame {
    uint16_t seq;
    uint8_t crc;
    uint8_t n_fields;               // fields after the seq (command + arguments), all counted
    const char* field[MAX_FIELDS];  // pointers into the checked line
    uint8_t field_len[MAX_FIELDS];
};

enum CheckResult : uint8_t { LINE_OK = 0, LINE_EMPTY = 0xFF };

// The seq at the start of `line` if it is readable (1-5 digits <= 65535 then
// a space), else 0: the seq an error reply carries.
uint16_t readable_seq(const char* line, uint8_t len);

// Check one line (PROTOCOL.md section 2, steps 1-6). Returns LINE_OK and
// fills `out`, LINE_EMPTY (ignore it), or an error code with `*err_seq` set
// to the seq the error reply must carry.
uint8_t check_line(const char* line, uint8_t len, bool overflowed, Frame& out, uint16_t* err_seq);

enum CommandId : uint8_t { CMD_PING, CMD_DRIVE, CMD_TURN, CMD_SCAN, CMD_STOP, CMD_STATUS, CMD_CONFIG };

// "PING", "DRIVE", ... for a CommandId.
const char* command_name(uint8_t id);

enum SensorBit : uint8_t {
    SENSE_IR = 1,
    SENSE_JOIST = 2,
    SENSE_LIGHT = 4,
    SENSE_COMPASS = 8,
    SENSE_ALL = 15,
};

enum ConfigKey : uint8_t { CFG_DEADMAN, CFG_IR_BEAMS };

const float MAX_DRIVE_IN = 200.0f;
const float MAX_TURN_RAD = 6.2832f;
const uint16_t DEADMAN_MIN = 100, DEADMAN_MAX = 60000, DEADMAN_DEFAULT = 2000;
const uint16_t IR_BEAMS_MIN = 1, IR_BEAMS_MAX = 360, IR_BEAMS_DEFAULT = 180;

struct Command {
    uint8_t id;           // CommandId
    float value;          // DRIVE inches, TURN radians
    uint8_t sensors;      // SCAN: SensorBit mask
    uint8_t config_key;   // CONFIG: ConfigKey
    uint16_t config_value;
};

// Check a frame's command and arguments (steps 7 and 8): ERR_NONE,
// ERR_UNKNOWN or ERR_RANGE.
uint8_t parse_command(const Frame& frame, Command& out);

// The protocol's number grammar -?[0-9]+(\.[0-9]+)?, any number of digits.
// Magnitudes are saturated at 1e7 (far outside every argument's range).
bool parse_number(const char* s, uint8_t n, float& out);
// -?[0-9]+ as an integer, saturated at +-1e9.
bool parse_integer(const char* s, uint8_t n, int32_t& out);

// Builds one reply line "<seq> f1 f2 ...*HH\n" in a fixed buffer. A field
// that would not fit is dropped and the writer marked failed (never happens
// with the replies of this firmware; the tests check the longest ones).
class ReplyWriter {
public:
    static const uint8_t CAPACITY = MAX_LINE + 1;
    explicit ReplyWriter(char* buf) : buf_(buf), len_(0), ok_(true) {}
    void begin(uint16_t seq);
    void text(const char* s);
    void u32(uint32_t v);
    void i32(int32_t v);
    // `v` rounded to `decimals` places, trailing zeros dropped, -0 written 0.
    void number(float v, uint8_t decimals);
    // Append "*HH\n"; returns the line's length (0 if it did not fit).
    uint8_t finish();
    bool ok() const { return ok_; }
    const char* data() const { return buf_; }

private:
    void put(char c);
    void sep();
    char* buf_;
    uint8_t len_;
    bool ok_;
};

// Shortcuts for the common one-line replies; `buf` holds CAPACITY bytes.
uint8_t write_error(char* buf, uint16_t seq, uint8_t code);

}  // namespace msslam

#endif
