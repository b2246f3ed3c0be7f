/* The FMI-version-independent core of a co-simulation FMU made of two CasADi functions.
 *
 * An instance holds everything: the FMI mode, the vectors x, c, u, p, y, the time (the count of
 * internal steps on the grid startTime + k step_size, and the end of the last communication
 * step), the logging filter and CasADi's work arrays. The fmi2 or the fmi3 entry points
 * (FMI_VERSION, from model_config.h, says which) check the call against their state masks,
 * convert types and call in here.
 */
#ifndef FMU_CORE_H
#define FMU_CORE_H

#include <stddef.h>

#include "fmu_model.h"

/* The core's functions carry the model identifier (MODEL_SYMBOL, from model_config.h), so the
 * sources of several FMUs can be linked into one binary without clashes. */
#define fmu_allowed MODEL_SYMBOL(fmu_allowed)
#define fmu_begin_set MODEL_SYMBOL(fmu_begin_set)
#define fmu_check_set MODEL_SYMBOL(fmu_check_set)
#define fmu_check_set_order MODEL_SYMBOL(fmu_check_set_order)
#define fmu_do_step MODEL_SYMBOL(fmu_do_step)
#define fmu_enter_initialization MODEL_SYMBOL(fmu_enter_initialization)
#define fmu_error MODEL_SYMBOL(fmu_error)
#define fmu_exit_initialization MODEL_SYMBOL(fmu_exit_initialization)
#define fmu_finish_set MODEL_SYMBOL(fmu_finish_set)
#define fmu_free MODEL_SYMBOL(fmu_free)
#define fmu_foreign_type MODEL_SYMBOL(fmu_foreign_type)
#define fmu_get MODEL_SYMBOL(fmu_get)
#define fmu_instantiate MODEL_SYMBOL(fmu_instantiate)
#define fmu_is_live MODEL_SYMBOL(fmu_is_live)
#define fmu_log MODEL_SYMBOL(fmu_log)
#define fmu_logs MODEL_SYMBOL(fmu_logs)
#define fmu_reset MODEL_SYMBOL(fmu_reset)
#define fmu_set_debug_logging MODEL_SYMBOL(fmu_set_debug_logging)
#define fmu_setup MODEL_SYMBOL(fmu_setup)
#define fmu_state_deserialize MODEL_SYMBOL(fmu_state_deserialize)
#define fmu_state_free MODEL_SYMBOL(fmu_state_free)
#define fmu_state_get MODEL_SYMBOL(fmu_state_get)
#define fmu_state_serialize MODEL_SYMBOL(fmu_state_serialize)
#define fmu_state_set MODEL_SYMBOL(fmu_state_set)
#define fmu_state_size MODEL_SYMBOL(fmu_state_size)
#define fmu_store MODEL_SYMBOL(fmu_store)
#define fmu_terminate MODEL_SYMBOL(fmu_terminate)
#define fmu_time MODEL_SYMBOL(fmu_time)

typedef enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_ERROR, FMU_FATAL } fmu_status;

/* Modes of the FMI co-simulation state machines, as bits for the entry points' masks. FMI 3.0
 * names StepComplete "Step Mode" and StepFailed "Step Discarded"; its Event, Configuration,
 * Reconfiguration and Intermediate Update modes exist for the masks only: this FMU never enters
 * them (no event mode, no structural parameters, no intermediate update). */
enum {
    FMU_START_END = 1u << 0,
    FMU_INSTANTIATED = 1u << 1,
    FMU_INITIALIZATION = 1u << 2,
    FMU_STEP_COMPLETE = 1u << 3,
    FMU_STEP_IN_PROGRESS = 1u << 4,
    FMU_STEP_FAILED = 1u << 5,
    FMU_STEP_CANCELED = 1u << 6,
    FMU_TERMINATED = 1u << 7,
    FMU_ERROR_MODE = 1u << 8,
    FMU_FATAL_MODE = 1u << 9,
    FMU_EVENT_MODE = 1u << 10,
    FMU_CONFIGURATION = 1u << 11,
    FMU_RECONFIGURATION = 1u << 12,
    FMU_INTERMEDIATE_UPDATE = 1u << 13
};

