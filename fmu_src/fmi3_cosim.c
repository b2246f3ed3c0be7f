/* FMI 3.0 co-simulation entry points over the generic core (fmu_core.c).
 *
 * The same core, variable table and CasADi code as the FMI 2.0 build; models/fmu/build.py compiles
 * this file instead of fmi2_cosim.c when FMI_VERSION is 3. Every entry point first checks that
 * the instance is alive and that the call is allowed in its present mode (the masks below, from
 * the FMI 3.0 co-simulation state machine, FMI 3.0 sections 2.3 and 4.2), logs the call under
 * "logCalls", converts the types and calls the core.
 *
 * This FMU has no event mode (hasEventMode=false: eventModeUsed must be false), no structural
 * parameters, no clocks and no intermediate update, so the calls that only exist under those
 * conditions are illegal call sequences here. Model-exchange and scheduled-execution functions
 * exist because importers look them all up; they return fmi3Error with a log message.
 */
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_entry_points.h"
#include "fmu_core.h"

#if FMI_VERSION != 3
#error "fmi3_cosim.c is the FMI 3.0 layer: FMI_VERSION must be 3"
#endif

#define STEP_MODE FMU_STEP_COMPLETE
#define STEP_DISCARDED FMU_STEP_FAILED

#define ANY_INSTANCE                                                                             \
    (FMU_INSTANTIATED | FMU_CONFIGURATION | FMU_INITIALIZATION | FMU_EVENT_MODE | STEP_MODE |   \
     FMU_INTERMEDIATE_UPDATE | FMU_RECONFIGURATION | STEP_DISCARDED | FMU_TERMINATED |          \
     FMU_ERROR_MODE)
#define STATE_SETABLE                                                                            \
    (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_EVENT_MODE | STEP_MODE | STEP_DISCARDED |      \
     FMU_TERMINATED | FMU_ERROR_MODE)
#define INITIALIZED (FMU_EVENT_MODE | STEP_MODE | STEP_DISCARDED)

#define MASK_fmi3SetDebugLogging ANY_INSTANCE
#define MASK_fmi3Reset (ANY_INSTANCE & ~FMU_INTERMEDIATE_UPDATE)
#define MASK_fmi3EnterInitializationMode FMU_INSTANTIATED
#define MASK_fmi3ExitInitializationMode FMU_INITIALIZATION
#define MASK_fmi3EnterEventMode STEP_MODE /* and eventModeUsed */
#define MASK_fmi3Terminate INITIALIZED
#define MASK_GET                                                                                 \
    (FMU_INITIALIZATION | INITIALIZED | FMU_INTERMEDIATE_UPDATE | FMU_TERMINATED | FMU_ERROR_MODE)
#define MASK_SET                                                                                 \
    (FMU_INSTANTIATED | FMU_CONFIGURATION | FMU_INITIALIZATION | FMU_EVENT_MODE | STEP_MODE |   \
     FMU_INTERMEDIATE_UPDATE | FMU_RECONFIGURATION)
#define MASK_DEPENDENCIES (FMU_INITIALIZATION | INITIALIZED | FMU_TERMINATED | FMU_ERROR_MODE)
#define MASK_STATE STATE_SETABLE
#define MASK_DERIVATIVES (FMU_INITIALIZATION | INITIALIZED | FMU_TERMINATED)
#define MASK_fmi3EnterConfigurationMode (FMU_INSTANTIATED | STEP_MODE | FMU_EVENT_MODE)
#define MASK_fmi3ExitConfigurationMode (FMU_CONFIGURATION | FMU_RECONFIGURATION)
#define MASK_CLOCKS FMU_EVENT_MODE
#define MASK_fmi3EnterStepMode FMU_EVENT_MODE
#define MASK_fmi3GetOutputDerivatives (STEP_MODE | STEP_DISCARDED | FMU_TERMINATED | FMU_ERROR_MODE)
#define MASK_fmi3DoStep STEP_MODE

#define M ((fmu_instance *)instance)

#define ENTER(name, mask)                                                                        \
    if (!fmu_is_live(M) || !fmu_allowed(M, (mask), #name)) return fmi3Error

#define LOG_CALL(...) fmu_log(M, FMU_OK, FMU_LOG_CALLS, __VA_ARGS__)

#define STATUS(call) ((fmi3Status)(call))

static void log_fmi3(const fmu_host *host, const char *instance_name, fmu_status status,
                     const char *category, const char *message) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)host->logger;
    (void)instance_name;
    logger(host->environment, (fmi3Status)status, category, message);
}

