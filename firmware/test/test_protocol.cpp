// The C++ codec against the shared vectors (firmware/protocol/vectors.json)
// and against hostile input: over-long lines, binary garbage, missing
// fields, numbers out of range.
#include <cstring>
#include <string>

#include "check.h"
#include "harness.h"
#include "protocol.h"

using namespace msslam;

struct CrcVector {
    const char* data;
    int len;
    int crc;
};
struct GoodFrameVector {
    const char* name;
    const char* bytes;
    int len;
    int seq;
    int crc;
    const char* command;
    int n_args;
    const char* args[3];
};
struct BadFrameVector {
    const char* name;
    const char* bytes;
    int len;
    int error;
    const char* word;
    int seq;
    const char* reply;
};
struct ReplyVector {
    const char* name;
    const char* line;
    int seq;
    int n_fields;
    const char* fields[24];
};
struct EmptyLineVector {
    const char* name;
    const char* bytes;
    int len;
};
#include "vectors.inc"

template <typename T, size_t N>
static size_t count(const T (&)[N]) {
    return N;
}

// Feed bytes to a line buffer until the first complete line; check it.
static uint8_t check_bytes(const char* bytes, int len, Frame& f, uint16_t* seq, LineBuffer& lb) {
    for (int i = 0; i < len; ++i) {
        if (lb.push((uint8_t)bytes[i])) {
            CHECK_EQ(i, len - 1);  // every vector is exactly one line
            return check_line(lb.data(), lb.length(), lb.overflowed(), f, seq);
        }
    }
    CHECK_MSG(false, "no end of line in the vector");
    return 0xEE;
}

TEST(crc_check_values) {
    CHECK_EQ(crc8((const uint8_t*)"123456789", 9), 0xF4);
    CHECK(count(CRC_VECTORS) >= 5);
    for (const auto& v : CRC_VECTORS) CHECK_EQ((int)crc8((const uint8_t*)v.data, (size_t)v.len), v.crc);
    CHECK_EQ(VEC_MAX_LINE, (int)MAX_LINE);
}

TEST(crc_detects_every_single_byte_change) {
    const char* text = "42 DRIVE 12.5";
    uint8_t good = crc8((const uint8_t*)text, strlen(text));
    char buf[32];
    for (size_t i = 0; i < strlen(text); ++i) {
        for (int b = 0; b < 256; ++b) {
            if ((char)b == text[i]) continue;
            strcpy(buf, text);
            buf[i] = (char)b;
            CHECK(crc8((const uint8_t*)buf, strlen(text)) != good);
        }
    }
}

TEST(good_frames_from_the_vectors_parse) {
    CHECK(count(GOOD_FRAMES) >= 20);
    for (const auto& v : GOOD_FRAMES) {
        LineBuffer lb;
        Frame f;
        uint16_t seq = 999;
        uint8_t r = check_bytes(v.bytes, v.len, f, &seq, lb);
        CHECK_MSG(r == LINE_OK, v.name);
        if (r != LINE_OK) continue;
        CHECK_EQ((int)f.seq, v.seq);
        CHECK_EQ((int)f.crc, v.crc);
        CHECK_EQ((int)f.n_fields, 1 + v.n_args);
        CHECK_STR(std::string(f.field[0], f.field_len[0]), v.command);
        for (int a = 0; a < v.n_args && a + 1 < (int)MAX_FIELDS; ++a)
            CHECK_STR(std::string(f.field[a + 1], f.field_len[a + 1]), v.args[a]);
        Command c;
        CHECK_MSG(parse_command(f, c) == ERR_NONE, v.name);
        CHECK_STR(command_name(c.id), v.command);
        if (c.id == CMD_DRIVE || c.id == CMD_TURN) CHECK_NEAR(c.value, atof(v.args[0]), 1e-5);
        if (c.id == CMD_CONFIG) CHECK_EQ((int)c.config_value, atoi(v.args[1]));
    }
}

TEST(bad_frames_from_the_vectors_get_their_error_and_seq) {
    CHECK(count(BAD_FRAMES) >= 40);
    for (const auto& v : BAD_FRAMES) {
        LineBuffer lb;
        Frame f;
        uint16_t seq = 999;
        uint8_t r = check_bytes(v.bytes, v.len, f, &seq, lb);
        uint8_t code = r;
        if (r == LINE_OK) {
            Command c;
            code = parse_command(f, c);
            seq = f.seq;
        }
        CHECK_MSG(code == v.error, std::string(v.name) + ": got error " + std::to_string(code));
        CHECK_MSG(seq == v.seq, std::string(v.name) + ": got seq " + std::to_string(seq));
        CHECK_STR(error_word(code), v.word);
        char out[ReplyWriter::CAPACITY];
        uint8_t n = write_error(out, seq, code);
        CHECK_STR(std::string(out, n), v.reply);
    }
}

