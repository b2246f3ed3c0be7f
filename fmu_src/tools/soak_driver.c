/* An FMI 2.0 master in C for long runs: chunked timing, resident memory, output checkpoints and
 * a count of denormal numbers in the FMU's state, for the soak test and the denormal benchmark.
 *
 *   soak_driver LIBRARY GUID STEPS --inputs VR,... --outputs VR,...
 *               [--input-file F | --constant V,...] [--chunk K] [--every M --checkpoints F]
 *               [--hold-after K] [--set VR=VALUE]... [--no-scan]
 *
 * --input-file   raw little-endian doubles, one row of len(inputs) per internal step, cycled
 * --constant     the same input row at every step (a silent input); default sin(0.01 k + i)
 * --hold-after K from step K on, the inputs stay those of step K - 1 (a machine that stops)
 * --chunk        steps per timed chunk (default 100000)
 * --every M      after every M-th doStep (step k with (k + 1) % M == 0) append the row
 *                [k, outputs...] as raw doubles to the --checkpoints file
 * --set          a Real parameter set in initialization mode
 * --no-scan      do not serialize the FMU state after each chunk
 *
 * After each chunk one JSON line goes to stdout: the chunk's steps and seconds (timed around the
 * setReal/doStep/getReal loop only), the resident set size from /proc/self/statm, and, unless
 * --no-scan, how many of the state's x values are subnormal or zero and the smallest nonzero
 * |x| (read from the serialized FMU state, layout version 3, see fmu_src/README.md).
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "driver_common.h"

const char driver_name[] = "soak_driver";

typedef struct {
    driver_options io;
    const char *checkpoints;
    long chunk, every, hold_after;
    int scan, constant;
    double constant_row[DRIVER_MAX_VARS];
} options;

static options parse(int argc, char **argv) {
    options o;
    int i;
    memset(&o, 0, sizeof o);
    driver_positional(&o.io, argc, argv,
                      "usage: soak_driver LIBRARY GUID STEPS --inputs VR,.. --outputs VR,.."
                      " [--input-file F | --constant V,..] [--hold-after K] [--chunk K]"
                      " [--every M --checkpoints F] [--set VR=V] [--no-scan]");
    o.chunk = 100000;
    o.scan = 1;
    for (i = 4; i < argc; i++) {
        const char *next;
        size_t n;
        if (!strcmp(argv[i], "--no-scan")) {
            o.scan = 0;
            continue;
        }
        next = driver_value(argc, argv, i);
        if (!strcmp(argv[i], "--constant")) {
            n = driver_parse_list(next, NULL, o.constant_row, "bad list");
            o.constant = 1;
            if (o.io.n_in && n != o.io.n_in) driver_die("--constant needs one value per input");
        } else if (!strcmp(argv[i], "--chunk")) o.chunk = atol(next);
        else if (!strcmp(argv[i], "--every")) o.every = atol(next);
        else if (!strcmp(argv[i], "--hold-after")) o.hold_after = atol(next);
        else if (!strcmp(argv[i], "--checkpoints")) o.checkpoints = next;
        else if (!driver_option(&o.io, argv[i], next, "bad list", "--set needs VR=VALUE")) {
            driver_die("unknown option");
        }
        i++;
    }
    if (o.io.steps < 1 || o.chunk < 1 || !o.io.n_in || !o.io.n_out) {
        driver_die("STEPS and --chunk must be positive, --inputs and --outputs given");
    }
    if ((o.every > 0) != (o.checkpoints != NULL)) {
        driver_die("--every and --checkpoints go together");
    }
    return o;
}

static long rss_kb(void) {
    long pages_total = 0, pages_resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &pages_total, &pages_resident) != 2) pages_resident = -1;
    fclose(f);
    return pages_resident < 0 ? -1 : pages_resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static uint32_t le_u32(const unsigned char *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static double le_f64(const unsigned char *p) {
    uint64_t bits = 0;
    double value;
    int i;
    for (i = 7; i >= 0; i--) bits = bits << 8 | p[i];
    memcpy(&value, &bits, sizeof value);
    return value;
}

typedef struct {
    long subnormal, zero, n_x;
    double smallest;
} scan_result;

/* Count subnormal and zero values in x from the serialized state (layout version 3: n_x at
 * byte 24, x from byte 80). */
