/* The parts the C drivers share (see driver_common.h). */
#define _POSIX_C_SOURCE 200809L

#include "driver_common.h"

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

long driver_errors_logged;

void driver_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    if (status >= fmi2Error) driver_errors_logged++;
    fprintf(stderr, "[%s] %s (status %d): ", name, category, status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

void driver_die(const char *what) {
    fprintf(stderr, "%s: %s\n", driver_name, what);
    exit(2);
}

void driver_check(fmi2Status status, const char *what) {
    if (status > fmi2Warning) driver_die(what);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) driver_die(name);
    return f;
}

driver_api driver_load(const char *path, void **handle) {
    driver_api a;
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) driver_die(dlerror());
    if (handle) *handle = lib;
    a.instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    a.free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");
    a.setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    a.enter_init = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    a.exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    a.terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    a.reset = (fmi2ResetTYPE *)symbol(lib, "fmi2Reset");
    a.set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    a.set_boolean = (fmi2SetBooleanTYPE *)symbol(lib, "fmi2SetBoolean");
    a.get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    a.do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    a.get_state = (fmi2GetFMUstateTYPE *)symbol(lib, "fmi2GetFMUstate");
    a.set_state = (fmi2SetFMUstateTYPE *)symbol(lib, "fmi2SetFMUstate");
    a.free_state = (fmi2FreeFMUstateTYPE *)symbol(lib, "fmi2FreeFMUstate");
    a.state_size = (fmi2SerializedFMUstateSizeTYPE *)symbol(lib, "fmi2SerializedFMUstateSize");
    a.serialize = (fmi2SerializeFMUstateTYPE *)symbol(lib, "fmi2SerializeFMUstate");
    a.deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol(lib, "fmi2DeSerializeFMUstate");
    return a;
}

size_t driver_parse_list(const char *text, fmi2ValueReference *vrs, double *values,
                         const char *error) {
    size_t n = 0;
    char *end;
    while (*text && n < DRIVER_MAX_VARS) {
        if (vrs) vrs[n] = (fmi2ValueReference)strtoul(text, &end, 10);
        else values[n] = strtod(text, &end);
        if (end == text) driver_die(error);
        n++;
        text = *end == ',' ? end + 1 : end;
    }
    return n;
}

void driver_parse_set(const char *text, fmi2ValueReference *vr, double *value,
                      const char *error) {
    const char *eq = strchr(text, '=');
    if (!eq) driver_die(error);
    *vr = (fmi2ValueReference)strtoul(text, NULL, 10);
    *value = atof(eq + 1);
}

void driver_positional(driver_options *o, int argc, char **argv, const char *usage) {
    memset(o, 0, sizeof *o);
    if (argc < 4) driver_die(usage);
    o->library = argv[1];
    o->guid = argv[2];
    o->steps = atol(argv[3]);
}

const char *driver_value(int argc, char **argv, int i) {
    if (i + 1 >= argc) driver_die("missing option value");
    return argv[i + 1];
}

int driver_option(driver_options *o, const char *option, const char *value, const char *list_error,
                  const char *set_error) {
    if (!strcmp(option, "--inputs")) o->n_in = driver_parse_list(value, o->in, NULL, list_error);
    else if (!strcmp(option, "--outputs")) {
        o->n_out = driver_parse_list(value, o->out, NULL, list_error);
    } else if (!strcmp(option, "--input-file")) o->input_file = value;
    else if (!strcmp(option, "--start")) o->start_time = strtod(value, NULL);
    else if (!strcmp(option, "--set") && o->n_set < DRIVER_MAX_SETS) {
        driver_parse_set(value, &o->set_vr[o->n_set], &o->set_value[o->n_set], set_error);
        o->n_set++;
    } else if (!strcmp(option, "--set-boolean") && o->n_set_boolean < DRIVER_MAX_SETS) {
        double flag;
        driver_parse_set(value, &o->set_boolean_vr[o->n_set_boolean], &flag, set_error);
        o->set_boolean_value[o->n_set_boolean++] = flag != 0.0 ? fmi2True : fmi2False;
    } else return 0;
    return 1;
}

double *driver_read_inputs(const char *path, size_t n_in, long *rows) {
    FILE *f;
    long bytes;
    double *data;
    *rows = 0;
    if (!path || !n_in) return NULL;
    f = fopen(path, "rb");
    if (!f) driver_die("cannot open the input file");
    fseek(f, 0, SEEK_END);
    bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    *rows = bytes / (long)(sizeof(double) * n_in);
    if (*rows < 1) driver_die("the input file holds no full row");
    data = malloc((size_t)*rows * n_in * sizeof(double));
    if (!data || fread(data, sizeof(double) * n_in, (size_t)*rows, f) != (size_t)*rows) {
        driver_die("cannot read the input file");
    }
    fclose(f);
    return data;
}

void driver_inputs(const double *data, long rows, size_t n_in, long k, double *u) {
    size_t i;
    for (i = 0; i < n_in; i++) {
        u[i] = data ? data[(size_t)(k % rows) * n_in + i] : sin(0.01 * (double)k + (double)i);
    }
}

double driver_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void driver_initialize(const driver_api *a, fmi2Component c, const driver_options *o,
                       const char *set_what) {
    driver_check(a->setup(c, fmi2False, 0.0, o->start_time, fmi2False, 0.0),
                 "fmi2SetupExperiment");
    driver_check(a->enter_init(c), "fmi2EnterInitializationMode");
    if (set_what && o->n_set) {
        driver_check(a->set_real(c, o->set_vr, o->n_set, o->set_value), set_what);
    }
    if (set_what && o->n_set_boolean) {
        driver_check(a->set_boolean(c, o->set_boolean_vr, o->n_set_boolean,
                                    o->set_boolean_value), set_what);
    }
    driver_check(a->exit_init(c), "fmi2ExitInitializationMode");
}

fmi2Component driver_start(const driver_api *a, const char *name, const driver_options *o,
                           const fmi2CallbackFunctions *cb, const char *set_what) {
    fmi2Component c = a->instantiate(name, fmi2CoSimulation, o->guid, "", cb, fmi2False,
                                     fmi2False);
    if (!c) driver_die("fmi2Instantiate failed");
    driver_initialize(a, c, o, set_what);
    return c;
}

size_t driver_serialize(const driver_api *a, fmi2Component c, fmi2FMUstate state,
                        fmi2Byte **buffer, size_t *capacity) {
    size_t size = 0;
    driver_check(a->state_size(c, state, &size), "fmi2SerializedFMUstateSize");
    if (size > *capacity) {
        free(*buffer);
        *buffer = malloc(size);
        if (!*buffer) driver_die("out of memory");
        *capacity = size;
    }
    driver_check(a->serialize(c, state, *buffer, size), "fmi2SerializeFMUstate");
    return size;
}