TEST(the_robot_answers_each_bad_frame_exactly_as_the_vectors_say) {
    bench::Bench b;
    for (const auto& v : BAD_FRAMES) {
        b.send(std::string(v.bytes, v.len));
        auto lines = b.take_lines();
        CHECK_MSG(lines.size() == 1, v.name);
        if (lines.size() == 1) CHECK_STR(lines[0], v.reply);
        CHECK(b.robot.state() == Robot::IDLE);
        CHECK(!b.robot.motors_on());
    }
    // and it still works
    auto lines = b.exchange(bench::frame(5, "PING"));
    CHECK_EQ(lines.size(), (size_t)1);
    CHECK_STR(lines[0], bench::frame(5, "OK PING 1 msslam-fw"));
}

TEST(empty_lines_are_ignored) {
    bench::Bench b;
    for (const auto& v : EMPTY_LINES) {
        b.send(std::string(v.bytes, v.len));
        CHECK_MSG(b.take_lines().empty(), v.name);
    }
}

TEST(reply_writer_reproduces_the_reply_vectors) {
    CHECK(count(REPLIES) >= 10);
    for (const auto& v : REPLIES) {
        char buf[ReplyWriter::CAPACITY];
        ReplyWriter w(buf);
        w.begin((uint16_t)v.seq);
        for (int i = 0; i < v.n_fields; ++i) {
            const char* f = v.fields[i];
            bool numeric = (f[0] == '-' || (f[0] >= '0' && f[0] <= '9'));
            const char* dot = strchr(f, '.');
            if (numeric && dot) {
                // a float field: written back with as many decimals as it has
                w.number((float)atof(f), (uint8_t)strlen(dot + 1));
            } else if (numeric && f[0] == '-') {
                w.i32(atoi(f));
            } else if (numeric) {
                w.u32((uint32_t)strtoul(f, nullptr, 10));
            } else {
                w.text(f);
            }
        }
        uint8_t n = w.finish();
        CHECK_STR(std::string(buf, n), v.line);
    }
}

TEST(numbers_follow_the_protocol_grammar) {
    float v;
    CHECK(parse_number("5", 1, v) && v == 5.0f);
    CHECK(parse_number("-3.25", 5, v) && v == -3.25f);
    CHECK(parse_number("0.000001", 8, v) && std::fabs(v - 1e-6f) < 1e-9f);
    const char* many = "1.0000000000000000000000000000000000000000000000000000000000000001";
    CHECK(parse_number(many, (uint8_t)strlen(many), v) && v == 1.0f);
    const char* huge = "99999999999999999999999999999999999999999999999999";
    CHECK(parse_number(huge, (uint8_t)strlen(huge), v) && v >= 1e7f);  // saturated, never inf
    for (const char* bad : {"", "-", ".5", "5.", "+5", "1e2", "nan", "inf", "1.2.3", "--1", "1-", " 1", "0x10", "1,5"})
        CHECK_MSG(!parse_number(bad, (uint8_t)strlen(bad), v), bad);
    int32_t i;
    CHECK(parse_integer("0100", 4, i) && i == 100);
    CHECK(parse_integer("-7", 2, i) && i == -7);
    CHECK(parse_integer("123456789012345", 15, i) && i == 1000000000);
    for (const char* bad : {"", "-", "1.0", "+1", "1 ", "a"}) CHECK_MSG(!parse_integer(bad, (uint8_t)strlen(bad), i), bad);
}

TEST(number_formatting) {
    struct Case {
        float v;
        uint8_t d;
        const char* text;
    } cases[] = {{4.98f, 3, "4.98"}, {5.0f, 3, "5"},         {-0.00001f, 4, "0"},    {-0.42f, 4, "-0.42"},
                 {0.99996f, 4, "1"}, {-6.28318f, 4, "-6.2832"}, {199.9999f, 3, "200"}, {0.0f, 2, "0"},
                 {123.456f, 0, "123"}, {1.5f, 6, "1.5"}};
    for (const auto& c : cases) {
        char buf[ReplyWriter::CAPACITY];
        ReplyWriter w(buf);
        w.begin(1);
        w.number(c.v, c.d);
        uint8_t n = w.finish();
        std::string s(buf, n);
        CHECK_STR(s.substr(2, s.find('*') - 2), c.text);
    }
}

