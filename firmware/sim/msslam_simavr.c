// SPDX-License-Identifier: GPL-3.0-or-later
//
// msslam-simavr: run a firmware ELF in simavr (an emulated ATmega328P) in
// real time and bridge its UART0 to a pseudo-terminal, so a host program
// (pyserial, a terminal) talks to the emulated board as to a serial port.
//
// This program links libsimavr, which is GPL-3; so this program is GPL-3 as
// well and is kept separate from the rest of the project (see README.md in
// this folder). It does not use simavr's uart_pty part: it is a small bridge
// of its own.
//
// usage: msslam-simavr [-m MCU] [-f HZ] [-t SECONDS] [-l LINK]
//                      [-d DROP] [-c CORRUPT] [-s SEED] FIRMWARE.elf
//   prints "pty /dev/pts/N" on stdout once the port is ready; runs until
//   SIGINT/SIGTERM/SIGHUP, the parent process exits, or -t seconds pass;
//   prints the simulated and wall-clock time on stderr when it ends.
//   -d and -c make the link unreliable, like Bluetooth at the edge of its
//   range: each line (either direction) is dropped with probability DROP,
//   or has one bit of one byte flipped with probability CORRUPT (seeded by
//   SEED, so a run can be repeated).
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_irq.h"

static volatile sig_atomic_t stop_requested = 0;

// ---- fault injection (off unless -d or -c is given)
static double drop_p = 0.0, corrupt_p = 0.0;
static uint64_t rng_state = 88172645463325252ull;
static unsigned long n_dropped = 0, n_corrupted = 0;
static double uniform(void) {  // xorshift64*, in [0, 1)
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}
// Decide the fate of one complete line in `buf`: returns 0 to drop it,
// else its length (possibly with one bit flipped, never the '\n').
static size_t line_fate(uint8_t* buf, size_t len) {
    double u = uniform();
    if (u < drop_p) {
        ++n_dropped;
        return 0;
    }
    if (u < drop_p + corrupt_p && len > 1) {
        size_t at = (size_t)(uniform() * (double)(len - 1));
        buf[at] ^= (uint8_t)(1u << (unsigned)(uniform() * 7.0));  // bits 0..6 keep it ASCII-ish
        ++n_corrupted;
    }
    return len;
}
static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

// bytes the AVR sent, waiting for the pty
static uint8_t out_buf[8192];
static size_t out_len = 0;
static unsigned long out_dropped = 0;
// the AVR's UART input FIFO is full
static int uart_xoff = 0;

static void queue_output(const uint8_t* data, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        if (out_len < sizeof out_buf) out_buf[out_len++] = data[i];
        else ++out_dropped;  // nobody reads the pty: like a UART with no listener
    }
}
static uint8_t out_line[512];
static size_t out_line_len = 0;
static void on_uart_output(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)param;
    uint8_t b = (uint8_t)value;
    if (drop_p <= 0.0 && corrupt_p <= 0.0) {
        queue_output(&b, 1);
        return;
    }
    out_line[out_line_len++] = b;
    if (b == '\n' || out_line_len == sizeof out_line) {
        queue_output(out_line, line_fate(out_line, out_line_len));
        out_line_len = 0;
    }
}
static void on_uart_xon(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    (void)param;
    uart_xoff = 0;
}
static void on_uart_xoff(struct avr_irq_t* irq, uint32_t value, void* param) {
    (void)irq;
    (void)value;
    (void)param;
    uart_xoff = 1;
}

static uint64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void usage(const char* argv0) {
    fprintf(stderr, "usage: %s [-m MCU] [-f HZ] [-t SECONDS] [-l LINK] [-d DROP] [-c CORRUPT] [-s SEED] FIRMWARE.elf\n",
            argv0);
}

