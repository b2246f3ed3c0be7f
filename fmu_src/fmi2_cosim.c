/* FMI 2.0 co-simulation entry points over the generic core (fmu_core.c).
 *
 * Every entry point first checks that the instance is alive and that the call is allowed in its
 * present mode (the masks below, from the FMI 2.0 co-simulation state machine), logs the call
 * under "logCalls", converts the types and calls the core. Model-exchange functions exist
 * because importers look them all up; they return fmi2Error.
 */
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_entry_points.h"
#include "fmu_core.h"

#if FMI_VERSION != 2
#error "fmi2_cosim.c is the FMI 2.0 layer: FMI_VERSION must be 2"
#endif

#define IN_INSTANCE                                                                              \
    (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP_COMPLETE | FMU_STEP_FAILED |              \
     FMU_STEP_CANCELED | FMU_TERMINATED | FMU_ERROR_MODE)
#define AFTER_INSTANTIATED                                                                       \
    (FMU_INITIALIZATION | FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED |             \
     FMU_TERMINATED | FMU_ERROR_MODE)

#define MASK_fmi2SetDebugLogging (IN_INSTANCE | FMU_STEP_IN_PROGRESS)
#define MASK_fmi2SetupExperiment FMU_INSTANTIATED
#define MASK_fmi2EnterInitializationMode FMU_INSTANTIATED
#define MASK_fmi2ExitInitializationMode FMU_INITIALIZATION
#define MASK_fmi2Terminate (FMU_STEP_COMPLETE | FMU_STEP_FAILED)
#define MASK_fmi2Reset IN_INSTANCE
#define MASK_fmi2GetReal AFTER_INSTANTIATED
#define MASK_fmi2GetInteger AFTER_INSTANTIATED
#define MASK_fmi2GetBoolean AFTER_INSTANTIATED
#define MASK_fmi2GetString AFTER_INSTANTIATED
#define MASK_fmi2SetReal (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP_COMPLETE)
#define MASK_fmi2SetInteger MASK_fmi2SetReal
#define MASK_fmi2SetBoolean MASK_fmi2SetReal
#define MASK_fmi2SetString MASK_fmi2SetReal
#define MASK_fmi2GetFMUstate IN_INSTANCE
#define MASK_fmi2SetFMUstate IN_INSTANCE
#define MASK_fmi2FreeFMUstate IN_INSTANCE
#define MASK_fmi2SerializedFMUstateSize IN_INSTANCE
#define MASK_fmi2SerializeFMUstate IN_INSTANCE
#define MASK_fmi2DeSerializeFMUstate IN_INSTANCE
#define MASK_fmi2GetDirectionalDerivative AFTER_INSTANTIATED
#define MASK_fmi2SetRealInputDerivatives MASK_fmi2SetReal
#define MASK_fmi2GetRealOutputDerivatives                                                        \
    (FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED | FMU_TERMINATED | FMU_ERROR_MODE)
#define MASK_fmi2DoStep FMU_STEP_COMPLETE
#define MASK_fmi2CancelStep FMU_STEP_IN_PROGRESS
#define MASK_fmi2GetStatus                                                                       \
    (FMU_STEP_COMPLETE | FMU_STEP_IN_PROGRESS | FMU_STEP_FAILED | FMU_TERMINATED)
#define MASK_fmi2GetRealStatus MASK_fmi2GetStatus
#define MASK_fmi2GetIntegerStatus MASK_fmi2GetStatus
#define MASK_fmi2GetBooleanStatus MASK_fmi2GetStatus
#define MASK_fmi2GetStringStatus MASK_fmi2GetStatus

#define M ((fmu_instance *)c)