TEST(the_longest_ir_line_fits_in_96_bytes) {
    char buf[ReplyWriter::CAPACITY];
    ReplyWriter w(buf);
    w.begin(65535);
    w.text("DATA");
    w.text("ir");
    w.u32(4294967295u);
    w.u32(179);
    w.u32(180);
    for (int i = 0; i < 12; ++i) w.i32(9999);
    uint8_t n = w.finish();
    CHECK_EQ((int)n, 96);
    CHECK(w.ok());
    // one more field does not fit: the writer refuses instead of overflowing
    ReplyWriter w2(buf);
    w2.begin(65535);
    for (int i = 0; i < 20; ++i) w2.u32(4294967295u);
    CHECK_EQ((int)w2.finish(), 0);
    CHECK(!w2.ok());
}

TEST(line_buffer_bounds_and_carriage_return) {
    LineBuffer lb;
    // 95 bytes of content + '\n' = 96: fits
    std::string ok(95, 'a');
    for (char c : ok) CHECK(!lb.push((uint8_t)c));
    CHECK(lb.push('\n'));
    CHECK(!lb.overflowed());
    CHECK_EQ((int)lb.length(), 95);
    lb.clear();
    // the same with "\r\n": the '\r' is not counted
    for (char c : ok) lb.push((uint8_t)c);
    lb.push('\r');
    CHECK(lb.push('\n'));
    CHECK(!lb.overflowed());
    CHECK_EQ((int)lb.length(), 95);
    lb.clear();
    // 96 bytes + '\n' = 97: too long
    for (int i = 0; i < 96; ++i) lb.push('b');
    CHECK(lb.push('\n'));
    CHECK(lb.overflowed());
    lb.clear();
    // 10,000 bytes without a newline: stays bounded, then one answer
    for (int i = 0; i < 10000; ++i) CHECK(!lb.push((uint8_t)(i * 7 + 1) == '\n' ? 'x' : (uint8_t)(i * 7 + 1)));
    CHECK(lb.length() <= MAX_LINE);
    CHECK(lb.push('\n'));
    CHECK(lb.overflowed());
    lb.clear();
    CHECK(!lb.overflowed());
    CHECK_EQ((int)lb.length(), 0);
}

TEST(hostile_input_is_answered_with_err_and_never_breaks_the_robot) {
    bench::Bench b;
    struct Case {
        std::string bytes;
        std::string reply;
    };
    std::string long_line = "77 DRIVE " + std::string(300, '9') + "*00\n";
    std::string binary;
    for (int i = 0; i < 40; ++i) binary += (char)(0x80 + i);
    binary += "\n";
    std::string nul = std::string("12 PI\0NG*00\n", 12);
    Case cases[] = {
        {long_line, bench::frame(77, "ERR 5 long")},
        {binary, bench::frame(0, "ERR 2 frame")},
        {nul, bench::frame(12, "ERR 2 frame")},
        {bench::frame(13, "DRIVE"), bench::frame(13, "ERR 4 range")},
        {bench::frame(14, "DRIVE 1000"), bench::frame(14, "ERR 4 range")},
        {bench::frame(15, "TURN -7"), bench::frame(15, "ERR 4 range")},
        {bench::frame(16, "CONFIG deadman 4294967296"), bench::frame(16, "ERR 4 range")},
        {bench::frame(17, "CONFIG ir_beams 361"), bench::frame(17, "ERR 4 range")},
        {bench::frame(18, "CONFIG"), bench::frame(18, "ERR 4 range")},
        {bench::frame(19, "SCAN ir ir ir ir ir ir"), bench::frame(19, "ERR 4 range")},
        {bench::frame(20, "FLY 1 2 3"), bench::frame(20, "ERR 3 unknown")},
        {"21 PING*F7\n", bench::frame(21, "ERR 1 crc")},
        {"*\n", bench::frame(0, "ERR 2 frame")},
        {"***\n", bench::frame(0, "ERR 2 frame")},
    };
    for (const auto& c : cases) {
        b.send(c.bytes);
        auto lines = b.take_lines();
        CHECK_MSG(lines.size() == 1, c.bytes);
        if (lines.size() == 1) CHECK_STR(lines[0], c.reply);
    }
    CHECK(!b.robot.motors_on());
    CHECK_EQ((int)b.robot.deadman_ms(), 2000);  // nothing rejected took effect
    CHECK_EQ((int)b.robot.ir_beams(), 180);
    // a frame split over many small reads is still one frame
    std::string ping = bench::frame(30, "PING");
    for (char c : ping) b.send(std::string(1, c));
    auto lines = b.take_lines();
    CHECK_EQ(lines.size(), (size_t)1);
}