static void host_for(fmu_host *host, fmi3InstanceEnvironment environment,
                     fmi3LogMessageCallback logMessage) {
    host->log = logMessage ? log_fmi3 : NULL;
    host->logger = (void (*)(void))logMessage;
    host->environment = environment;
    host->allocate = calloc;
    host->deallocate = free;
}

static fmi3Instance refuse_instantiation(fmi3String instanceName,
                                         fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback logMessage, const char *message) {
    fmu_host host;
    host_for(&host, environment, logMessage);
    if (host.log) {
        host.log(&host, instanceName ? instanceName : "?", FMU_ERROR, "logStatusError", message);
    }
    return NULL;
}

static fmi3Status not_supported(fmu_instance *m, const char *what) {
    return STATUS(fmu_error(m, "%s is not supported by this FMU", what));
}

static fmi3Status illegal(fmu_instance *m, const char *why) {
    return STATUS(fmu_error(m, "illegal call sequence: %s", why));
}

static fmi3Status null_arrays(fmu_instance *m, size_t nvr) {
    return STATUS(fmu_error(m, "valueReferences[] or values[] is NULL with nValueReferences = %zu",
                            nvr));
}

/* Every variable is a scalar: nValues must equal nValueReferences. */
static int bad_counts(fmu_instance *m, const void *vr, const void *values, size_t nvr,
                      size_t nValues) {
    if (nvr && (!vr || !values)) {
        null_arrays(m, nvr);
        return 1;
    }
    if (nValues != nvr) {
        fmu_error(m, "nValues = %zu but nValueReferences = %zu (all variables are scalars)",
                  nValues, nvr);
        return 1;
    }
    return 0;
}

static fmi3Int32 to_int32(double v) {
    if (!(v == v)) return 0;
    if (v >= (double)INT_MAX) return INT_MAX;
    if (v <= (double)INT_MIN) return INT_MIN;
    return (fmi3Int32)floor(v + 0.5);
}

/* ---------------------------------------------------------------------------------------------
 * Common functions
 */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ENTER(fmi3SetDebugLogging, MASK_fmi3SetDebugLogging);
    LOG_CALL("fmi3SetDebugLogging(loggingOn=%d, nCategories=%zu)", loggingOn, nCategories);
    return STATUS(fmu_set_debug_logging(M, loggingOn, nCategories, categories));
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage,
                                "fmi3InstantiateModelExchange: this FMU supports co-simulation "
                                "only");
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    fmu_host host;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* mightReturnEarlyFromDoStep=false: doStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        return refuse_instantiation(instanceName, instanceEnvironment, logMessage,
                                    "fmi3InstantiateCoSimulation: eventModeUsed = true but this "
                                    "FMU has no event mode (hasEventMode=false)");
    }
    if (nRequiredIntermediateVariables) {
        return refuse_instantiation(instanceName, instanceEnvironment, logMessage,
                                    "fmi3InstantiateCoSimulation: this FMU provides no "
                                    "intermediate update (providesIntermediateUpdate=false)");
    }
    host_for(&host, instanceEnvironment, logMessage);
    /* FMI 3.0: "If loggingOn = fmi3True, then all <LogCategories> are enabled." */
    return (fmi3Instance)fmu_instantiate("fmi3InstantiateCoSimulation", instanceName,
                                         instantiationToken, &host,
                                         loggingOn ? FMU_LOG_ALL : FMU_LOG_WITH_LOGGING_OFF);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return refuse_instantiation(instanceName, instanceEnvironment, logMessage,
                                "fmi3InstantiateScheduledExecution: this FMU supports "
                                "co-simulation only");
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (!fmu_is_live(M)) return;
    fmu_allowed(M, ~0u, "fmi3FreeInstance");
    LOG_CALL("fmi3FreeInstance()");
    fmu_free(M);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    ENTER(fmi3EnterInitializationMode, MASK_fmi3EnterInitializationMode);
    LOG_CALL("fmi3EnterInitializationMode(startTime=%.17g, stopTimeDefined=%d, stopTime=%.17g)",
             startTime, stopTimeDefined, stopTime);
    if (fmu_setup(M, startTime, stopTimeDefined, stopTime) != FMU_OK) return fmi3Error;
    return STATUS(fmu_enter_initialization(M));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER(fmi3ExitInitializationMode, MASK_fmi3ExitInitializationMode);
    LOG_CALL("fmi3ExitInitializationMode()");
    return STATUS(fmu_exit_initialization(M));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ENTER(fmi3EnterEventMode, MASK_fmi3EnterEventMode);
    return illegal(M, "the instance has no event mode (eventModeUsed = false)");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER(fmi3Terminate, MASK_fmi3Terminate);
    LOG_CALL("fmi3Terminate()");
    return STATUS(fmu_terminate(M));
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER(fmi3Reset, MASK_fmi3Reset);
    LOG_CALL("fmi3Reset()");
    return STATUS(fmu_reset(M));
}