#define ENTER(name, mask)                                                                        \
    if (!fmu_is_live(M) || !fmu_allowed(M, (mask), #name)) return fmi2Error

#define ENTER_FUNCTION(name) ENTER(name, MASK_##name)

#define LOG_CALL(...) fmu_log(M, FMU_OK, FMU_LOG_CALLS, __VA_ARGS__)

#define STATUS(call) ((fmi2Status)(call))

static fmi2Status null_arrays(fmu_instance *m, size_t nvr) {
    return STATUS(fmu_error(m, "vr[] or value[] is NULL with nvr = %zu", nvr));
}

static fmi2Status not_supported(fmu_instance *m, const char *what) {
    return STATUS(fmu_error(m, "%s is not supported by this FMU", what));
}

/* Pass the message through the importer's printf-style logger unchanged. */
static void log_fmi2(const fmu_host *host, const char *instance_name, fmu_status status,
                     const char *category, const char *message) {
    char escaped[2048];
    size_t i = 0;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)host->logger;
    for (; *message && i < sizeof escaped - 2; message++) {
        if (*message == '%') escaped[i++] = '%';
        escaped[i++] = *message;
    }
    escaped[i] = '\0';
    logger(host->environment, instance_name, (fmi2Status)status, category, escaped);
}

static fmi2Integer to_integer(double v) {
    if (!(v == v)) return 0;
    if (v >= (double)INT_MAX) return INT_MAX;
    if (v <= (double)INT_MIN) return INT_MIN;
    return (fmi2Integer)floor(v + 0.5);
}

/* ---------------------------------------------------------------------------------------------
 * Common functions
 */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ENTER_FUNCTION(fmi2SetDebugLogging);
    LOG_CALL("fmi2SetDebugLogging(loggingOn=%d, nCategories=%zu)", loggingOn, nCategories);
    return STATUS(fmu_set_debug_logging(M, loggingOn, nCategories, categories));
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    fmu_host host;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    host.log = functions->logger ? log_fmi2 : NULL;
    host.logger = (void (*)(void))functions->logger;
    host.environment = functions->componentEnvironment;
    host.allocate = calloc;
    host.deallocate = free;
    if (functions->allocateMemory && functions->freeMemory) {
        host.allocate = functions->allocateMemory;
        host.deallocate = functions->freeMemory;
    }
    if (fmuType != fmi2CoSimulation) {
        if (host.log) {
            host.log(&host, instanceName ? instanceName : "?", FMU_ERROR, "logStatusError",
                     "fmi2Instantiate: this FMU supports co-simulation only");
        }
        return NULL;
    }
    return (fmi2Component)fmu_instantiate(
        "fmi2Instantiate", instanceName, fmuGUID, &host,
        loggingOn ? FMU_LOG_WITH_LOGGING_ON : FMU_LOG_WITH_LOGGING_OFF);
}