static scan_result scan_state(const driver_api *a, fmi2Component c, fmi2Byte **buffer,
                              size_t *capacity) {
    scan_result r = {0, 0, 0, 0.0};
    fmi2FMUstate state = NULL;
    const unsigned char *bytes;
    size_t size;
    uint32_t i;
    driver_check(a->get_state(c, &state), "fmi2GetFMUstate");
    size = driver_serialize(a, c, state, buffer, capacity);
    driver_check(a->free_state(c, &state), "fmi2FreeFMUstate");
    bytes = (const unsigned char *)*buffer;
    if (size < 80 || memcmp(bytes, "CASFMUST", 8) != 0 || le_u32(bytes + 8) != 3) {
        driver_die("unknown serialized state layout (expected CASFMUST version 3)");
    }
    r.n_x = le_u32(bytes + 24);
    if (80 + 8 * (size_t)r.n_x > size) driver_die("serialized state shorter than its x");
    r.smallest = INFINITY;
    for (i = 0; i < (uint32_t)r.n_x; i++) {
        const double v = le_f64(bytes + 80 + 8 * (size_t)i);
        if (fpclassify(v) == FP_SUBNORMAL) r.subnormal++;
        if (v == 0.0) r.zero++;
        else if (fabs(v) < r.smallest) r.smallest = fabs(v);
    }
    if (isinf(r.smallest)) r.smallest = 0.0;
    return r;
}

int main(int argc, char **argv) {
    const options o = parse(argc, argv);
    const driver_api a = driver_load(o.io.library, NULL);
    fmi2CallbackFunctions cb = {driver_logger, calloc, free, NULL, NULL};
    double u[DRIVER_MAX_VARS], y[DRIVER_MAX_VARS + 1], total = 0.0, t0, seconds;
    long rows, k = 0, chunk_index = 0, rss_start;
    fmi2Byte *buffer = NULL;
    size_t capacity = 0;
    double *data = driver_read_inputs(o.io.input_file, o.io.n_in, &rows);
    FILE *cp = o.checkpoints ? fopen(o.checkpoints, "wb") : NULL;
    fmi2Component c;
    if (o.checkpoints && !cp) driver_die("cannot open the checkpoint file");
    c = driver_start(&a, "soak", &o.io, &cb, "fmi2SetReal (--set)");
    rss_start = rss_kb();
    printf("{\"start\": true, \"rss_kb\": %ld}\n", rss_start);
    while (k < o.io.steps) {
        const long last = k + o.chunk < o.io.steps ? k + o.chunk : o.io.steps, first = k;
        scan_result s = {-1, -1, -1, 0.0};
        t0 = driver_now();
        for (; k < last; k++) {
            if (o.hold_after <= 0 || k < o.hold_after) {
                if (o.constant) memcpy(u, o.constant_row, o.io.n_in * sizeof(double));
                else driver_inputs(data, rows, o.io.n_in, k, u);
            }
            driver_check(a.set_real(c, o.io.in, o.io.n_in, u), "fmi2SetReal");
            driver_check(a.do_step(c, (double)k * 0.005, 0.005, fmi2True), "fmi2DoStep");
            driver_check(a.get_real(c, o.io.out, o.io.n_out, y + 1), "fmi2GetReal");
            if (cp && (k + 1) % o.every == 0) {
                y[0] = (double)k;
                if (fwrite(y, sizeof(double), o.io.n_out + 1, cp) != o.io.n_out + 1) {
                    driver_die("cannot write a checkpoint");
                }
            }
        }
        seconds = driver_now() - t0;
        total += seconds;
        if (o.scan) s = scan_state(&a, c, &buffer, &capacity);
        printf("{\"chunk\": %ld, \"first\": %ld, \"steps\": %ld, \"seconds\": %.9g, "
               "\"ns_per_step\": %.6g, \"rss_kb\": %ld, \"n_x\": %ld, \"subnormal_x\": %ld, "
               "\"zero_x\": %ld, \"smallest_x\": %.17g}\n",
               chunk_index++, first, last - first, seconds, 1e9 * seconds / (double)(last - first),
               rss_kb(), s.n_x, s.subnormal, s.zero, s.smallest);
    }
    driver_check(a.terminate(c), "fmi2Terminate");
    a.free_instance(c);
    if (cp) fclose(cp);
    printf("{\"done\": true, \"steps\": %ld, \"seconds\": %.9g, \"ns_per_step\": %.6g, "
           "\"rss_kb\": %ld}\n",
           o.io.steps, total, 1e9 * total / (double)o.io.steps, rss_kb());
    free(buffer);
    free(data);
    return 0;
}