int main(int argc, char** argv) {
    const char* mcu = "atmega328p";
    unsigned long freq = 16000000ul;
    double max_seconds = 0.0;
    const char* link_path = NULL;
    int opt;
    while ((opt = getopt(argc, argv, "m:f:t:l:d:c:s:h")) != -1) {
        switch (opt) {
            case 'd': drop_p = atof(optarg); break;
            case 'c': corrupt_p = atof(optarg); break;
            case 's': rng_state = strtoull(optarg, NULL, 10) * 2654435761ull + 1442695040888963407ull; break;
            case 'm': mcu = optarg; break;
            case 'f': freq = strtoul(optarg, NULL, 10); break;
            case 't': max_seconds = atof(optarg); break;
            case 'l': link_path = optarg; break;
            default: usage(argv[0]); return 2;
        }
    }
    if (optind != argc - 1 || freq == 0 || drop_p < 0 || corrupt_p < 0 || drop_p + corrupt_p > 1.0) {
        usage(argv[0]);
        return 2;
    }
    const char* elf_path = argv[optind];
    if (access(elf_path, R_OK) != 0) {
        fprintf(stderr, "msslam-simavr: cannot read firmware '%s': %s\n", elf_path, strerror(errno));
        return 2;
    }

    // die with the parent (a test runner that is killed must not leave us running)
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() == 1) return 1;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    // simavr reports what it loads on stdout; keep stdout for the pty line
    fflush(stdout);
    int saved_stdout = dup(1);
    dup2(2, 1);
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf_path, &fw) != 0) {
        fprintf(stderr, "msslam-simavr: '%s' is not a firmware ELF simavr can load\n", elf_path);
        return 2;
    }
    avr_t* avr = avr_make_mcu_by_name(mcu);
    if (!avr) {
        fprintf(stderr, "msslam-simavr: simavr does not know the MCU '%s'\n", mcu);
        return 2;
    }
    avr_init(avr);
    avr->frequency = (uint32_t)freq;
    avr_load_firmware(avr, &fw);
    avr->frequency = (uint32_t)freq;  // the ELF carries no .mmcu section: ours wins
    fflush(stdout);
    dup2(saved_stdout, 1);
    close(saved_stdout);

    // UART0: no echo of its lines on our stdout; output, XON and XOFF to us
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_t* irq_out = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT);
    avr_irq_t* irq_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_t* irq_xon = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON);
    avr_irq_t* irq_xoff = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF);
    if (!irq_out || !irq_in || !irq_xon || !irq_xoff) {
        fprintf(stderr, "msslam-simavr: the MCU '%s' has no UART0 in simavr\n", mcu);
        return 2;
    }
    avr_irq_register_notify(irq_out, on_uart_output, NULL);
    avr_irq_register_notify(irq_xon, on_uart_xon, NULL);
    avr_irq_register_notify(irq_xoff, on_uart_xoff, NULL);

    // the pseudo-terminal; we hold its slave side open ourselves so the
    // master never reads EIO between two clients, and make it raw
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
        fprintf(stderr, "msslam-simavr: cannot open a pty: %s\n", strerror(errno));
        return 1;
    }
    const char* slave_name = ptsname(master);
    int slave = open(slave_name, O_RDWR | O_NOCTTY);
    struct termios tio;
    if (slave < 0 || tcgetattr(slave, &tio) != 0) {
        fprintf(stderr, "msslam-simavr: cannot open pty slave '%s': %s\n", slave_name, strerror(errno));
        return 1;
    }
    cfmakeraw(&tio);
    tcsetattr(slave, TCSANOW, &tio);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    if (link_path) {
        unlink(link_path);
        if (symlink(slave_name, link_path) != 0) {
            fprintf(stderr, "msslam-simavr: cannot link '%s': %s\n", link_path, strerror(errno));
            link_path = NULL;
        }
    }
    printf("pty %s\n", slave_name);
    fflush(stdout);

    // run in slices of 1 ms of AVR time, pacing against the wall clock
    const uint64_t slice = freq / 1000u;
    uint8_t in_buf[256];
    size_t in_len = 0, in_pos = 0;
    uint8_t in_line[512];  // host -> AVR line being collected when faults are on
    size_t in_line_len = 0;
    const int faults = drop_p > 0.0 || corrupt_p > 0.0;
    uint64_t start = now_ns();
    uint64_t first_cycle = avr->cycle;
    int status = 0;
    const char* why = "stopped by a signal";
    while (!stop_requested) {
        uint64_t target = avr->cycle + slice;
        while (avr->cycle < target) {
            int state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) {
                why = state == cpu_Done ? "the firmware stopped" : "the firmware crashed";
                status = state == cpu_Crashed ? 3 : 0;
                goto finished;
            }
        }
        // AVR -> host
        if (out_len) {
            ssize_t n = write(master, out_buf, out_len);
            if (n > 0) {
                memmove(out_buf, out_buf + n, out_len - (size_t)n);
                out_len -= (size_t)n;
            }
        }
        // host -> AVR, no faster than the UART's FIFO takes it
        if (in_pos == in_len) {
            in_pos = in_len = 0;
            if (!faults) {
                ssize_t n = read(master, in_buf, sizeof in_buf);
                if (n > 0) in_len = (size_t)n;
            } else {
                ssize_t n = read(master, in_line + in_line_len, sizeof in_line - in_line_len);
                if (n > 0) in_line_len += (size_t)n;
                // hand over complete lines (or 256-byte pieces of an endless one), each after its fate
                size_t start = 0;
                for (size_t i = 0; i < in_line_len; ++i) {
                    size_t len = i + 1 - start;
                    if (in_line[i] != '\n' && len < sizeof in_buf) continue;
                    if (in_len + len > sizeof in_buf) break;  // no room now: the next slice
                    size_t keep = line_fate(in_line + start, len);
                    memcpy(in_buf + in_len, in_line + start, keep);
                    in_len += keep;
                    start = i + 1;
                }
                memmove(in_line, in_line + start, in_line_len - start);
                in_line_len -= start;
            }
        }
        while (in_pos < in_len && !uart_xoff) avr_raise_irq(irq_in, in_buf[in_pos++]);

        uint64_t sim_ns = (avr->cycle - first_cycle) * 1000000000ull / freq;
        uint64_t wall_ns = now_ns() - start;
        if (sim_ns > wall_ns) {
            uint64_t ahead = sim_ns - wall_ns;
            struct timespec ts = {(time_t)(ahead / 1000000000ull), (long)(ahead % 1000000000ull)};
            nanosleep(&ts, NULL);
        }
        if (max_seconds > 0.0 && (double)wall_ns * 1e-9 >= max_seconds) {
            why = "the time limit (-t) was reached";
            break;
        }
    }
finished:;
    double sim_s = (double)(avr->cycle - first_cycle) / (double)freq;
    double wall_s = (double)(now_ns() - start) * 1e-9;
    fprintf(stderr, "msslam-simavr: %s; %.3f s simulated in %.3f s of wall time (%.2fx real time)%s\n", why, sim_s,
            wall_s, wall_s > 0 ? sim_s / wall_s : 0.0, out_dropped ? "; output bytes dropped (no reader)" : "");
    if (faults) fprintf(stderr, "msslam-simavr: faults injected: %lu lines dropped, %lu corrupted\n", n_dropped, n_corrupted);
    if (link_path) unlink(link_path);
    close(slave);
    close(master);
    avr_terminate(avr);
    return status;
}
