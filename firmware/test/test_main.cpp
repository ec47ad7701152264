#include <cstdio>
#include <cstring>
#include <vector>

#include "check.h"

namespace check {

namespace {
struct Entry {
    const char* name;
    TestFn fn;
};
std::vector<Entry>& registry() {
    static std::vector<Entry> r;
    return r;
}
int failures_in_test = 0;
}  // namespace

void register_test(const char* name, TestFn fn) { registry().push_back({name, fn}); }

void fail(const char* file, int line, const std::string& what) {
    ++failures_in_test;
    std::printf("  FAIL %s:%d: %s\n", file, line, what.c_str());
}

}  // namespace check

// usage: host_tests [substring]   (run the tests whose name contains it)
int main(int argc, char** argv) {
    int passed = 0, failed = 0;
    for (const auto& t : check::registry()) {
        if (argc > 1 && !std::strstr(t.name, argv[1])) continue;
        check::failures_in_test = 0;
        t.fn();
        if (check::failures_in_test) {
            ++failed;
            std::printf("FAILED %s\n", t.name);
        } else {
            ++passed;
            std::printf("ok     %s\n", t.name);
        }
    }
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