void fmi2FreeInstance(fmi2Component c) {
    if (!fmu_is_live(M)) return;
    fmu_allowed(M, ~0u, "fmi2FreeInstance");
    LOG_CALL("fmi2FreeInstance()");
    fmu_free(M);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    ENTER_FUNCTION(fmi2SetupExperiment);
    LOG_CALL("fmi2SetupExperiment(startTime=%.17g, stopTimeDefined=%d, stopTime=%.17g)",
             startTime, stopTimeDefined, stopTime);
    return STATUS(fmu_setup(M, startTime, stopTimeDefined, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER_FUNCTION(fmi2EnterInitializationMode);
    LOG_CALL("fmi2EnterInitializationMode()");
    return STATUS(fmu_enter_initialization(M));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER_FUNCTION(fmi2ExitInitializationMode);
    LOG_CALL("fmi2ExitInitializationMode()");
    return STATUS(fmu_exit_initialization(M));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER_FUNCTION(fmi2Terminate);
    LOG_CALL("fmi2Terminate()");
    return STATUS(fmu_terminate(M));
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER_FUNCTION(fmi2Reset);
    LOG_CALL("fmi2Reset()");
    return STATUS(fmu_reset(M));
}

/* ---------------------------------------------------------------------------------------------
 * Getting and setting values
 */
/* The core keeps every value as a double; these convert from and to the FMI type of a call:
 * FMU_REAL is fmi2Real, FMU_INTEGER fmi2Integer, FMU_BOOLEAN fmi2Boolean. */
static double value_at(fmu_type type, const void *value, size_t i) {
    if (type == FMU_REAL) return ((const fmi2Real *)value)[i];
    if (type == FMU_INTEGER) return (double)((const fmi2Integer *)value)[i];
    return ((const fmi2Boolean *)value)[i] ? 1.0 : 0.0;
}

static void put_value(fmu_type type, void *value, size_t i, double v) {
    if (type == FMU_REAL) ((fmi2Real *)value)[i] = v;
    else if (type == FMU_INTEGER) ((fmi2Integer *)value)[i] = to_integer(v);
    else ((fmi2Boolean *)value)[i] = (v == v && v != 0.0) ? fmi2True : fmi2False;
}

/* fmi2Get<type> after its mask check: log the call, check the arrays, read each value. */
static fmi2Status get_values(fmu_instance *m, const char *function, fmu_type type,
                             const fmi2ValueReference vr[], size_t nvr, void *value) {
    size_t i;
    double v;
    fmu_log(m, FMU_OK, FMU_LOG_CALLS, "%s(nvr=%zu)", function, nvr);
    if (nvr && (!vr || !value)) return null_arrays(m, nvr);
    for (i = 0; i < nvr; i++) {
        if (fmu_get(m, type, vr[i], &v) != FMU_OK) return fmi2Error;
        put_value(type, value, i, v);
    }
    return fmi2OK;
}

/* fmi2Set<type> after its mask check: log the call, check the arrays, check every value and
 * the ordered parameter pairs they would leave, then store them all (a call with one bad value
 * stores none). */
static fmi2Status set_values(fmu_instance *m, const char *function, fmu_type type,
                             const fmi2ValueReference vr[], size_t nvr, const void *value) {
    size_t i;
    fmu_log(m, FMU_OK, FMU_LOG_CALLS, "%s(nvr=%zu)", function, nvr);
    if (nvr && (!vr || !value)) return null_arrays(m, nvr);
    fmu_begin_set(m);
    for (i = 0; i < nvr; i++) {
        if (fmu_check_set(m, type, vr[i], value_at(type, value, i)) != FMU_OK) return fmi2Error;
    }
    if (fmu_check_set_order(m) != FMU_OK) return fmi2Error;
    for (i = 0; i < nvr; i++) fmu_store(m, vr[i], value_at(type, value, i));
    return STATUS(fmu_finish_set(m));
}

#define TYPED_GET(type, core_type)                                                               \
    fmi2Status fmi2Get##type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,        \
                             fmi2##type value[]) {                                               \
        ENTER_FUNCTION(fmi2Get##type);                                                           \
        return get_values(M, "fmi2Get" #type, core_type, vr, nvr, value);                       \
    }
#define TYPED_SET(type, core_type)                                                               \
    fmi2Status fmi2Set##type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,        \
                             const fmi2##type value[]) {                                         \
        ENTER_FUNCTION(fmi2Set##type);                                                           \
        return set_values(M, "fmi2Set" #type, core_type, vr, nvr, value);                       \
    }

TYPED_GET(Real, FMU_REAL)
TYPED_GET(Integer, FMU_INTEGER)
TYPED_GET(Boolean, FMU_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    ENTER_FUNCTION(fmi2GetString);
    LOG_CALL("fmi2GetString(nvr=%zu)", nvr);
    if (nvr && (!vr || !value)) return null_arrays(M, nvr);
    if (nvr) return STATUS(fmu_error(M, "unknown value reference %u (no String variables)", vr[0]));
    return fmi2OK;
}

TYPED_SET(Real, FMU_REAL)
TYPED_SET(Integer, FMU_INTEGER)
TYPED_SET(Boolean, FMU_BOOLEAN)

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    ENTER_FUNCTION(fmi2SetString);
    LOG_CALL("fmi2SetString(nvr=%zu)", nvr);
    if (nvr && (!vr || !value)) return null_arrays(M, nvr);
    if (nvr) return STATUS(fmu_error(M, "unknown value reference %u (no String variables)", vr[0]));
    return fmi2OK;
}

/* ---------------------------------------------------------------------------------------------
 * FMU states
 */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER_FUNCTION(fmi2GetFMUstate);
    LOG_CALL("fmi2GetFMUstate()");
    return STATUS(fmu_state_get(M, FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER_FUNCTION(fmi2SetFMUstate);
    LOG_CALL("fmi2SetFMUstate()");
    return STATUS(fmu_state_set(M, FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER_FUNCTION(fmi2FreeFMUstate);
    LOG_CALL("fmi2FreeFMUstate()");
    return STATUS(fmu_state_free(M, FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER_FUNCTION(fmi2SerializedFMUstateSize);
    LOG_CALL("fmi2SerializedFMUstateSize()");
    return STATUS(fmu_state_size(M, FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    ENTER_FUNCTION(fmi2SerializeFMUstate);
    LOG_CALL("fmi2SerializeFMUstate(size=%zu)", size);
    return STATUS(fmu_state_serialize(M, FMUstate, (unsigned char *)serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    ENTER_FUNCTION(fmi2DeSerializeFMUstate);
    LOG_CALL("fmi2DeSerializeFMUstate(size=%zu)", size);
    return STATUS(
        fmu_state_deserialize(M, (const unsigned char *)serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    ENTER_FUNCTION(fmi2GetDirectionalDerivative);
    return not_supported(M, "directional derivatives (providesDirectionalDerivative=false)");
}

/* ---------------------------------------------------------------------------------------------
 * Co-simulation
 */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    ENTER_FUNCTION(fmi2SetRealInputDerivatives);
    return not_supported(M, "input interpolation (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    ENTER_FUNCTION(fmi2GetRealOutputDerivatives);
    return not_supported(M, "output derivatives (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER_FUNCTION(fmi2DoStep);
    LOG_CALL("fmi2DoStep(currentCommunicationPoint=%.17g, communicationStepSize=%.17g)",
             currentCommunicationPoint, communicationStepSize);
    return STATUS(fmu_do_step(M, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER_FUNCTION(fmi2CancelStep);
    return not_supported(M, "fmi2CancelStep (steps are never asynchronous)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)value;
    ENTER_FUNCTION(fmi2GetStatus);
    return STATUS(fmu_error(M, "status kind %d is not available (steps are never pending)", s));
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTER_FUNCTION(fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime) {
        return STATUS(fmu_error(M, "status kind %d is not a Real status", s));
    }
    if (!value) return STATUS(fmu_error(M, "value is NULL"));
    *value = fmu_time(M);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    ENTER_FUNCTION(fmi2GetIntegerStatus);
    return STATUS(fmu_error(M, "status kind %d is not an Integer status", s));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTER_FUNCTION(fmi2GetBooleanStatus);
    if (s != fmi2Terminated) {
        return STATUS(fmu_error(M, "status kind %d is not a Boolean status", s));
    }
    if (!value) return STATUS(fmu_error(M, "value is NULL"));
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    ENTER_FUNCTION(fmi2GetStringStatus);
    return STATUS(fmu_error(M, "status kind %d is not available (steps are never pending)", s));
}

/* ---------------------------------------------------------------------------------------------
 * Model exchange: not provided
 */
#define MODEL_EXCHANGE_ONLY(name)                                                                \
    if (!fmu_is_live(M) || !fmu_allowed(M, ~0u, #name)) return fmi2Error;                      \
    return STATUS(fmu_error(M, "illegal call sequence: model exchange (" #name ") on a "        \
                               "co-simulation instance; this FMU supports co-simulation only"))

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    MODEL_EXCHANGE_ONLY(fmi2EnterEventMode);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    (void)fmi2eventInfo;
    MODEL_EXCHANGE_ONLY(fmi2NewDiscreteStates);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    MODEL_EXCHANGE_ONLY(fmi2EnterContinuousTimeMode);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    MODEL_EXCHANGE_ONLY(fmi2CompletedIntegratorStep);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    MODEL_EXCHANGE_ONLY(fmi2SetTime);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    MODEL_EXCHANGE_ONLY(fmi2SetContinuousStates);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives;
    (void)nx;
    MODEL_EXCHANGE_ONLY(fmi2GetDerivatives);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    (void)ni;
    MODEL_EXCHANGE_ONLY(fmi2GetEventIndicators);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x;
    (void)nx;
    MODEL_EXCHANGE_ONLY(fmi2GetContinuousStates);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal;
    (void)nx;
    MODEL_EXCHANGE_ONLY(fmi2GetNominalsOfContinuousStates);
}
