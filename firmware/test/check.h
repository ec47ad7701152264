// A very small test framework for the firmware's host tests: TEST(name)
// registers a function, CHECK* record failures with file and line, and
// main() (test_main.cpp) runs every test and prints "N passed, M failed".
#ifndef MSSLAM_CHECK_H
#define MSSLAM_CHECK_H

#include <cmath>
#include <cstdio>
#include <string>

namespace check {

typedef void (*TestFn)();
void register_test(const char* name, TestFn fn);
void fail(const char* file, int line, const std::string& what);

struct Registrar {
    Registrar(const char* name, TestFn fn) { register_test(name, fn); }
};

}  // namespace check

#define TEST(name)                                               \
    static void test_##name();                                   \
    static check::Registrar registrar_##name(#name, test_##name); \
    static void test_##name()

#define CHECK(cond)                                                             \
    do {                                                                        \
        if (!(cond)) check::fail(__FILE__, __LINE__, std::string("CHECK(") + #cond + ")"); \
    } while (0)

#define CHECK_MSG(cond, msg)                                                     \
    do {                                                                         \
        if (!(cond)) check::fail(__FILE__, __LINE__, std::string(#cond) + ": " + (msg)); \
    } while (0)

#define CHECK_EQ(a, b)                                                                           \
    do {                                                                                         \
        auto va_ = (a);                                                                          \
        auto vb_ = (b);                                                                          \
        if (!(va_ == vb_))                                                                       \
            check::fail(__FILE__, __LINE__,                                                      \
                        std::string(#a " == " #b ": ") + std::to_string(va_) + " != " + std::to_string(vb_)); \
    } while (0)

#define CHECK_STR(a, b)                                                                         \
    do {                                                                                        \
        std::string va_ = (a);                                                                  \
        std::string vb_ = (b);                                                                  \
        if (va_ != vb_) check::fail(__FILE__, __LINE__, std::string(#a ": '") + va_ + "' != '" + vb_ + "'"); \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                                   \
    do {                                                                                        \
        double va_ = (a), vb_ = (b);                                                            \
        if (!(std::fabs(va_ - vb_) <= (tol)))                                                   \
            check::fail(__FILE__, __LINE__,                                                     \
                        std::string(#a " ~ " #b ": ") + std::to_string(va_) + " vs " + std::to_string(vb_)); \
    } while (0)

#endif