/* ---------------------------------------------------------------------------------------------
 * Getting and setting values: Float64, Int32 and Boolean variables
 */
/* The core keeps every value as a double; these convert from and to the FMI type of a call:
 * FMU_REAL is fmi3Float64, FMU_INTEGER fmi3Int32, FMU_BOOLEAN fmi3Boolean. */
static double value_at(fmu_type type, const void *values, size_t i) {
    if (type == FMU_REAL) return ((const fmi3Float64 *)values)[i];
    if (type == FMU_INTEGER) return (double)((const fmi3Int32 *)values)[i];
    return ((const fmi3Boolean *)values)[i] ? 1.0 : 0.0;
}

static void put_value(fmu_type type, void *values, size_t i, double v) {
    if (type == FMU_REAL) ((fmi3Float64 *)values)[i] = v;
    else if (type == FMU_INTEGER) ((fmi3Int32 *)values)[i] = to_int32(v);
    else ((fmi3Boolean *)values)[i] = (v == v && v != 0.0) ? fmi3True : fmi3False;
}

/* fmi3Get<type> after its mask check: log the call, check the counts, read each value (`time`
 * too, as Float64). */
static fmi3Status get_values(fmu_instance *m, const char *function, fmu_type type,
                             const fmi3ValueReference vr[], size_t nvr, void *values,
                             size_t nValues) {
    size_t i;
    double v;
    fmu_log(m, FMU_OK, FMU_LOG_CALLS, "%s(nValueReferences=%zu)", function, nvr);
    if (bad_counts(m, vr, values, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        if (type == FMU_REAL && vr[i] == MODEL_VR_TIME) v = fmu_time(m);
        else if (fmu_get(m, type, vr[i], &v) != FMU_OK) return fmi3Error;
        put_value(type, values, i, v);
    }
    return fmi3OK;
}

/* fmi3Set<type> after its mask check: log the call, check the counts, check every value and
 * the ordered parameter pairs they would leave, then store them all (a call with one bad value
 * stores none). */
static fmi3Status set_values(fmu_instance *m, const char *function, fmu_type type,
                             const fmi3ValueReference vr[], size_t nvr, const void *values,
                             size_t nValues) {
    size_t i;
    fmu_log(m, FMU_OK, FMU_LOG_CALLS, "%s(nValueReferences=%zu)", function, nvr);
    if (bad_counts(m, vr, values, nvr, nValues)) return fmi3Error;
    fmu_begin_set(m);
    for (i = 0; i < nvr; i++) {
        if (type == FMU_REAL && vr[i] == MODEL_VR_TIME) {
            return STATUS(fmu_error(m, "'time' (value reference %u) is the independent variable "
                                       "and cannot be set", MODEL_VR_TIME));
        }
        if (fmu_check_set(m, type, vr[i], value_at(type, values, i)) != FMU_OK) return fmi3Error;
    }
    if (fmu_check_set_order(m) != FMU_OK) return fmi3Error;
    for (i = 0; i < nvr; i++) fmu_store(m, vr[i], value_at(type, values, i));
    return STATUS(fmu_finish_set(m));
}

#define TYPED_GET(type, core_type)                                                               \
    fmi3Status fmi3Get##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, fmi3##type values[], size_t nValues) {    \
        ENTER(fmi3Get##type, MASK_GET);                                                          \
        return get_values(M, "fmi3Get" #type, core_type, valueReferences, nValueReferences,     \
                          values, nValues);                                                      \
    }
#define TYPED_SET(type, core_type)                                                               \
    fmi3Status fmi3Set##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const fmi3##type values[],                \
                             size_t nValues) {                                                   \
        ENTER(fmi3Set##type, MASK_SET);                                                          \
        return set_values(M, "fmi3Set" #type, core_type, valueReferences, nValueReferences,     \
                          values, nValues);                                                      \
    }

TYPED_GET(Float64, FMU_REAL)
TYPED_GET(Int32, FMU_INTEGER)
TYPED_GET(Boolean, FMU_BOOLEAN)
TYPED_SET(Float64, FMU_REAL)
TYPED_SET(Int32, FMU_INTEGER)
TYPED_SET(Boolean, FMU_BOOLEAN)

/* ---------------------------------------------------------------------------------------------
 * Types this FMU has no variables of: an empty call succeeds, any value reference is an error.
 */
static fmi3Status foreign(fmu_instance *m, const fmi3ValueReference vr[], size_t nvr,
                          const void *values, const char *type_name) {
    if (nvr && (!vr || !values)) return null_arrays(m, nvr);
    if (nvr) return STATUS(fmu_foreign_type(m, vr[0], type_name));
    return fmi3OK;
}

#define FOREIGN_GET(type)                                                                        \
    fmi3Status fmi3Get##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, fmi3##type values[], size_t nValues) {    \
        (void)nValues;                                                                           \
        ENTER(fmi3Get##type, MASK_GET);                                                          \
        return foreign(M, valueReferences, nValueReferences, values, #type);                     \
    }
#define FOREIGN_SET(type)                                                                        \
    fmi3Status fmi3Set##type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const fmi3##type values[],                \
                             size_t nValues) {                                                   \
        (void)nValues;                                                                           \
        ENTER(fmi3Set##type, MASK_SET);                                                          \
        return foreign(M, valueReferences, nValueReferences, values, #type);                     \
    }

FOREIGN_GET(Float32)
FOREIGN_GET(Int8)
FOREIGN_GET(UInt8)
FOREIGN_GET(Int16)
FOREIGN_GET(UInt16)
FOREIGN_GET(UInt32)
FOREIGN_GET(Int64)
FOREIGN_GET(UInt64)
FOREIGN_GET(String)
FOREIGN_SET(Float32)
FOREIGN_SET(Int8)
FOREIGN_SET(UInt8)
FOREIGN_SET(Int16)
FOREIGN_SET(UInt16)
FOREIGN_SET(UInt32)
FOREIGN_SET(Int64)
FOREIGN_SET(UInt64)
FOREIGN_SET(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueSizes;
    (void)nValues;
    ENTER(fmi3GetBinary, MASK_GET);
    return foreign(M, valueReferences, nValueReferences, values, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)nValues;
    ENTER(fmi3SetBinary, MASK_SET);
    return foreign(M, valueReferences, nValueReferences, values, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    ENTER(fmi3GetClock, MASK_CLOCKS);
    return foreign(M, valueReferences, nValueReferences, values, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    ENTER(fmi3SetClock, MASK_CLOCKS);
    return foreign(M, valueReferences, nValueReferences, values, "Clock");
}

/* ---------------------------------------------------------------------------------------------
 * Variable dependencies, FMU states, derivatives
 */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    ENTER(fmi3GetNumberOfVariableDependencies, MASK_DEPENDENCIES);
    return not_supported(M, "dependency queries (providesPerElementDependencies=false; see "
                            "<ModelStructure>)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    ENTER(fmi3GetVariableDependencies, MASK_DEPENDENCIES);
    return not_supported(M, "dependency queries (providesPerElementDependencies=false; see "
                            "<ModelStructure>)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(fmi3GetFMUState, MASK_STATE);
    LOG_CALL("fmi3GetFMUState()");
    return STATUS(fmu_state_get(M, FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ENTER(fmi3SetFMUState, MASK_STATE);
    LOG_CALL("fmi3SetFMUState()");
    return STATUS(fmu_state_set(M, FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(fmi3FreeFMUState, MASK_STATE);
    LOG_CALL("fmi3FreeFMUState()");
    return STATUS(fmu_state_free(M, FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    ENTER(fmi3SerializedFMUStateSize, MASK_STATE);
    LOG_CALL("fmi3SerializedFMUStateSize()");
    return STATUS(fmu_state_size(M, FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    ENTER(fmi3SerializeFMUState, MASK_STATE);
    LOG_CALL("fmi3SerializeFMUState(size=%zu)", size);
    return STATUS(fmu_state_serialize(M, FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    ENTER(fmi3DeserializeFMUState, MASK_STATE);
    LOG_CALL("fmi3DeserializeFMUState(size=%zu)", size);
    return STATUS(fmu_state_deserialize(M, serializedState, size, FMUState));
}

/* The two derivative functions share a signature; neither is provided. */
#define NO_DERIVATIVE(kind, what, flag)                                                        \
    fmi3Status fmi3Get##kind##Derivative(                                                      \
        fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,          \
        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],           \
        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {                        \
        (void)unknowns;                                                                        \
        (void)nUnknowns;                                                                       \
        (void)knowns;                                                                          \
        (void)nKnowns;                                                                         \
        (void)seed;                                                                            \
        (void)nSeed;                                                                           \
        (void)sensitivity;                                                                     \
        (void)nSensitivity;                                                                    \
        ENTER(fmi3Get##kind##Derivative, MASK_DERIVATIVES);                                    \
        return not_supported(M, what " derivatives (" flag "=false)");                         \
    }

NO_DERIVATIVE(Directional, "directional", "providesDirectionalDerivatives")
NO_DERIVATIVE(Adjoint, "adjoint", "providesAdjointDerivatives")

/* ---------------------------------------------------------------------------------------------
 * Configuration, clocks and discrete states: need structural parameters or an event mode
 */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    ENTER(fmi3EnterConfigurationMode, MASK_fmi3EnterConfigurationMode);
    return illegal(M, "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    ENTER(fmi3ExitConfigurationMode, MASK_fmi3ExitConfigurationMode);
    return illegal(M, "this FMU has no structural parameters");
}

#define NO_CLOCKS(name)                                                                          \
    ENTER(name, MASK_CLOCKS);                                                                    \
    return illegal(M, "this FMU has no clocks")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    NO_CLOCKS(fmi3GetIntervalDecimal);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    NO_CLOCKS(fmi3GetIntervalFraction);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NO_CLOCKS(fmi3GetShiftDecimal);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NO_CLOCKS(fmi3GetShiftFraction);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    NO_CLOCKS(fmi3SetIntervalDecimal);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NO_CLOCKS(fmi3SetIntervalFraction);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NO_CLOCKS(fmi3SetShiftDecimal);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NO_CLOCKS(fmi3SetShiftFraction);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    ENTER(fmi3EvaluateDiscreteStates, FMU_EVENT_MODE);
    return illegal(M, "the instance has no event mode (eventModeUsed = false)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    ENTER(fmi3UpdateDiscreteStates, FMU_EVENT_MODE);
    return illegal(M, "the instance has no event mode (eventModeUsed = false)");
}

/* ---------------------------------------------------------------------------------------------
 * Co-simulation
 */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ENTER(fmi3EnterStepMode, MASK_fmi3EnterStepMode);
    return illegal(M, "the instance has no event mode (eventModeUsed = false)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    ENTER(fmi3GetOutputDerivatives, MASK_fmi3GetOutputDerivatives);
    return not_supported(M, "output derivatives (maxOutputDerivativeOrder=0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi3DoStep, MASK_fmi3DoStep);
    LOG_CALL("fmi3DoStep(currentCommunicationPoint=%.17g, communicationStepSize=%.17g)",
             currentCommunicationPoint, communicationStepSize);
    status = STATUS(fmu_do_step(M, currentCommunicationPoint, communicationStepSize));
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = fmu_time(M);
    return status;
}

/* ---------------------------------------------------------------------------------------------
 * Model exchange and scheduled execution: not provided
 */
#define OTHER_INTERFACE(name, interface)                                                         \
    if (!fmu_is_live(M) || !fmu_allowed(M, ~0u, #name)) return fmi3Error;                      \
    return illegal(M, interface " (" #name ") on a co-simulation instance; this FMU supports " \
                                "co-simulation only")

#define MODEL_EXCHANGE_ONLY(name) OTHER_INTERFACE(name, "model exchange")

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    MODEL_EXCHANGE_ONLY(fmi3EnterContinuousTimeMode);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    MODEL_EXCHANGE_ONLY(fmi3CompletedIntegratorStep);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    MODEL_EXCHANGE_ONLY(fmi3SetTime);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    MODEL_EXCHANGE_ONLY(fmi3SetContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    MODEL_EXCHANGE_ONLY(fmi3GetContinuousStateDerivatives);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    MODEL_EXCHANGE_ONLY(fmi3GetEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    MODEL_EXCHANGE_ONLY(fmi3GetContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    MODEL_EXCHANGE_ONLY(fmi3GetNominalsOfContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    MODEL_EXCHANGE_ONLY(fmi3GetNumberOfEventIndicators);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    MODEL_EXCHANGE_ONLY(fmi3GetNumberOfContinuousStates);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    OTHER_INTERFACE(fmi3ActivateModelPartition, "scheduled execution");
}