/* Log categories: their bits and names (FMU_LOG_WARNING, FMU_LOG_ERROR_NAME, FMU_LOG_ALL...) are
 * generated into model_config.h from models/fmu/model_description.py, as is what FMI 2.0's
 * loggingOn at instantiation switches on (FMU_LOG_WITH_LOGGING_ON: every category but logCalls;
 * FMI 3.0's switches on all of them, FMU_LOG_ALL, as that standard says) and what passes with
 * logging off (FMU_LOG_WITH_LOGGING_OFF: errors). SetDebugLogging without categories switches
 * every category on or off, as both standards say. */

typedef struct fmu_instance fmu_instance;
typedef struct fmu_host fmu_host;

/* What the importer gave at instantiation, seen through the FMI layer's adapter. */
struct fmu_host {
    void (*log)(const fmu_host *host, const char *instance_name, fmu_status status,
                const char *category, const char *message);
    void (*logger)(void); /* the importer's logger, cast back by `log` */
    void *environment;
    void *(*allocate)(size_t count, size_t size); /* zero-filled, like calloc */
    void (*deallocate)(void *memory);
};

FMU_HIDDEN fmu_instance *fmu_instantiate(const char *function, const char *name,
                                         const char *guid, const fmu_host *host,
                                         unsigned log_mask);
FMU_HIDDEN void fmu_free(fmu_instance *m);
FMU_HIDDEN int fmu_is_live(const fmu_instance *m);
FMU_HIDDEN int fmu_allowed(fmu_instance *m, unsigned mask, const char *function);
FMU_HIDDEN int fmu_logs(const fmu_instance *m, unsigned category);
FMU_HIDDEN void fmu_log(const fmu_instance *m, fmu_status status, unsigned category,
                        const char *format, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
FMU_HIDDEN fmu_status fmu_error(const fmu_instance *m, const char *format, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
FMU_HIDDEN fmu_status fmu_set_debug_logging(fmu_instance *m, int on, size_t n,
                                            const char *const categories[]);

FMU_HIDDEN fmu_status fmu_setup(fmu_instance *m, double start_time, int stop_defined,
                                double stop_time);
FMU_HIDDEN fmu_status fmu_enter_initialization(fmu_instance *m);
FMU_HIDDEN fmu_status fmu_exit_initialization(fmu_instance *m);
FMU_HIDDEN fmu_status fmu_terminate(fmu_instance *m);
FMU_HIDDEN fmu_status fmu_reset(fmu_instance *m);
FMU_HIDDEN double fmu_time(const fmu_instance *m);
FMU_HIDDEN fmu_status fmu_do_step(fmu_instance *m, double t, double h);

/* Messages from the calls below are prefixed with the entry point named to fmu_allowed. */

/* Setting values: begin, check every value (a parameter's goes into a candidate vector), check
 * the ordered parameter pairs on the candidate (in step mode; at the end of initialization
 * otherwise), then store them all, then finish (which re-evaluates c when a tunable parameter
 * changed in step mode). */
FMU_HIDDEN void fmu_begin_set(fmu_instance *m);
FMU_HIDDEN fmu_status fmu_check_set(fmu_instance *m, fmu_type type, unsigned vr, double value);
FMU_HIDDEN fmu_status fmu_check_set_order(const fmu_instance *m);
FMU_HIDDEN void fmu_store(fmu_instance *m, unsigned vr, double value);
FMU_HIDDEN fmu_status fmu_finish_set(fmu_instance *m);
FMU_HIDDEN fmu_status fmu_get(fmu_instance *m, fmu_type type, unsigned vr, double *value);
/* The error for an access as `type_name`, a type no variable of this FMU has (FMI 3.0's Int8,
 * String, Binary...): names the variable vr and its type, or says that vr is unknown. */
FMU_HIDDEN fmu_status fmu_foreign_type(const fmu_instance *m, unsigned vr, const char *type_name);

FMU_HIDDEN fmu_status fmu_state_get(fmu_instance *m, void **state);
FMU_HIDDEN fmu_status fmu_state_set(fmu_instance *m, const void *state);
FMU_HIDDEN fmu_status fmu_state_free(fmu_instance *m, void **state);
FMU_HIDDEN fmu_status fmu_state_size(fmu_instance *m, const void *state, size_t *size);
FMU_HIDDEN fmu_status fmu_state_serialize(fmu_instance *m, const void *state,
                                          unsigned char *bytes, size_t size);
FMU_HIDDEN fmu_status fmu_state_deserialize(fmu_instance *m, const unsigned char *bytes,
                                            size_t size, void **state);

#endif
