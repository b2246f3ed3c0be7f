/* What the C masters in this folder (bench_driver, memcheck_driver, soak_driver) share: loading
 * an FMI 2.0 binary, the logger, error exits, option parsing, input files, instantiation and
 * initialization, serializing an FMU state.
 *
 * Compiled beside each driver:  cc -std=c99 -I <FMI 2.0 headers> DRIVER.c driver_common.c
 * -ldl -lm. Every driver defines `driver_name`, the prefix of its error messages.
 */
#ifndef DRIVER_COMMON_H
#define DRIVER_COMMON_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"

#define DRIVER_MAX_VARS 256
#define DRIVER_MAX_SETS 64

/* The program's name, as its messages start: "bench_driver", ... (defined by each driver). */
extern const char driver_name[];

/* Calls logged with status fmi2Error or worse (by driver_logger). */
extern long driver_errors_logged;

/* What every driver's command line holds: LIBRARY GUID STEPS, --inputs VR,..., --outputs
 * VR,..., --input-file F, --set VR=VALUE and --set-boolean VR=0|1 (each repeated) and --start T
 * (the start time, default 0). */
typedef struct {
    const char *library, *guid, *input_file;
    long steps;
    double start_time;
    fmi2ValueReference in[DRIVER_MAX_VARS], out[DRIVER_MAX_VARS], set_vr[DRIVER_MAX_SETS];
    double set_value[DRIVER_MAX_SETS];
    fmi2ValueReference set_boolean_vr[DRIVER_MAX_SETS];
    fmi2Boolean set_boolean_value[DRIVER_MAX_SETS];
    size_t n_in, n_out, n_set, n_set_boolean;
} driver_options;

/* The FMI 2.0 functions the drivers call, resolved from the FMU's shared library. */
typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2SetRealTYPE *set_real;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} driver_api;

/* The fmi2CallbackLogger: "[instance] category (status N): message" on stderr. */
void driver_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...);

/* "<driver_name>: what" on stderr, exit status 2. */
void driver_die(const char *what);

/* driver_die(what) unless status is fmi2OK or fmi2Warning. */
void driver_check(fmi2Status status, const char *what);

/* dlopen the library and resolve every function of driver_api (dies naming what is missing);
 * the library's handle goes to *handle unless handle is NULL. */
driver_api driver_load(const char *path, void **handle);

/* A comma-separated list of at most DRIVER_MAX_VARS value references into vrs or, with vrs
 * NULL, numbers into values; dies with `error` on an entry that is not a number. */
size_t driver_parse_list(const char *text, fmi2ValueReference *vrs, double *values,
                         const char *error);

/* Zero *o and take LIBRARY GUID STEPS from argv[1..3]; dies with usage when they are missing. */
void driver_positional(driver_options *o, int argc, char **argv, const char *usage);

/* The value after the option argv[i]; dies with "missing option value" when there is none. */
const char *driver_value(int argc, char **argv, int i);

/* --inputs, --outputs, --input-file, --start, or --set or --set-boolean while fewer than
 * DRIVER_MAX_SETS of it are given: store value in o and return 1 (a malformed list dies with
 * list_error, a --set or --set-boolean without '=' with set_error); 0 for any other option. */
int driver_option(driver_options *o, const char *option, const char *value, const char *list_error,
                  const char *set_error);

/* "VR=VALUE" into *vr and *value; dies with `error` when there is no '='. */
void driver_parse_set(const char *text, fmi2ValueReference *vr, double *value,
                      const char *error);

/* The whole input file (raw doubles, rows of n_in) and its number of rows; NULL (rows 0)
 * without a file or inputs. */
double *driver_read_inputs(const char *path, size_t n_in, long *rows);

/* The n_in inputs u of step k: row k of data (rows of n_in, cycled), or without data
 * u[i] = sin(0.01 k + i). */
void driver_inputs(const double *data, long rows, size_t n_in, long k, double *u);

/* Seconds of the monotonic clock. */
double driver_now(void);

/* Set up the experiment (o's start time, no stop time), enter initialization mode, set the
 * --set parameters of o (checked as set_what; none when set_what is NULL), exit initialization
 * mode. */
void driver_initialize(const driver_api *a, fmi2Component c, const driver_options *o,
                       const char *set_what);

/* fmi2Instantiate a co-simulation instance of o's GUID, then driver_initialize. */
fmi2Component driver_start(const driver_api *a, const char *name, const driver_options *o,
                           const fmi2CallbackFunctions *cb, const char *set_what);

/* Serialize state into *buffer (grown to the size needed; *capacity is its size); returns the
 * size of the serialized state. */
size_t driver_serialize(const driver_api *a, fmi2Component c, fmi2FMUstate state,
                        fmi2Byte **buffer, size_t *capacity);

#endif
