/* A minimal FMI 2.0 co-simulation master in C: load an FMU's shared library, run N doSteps.
 *
 * Used by the benchmark (ns per step, no Python in the loop); memcheck_driver.c and soak_driver.c
 * are the valgrind and soak masters. Prints one JSON line with the timing and a checksum of the
 * outputs.
 *
 *   bench_driver LIBRARY GUID STEPS [--step H] [--start T] [--accumulate] [--instances N]
 *                [--inputs VR,...] [--outputs VR,...] [--input-file F] [--output-file F]
 *                [--set VR=VALUE]... [--set-boolean VR=0|1]... [--repeat R] [--exercise-state]
 *
 * --step         communication step size (default 0.005 s), any size > 0
 * --start        start time (default 0); the communication points are T + k H, or with
 * --accumulate   t += H after every doStep (the standard's own formula, whose rounding drifts
 *                from T + k H at large T); every doStep must succeed
 * --instances    N - 1 more instances alive (instantiated and initialized after the timed one,
 *                never stepped) while it runs: what one step costs with N instances in the process
 * --inputs       Real inputs set before every doStep: from --input-file (raw doubles, one row
 *                of len(inputs) per step, cycled) or else sin(0.01 k + i)
 * --outputs      Real outputs read after every doStep (written to --output-file as raw doubles)
 * --set          a Real parameter set in initialization mode
 * --set-boolean  a Boolean parameter set in initialization mode (0 false, else true)
 * --repeat       instantiate, run and free R times (a leak check sees every path R times)
 * --exercise-state  halfway: get, serialize, deserialize, set and free the FMU state, reset and
 *                replay the first half, then check the outputs continue bit for bit
 */
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "driver_common.h"

const char driver_name[] = "bench_driver";

typedef struct {
    driver_options io;
    const char *output_file;
    long repeat;
    double h;
    long instances;
    int exercise_state, accumulate;
} options;

static options parse(int argc, char **argv) {
    options o;
    int i;
    memset(&o, 0, sizeof o);
    driver_positional(&o.io, argc, argv,
                      "usage: bench_driver LIBRARY GUID STEPS [--step H] [--inputs VR,..]"
                      " [--outputs VR,..] [--input-file F] [--output-file F] [--set VR=V]"
                      " [--set-boolean VR=B] [--repeat R] [--exercise-state]");
    o.h = 0.005;
    o.repeat = 1;
    o.instances = 1;
    for (i = 4; i < argc; i++) {
        const char *next;
        if (!strcmp(argv[i], "--exercise-state")) {
            o.exercise_state = 1;
            continue;
        }
        if (!strcmp(argv[i], "--accumulate")) {
            o.accumulate = 1;
            continue;
        }
        next = driver_value(argc, argv, i);
        if (!strcmp(argv[i], "--step")) o.h = atof(next);
        else if (!strcmp(argv[i], "--output-file")) o.output_file = next;
        else if (!strcmp(argv[i], "--repeat")) o.repeat = atol(next);
        else if (!strcmp(argv[i], "--instances")) o.instances = atol(next);
        else if (!driver_option(&o.io, argv[i], next, "bad value reference list",
                                "--set and --set-boolean need VR=VALUE")) {
            driver_die("unknown option");
        }
        i++;
    }
    if (o.io.steps < 1 || o.repeat < 1 || o.instances < 1 || !(o.h > 0.0)) {
        driver_die("STEPS, --repeat, --instances and --step must be positive");
    }
    if (o.accumulate && o.exercise_state) driver_die("--accumulate and --exercise-state exclude");
    return o;
}

/* Steps [first, last): set inputs, doStep, get outputs; adds the outputs to *sum. The
 * communication point of step k is start + k h, or with --accumulate *t (then advanced by h). */
static void run(const driver_api *a, const options *o, fmi2Component c, const double *data,
                long rows, long first, long last, double *y_all, double *sum, double *t) {
    double u[DRIVER_MAX_VARS], y[DRIVER_MAX_VARS];
    long k;
    size_t j;
    for (k = first; k < last; k++) {
        const double point = o->accumulate ? *t : o->io.start_time + (double)k * o->h;
        if (o->io.n_in) {
            driver_inputs(data, rows, o->io.n_in, k, u);
            driver_check(a->set_real(c, o->io.in, o->io.n_in, u), "fmi2SetReal");
        }
        driver_check(a->do_step(c, point, o->h, fmi2True), "fmi2DoStep");
        *t = point + o->h;
        if (o->io.n_out) {
            driver_check(a->get_real(c, o->io.out, o->io.n_out, y), "fmi2GetReal");
            for (j = 0; j < o->io.n_out; j++) *sum += y[j];
            if (y_all) memcpy(y_all + (size_t)k * o->io.n_out, y, o->io.n_out * sizeof(double));
        }
    }
}

/* Save the state halfway, run to the end, restore from the serialized copy, rerun the second
 * half and demand the same outputs; then reset and rerun from the start. */
static void exercise_state(const driver_api *a, const options *o, fmi2Component c,
                           const double *data, long rows, double *y_all) {
    const long half = o->io.steps / 2;
    const size_t n = (size_t)o->io.steps * o->io.n_out;
    double sum = 0.0, t = o->io.start_time, *again = calloc(n ? n : 1, sizeof(double));
    fmi2FMUstate state = NULL, restored = NULL;
    fmi2Byte *bytes = NULL;
    size_t size, capacity = 0;
    if (!again) driver_die("out of memory");
    run(a, o, c, data, rows, 0, half, y_all, &sum, &t);
    driver_check(a->get_state(c, &state), "fmi2GetFMUstate");
    size = driver_serialize(a, c, state, &bytes, &capacity);
    driver_check(a->deserialize(c, bytes, size, &restored), "fmi2DeSerializeFMUstate");
    run(a, o, c, data, rows, half, o->io.steps, y_all, &sum, &t);
    driver_check(a->set_state(c, restored), "fmi2SetFMUstate");
    run(a, o, c, data, rows, half, o->io.steps, again, &sum, &t);
    if (n && memcmp(again + (size_t)half * o->io.n_out, y_all + (size_t)half * o->io.n_out,
                    (n - (size_t)half * o->io.n_out) * sizeof(double)) != 0) {
        driver_die("outputs after restoring the FMU state differ");
    }
    driver_check(a->free_state(c, &state), "fmi2FreeFMUstate");
    driver_check(a->free_state(c, &restored), "fmi2FreeFMUstate");
    driver_check(a->reset(c), "fmi2Reset");
    driver_initialize(a, c, &o->io, "fmi2SetReal/fmi2SetBoolean");
    run(a, o, c, data, rows, 0, o->io.steps, again, &sum, &t);
    if (n && memcmp(again, y_all, n * sizeof(double)) != 0) {
        driver_die("outputs after reset differ");
    }
    free(bytes);
    free(again);
}

int main(int argc, char **argv) {
    const options o = parse(argc, argv);
    const driver_api a = driver_load(o.io.library, NULL);
    fmi2CallbackFunctions cb = {driver_logger, calloc, free, NULL, NULL};
    const size_t n_y = (size_t)o.io.steps * o.io.n_out;
    double *y_all = (o.output_file || o.exercise_state) ? calloc(n_y ? n_y : 1, sizeof(double))
                                                        : NULL;
    double sum = 0.0, seconds = 0.0, t0, t = o.io.start_time;
    long rows, r, i;
    double *data = driver_read_inputs(o.io.input_file, o.io.n_in, &rows);
    fmi2Component *others = calloc((size_t)o.instances, sizeof(fmi2Component));
    if (!others) driver_die("out of memory");
    for (r = 0; r < o.repeat; r++) {
        fmi2Component c = driver_start(&a, "bench", &o.io, &cb,
                                       "fmi2SetReal/fmi2SetBoolean (--set, --set-boolean)");
        for (i = 1; i < o.instances; i++) others[i] = driver_start(&a, "other", &o.io, &cb, NULL);
        if (o.exercise_state) {
            exercise_state(&a, &o, c, data, rows, y_all);
        } else {
            t = o.io.start_time;
            t0 = driver_now();
            run(&a, &o, c, data, rows, 0, o.io.steps, y_all, &sum, &t);
            seconds += driver_now() - t0;
        }
        driver_check(a.terminate(c), "fmi2Terminate");
        for (i = 1; i < o.instances; i++) a.free_instance(others[i]);
        a.free_instance(c);
    }
    free(others);
    if (o.output_file && y_all) {
        FILE *f = fopen(o.output_file, "wb");
        if (!f || fwrite(y_all, sizeof(double), n_y, f) != n_y) {
            driver_die("cannot write the outputs");
        }
        fclose(f);
    }
    printf("{\"steps\": %ld, \"repeat\": %ld, \"instances\": %ld, \"seconds\": %.9g, "
           "\"ns_per_step\": %.6g, \"checksum\": %.17g, \"last_time\": %.17g}\n",
           o.io.steps, o.repeat, o.instances, seconds,
           1e9 * seconds / ((double)o.io.steps * (double)o.repeat), sum, t);
    free(y_all);
    free(data);
    return 0;
}
