/* The FMI-version-independent core: instance, modes, variables, stepping, FMU states.
 *
 * Semantics (the Python reference StepModel.simulate follows the same; models/README.md §5):
 * - exitInitializationMode checks the ordered parameter pairs, then evaluates (x, c) = init(p)
 *   and y = step(x, u, p, c).y without advancing x: the outputs at the start time.
 * - The internal steps lie on the grid startTime + k step_size. doStep(t, h) takes any
 *   0 <= h <= MODEL_MAX_STEP_SIZE; t must meet the end of the previous step (MODEL_TIME_TOLERANCE
 *   of |t| plus MODEL_GRID_TOLERANCE of a step), and t + h must not pass a defined stop time
 *   by more than that tolerance at it. The FMU keeps its own time as startTime plus the sum
 *   of the steps' h, held as the time since the last grid point reached (since_grid),
 *   so the rounding of a master's t (t += h at any start time) never adds or drops a grid
 *   point. doStep runs step(x, u, p, c) once for every grid time in that own time's
 *   (T, T + h] (MODEL_GRID_TOLERANCE of a step, plus four ulps of t: the rounding of a master
 *   that passes differences of its t0 + k h) with the inputs held; afterwards y is the y of
 *   the last call, i.e. after the k-th internal step
 *   y_k = step(x_k, u_k).y, held until the next internal step. Outputs at a communication point
 *   therefore never depend on inputs set at that point. Before each internal step the model's
 *   "inputs held" flag (MODEL_HELD_FLAG, if any) says whether it is the first of the call.
 * - A tunable parameter set in step mode re-evaluates c = init(p).c and keeps x.
 * - An error that left the instance unchanged (illegal call sequence, unknown value reference,
 *   value out of range, unordered pair, rejected step) does not change the mode; a failed
 *   evaluation of the model puts the instance in the Error mode.
 */
#include <float.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#else
#include <pthread.h>
#endif

#include "fmu_core.h"
#include "model_variables.h"

#define SERIAL_VERSION 3u
#define SERIAL_MAGIC "CASFMUST"
#define SERIAL_HEADER 80u
#define SERIAL_VALUES (MODEL_N_X + MODEL_N_C + MODEL_N_U + MODEL_N_P + MODEL_N_Y)
#define SERIAL_SIZE ((size_t)SERIAL_HEADER + 8u * (size_t)SERIAL_VALUES + 8u)
#define SNAPSHOT_MAGIC 0x31534d464d554d46ull
#define MESSAGE_SIZE 1024

typedef struct {
    unsigned mode;
    int outputs_current; /* y belongs to the present x, u, p, c (matters in initialization) */
    int stop_defined;
    double since_grid; /* the FMU's own time since the last grid point it reached: the sum of
                        * the steps' h less the grid points' step sizes (s) */
    double start_time;
    double stop_time;
    double end_time; /* end of the last communication step (the start time before the first) */
    double x[FMU_LEN(MODEL_N_X)];
    double c[FMU_LEN(MODEL_N_C)];
    double u[FMU_LEN(MODEL_N_U)];
    double p[FMU_LEN(MODEL_N_P)];
    double y[FMU_LEN(MODEL_N_Y)];
} fmu_state;

typedef struct {
    uint64_t magic;
    uint64_t model;
    fmu_state s;
} fmu_snapshot;

struct fmu_instance {
    fmu_host host;
    char *name;
    const char *function; /* the entry point being served, for messages */
    unsigned log_mask;
    int c_stale;
    int init_mem;
    int step_mem;
    fmu_state s;
    double p_set[FMU_LEN(MODEL_N_P)]; /* the parameters a set call would leave (checked first) */
    double x_next[FMU_LEN(MODEL_N_X)];
    const double *arg[FMU_LEN(MODEL_SZ_ARG)];
    double *res[FMU_LEN(MODEL_SZ_RES)];
    fmu_casadi_int iw[FMU_LEN(MODEL_SZ_IW)];
    double w[FMU_LEN(MODEL_SZ_W)];
};

static const char *const category_names[] = {FMU_LOG_NAMES};
#define N_CATEGORIES (sizeof category_names / sizeof category_names[0])

/* The modes this FMU can be in (of either version): the only ones a restored state may hold. */
#define REACHABLE_MODES                                                                          \
    (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP_COMPLETE | FMU_TERMINATED | FMU_ERROR_MODE)

#if FMI_VERSION == 3
static const char *const type_names[] = {"Float64", "Int32", "Boolean"};
#else
static const char *const type_names[] = {"Real", "Integer", "Boolean"};
#endif

/* ---------------------------------------------------------------------------------------------
 * Live instances. The one process-wide variable of the layer: it holds no model state, only the
 * addresses of the instances alive, in an open-addressing hash set (linear probing, at most
 * half full, freed with the last instance), so that checking a pointer costs the same with one
 * or 100,000 instances alive, and a call on a freed or foreign pointer (a double
 * fmi2FreeInstance, say) is refused without reading the memory it points to. The set belongs to
 * no instance, so it lives in memory of the C library's malloc, not of an importer's callbacks.
 */
static fmu_instance **live_slots;
static size_t live_capacity; /* 0 or a power of two */
static size_t live_count;

#if defined(_WIN32)
static SRWLOCK live_lock = SRWLOCK_INIT;
#define LOCK_LIVE() AcquireSRWLockExclusive(&live_lock)
#define UNLOCK_LIVE() ReleaseSRWLockExclusive(&live_lock)
#else
static pthread_mutex_t live_lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK_LIVE() pthread_mutex_lock(&live_lock)
#define UNLOCK_LIVE() pthread_mutex_unlock(&live_lock)
#endif

static size_t live_home(const fmu_instance *m, size_t capacity) {
    uint64_t key = (uint64_t)(uintptr_t)m;
    key = (key ^ (key >> 29)) * 0x9e3779b97f4a7c15ull;
    return (size_t)(key >> 32) & (capacity - 1);
}

/* The slot holding m, or the empty slot where it would go (the lock held, the set not empty). */
static size_t live_slot(const fmu_instance *m) {
    size_t i = live_home(m, live_capacity);
    while (live_slots[i] && live_slots[i] != m) i = (i + 1) & (live_capacity - 1);
    return i;
}

int fmu_is_live(const fmu_instance *m) {
    int live;
    if (!m) return 0;
    LOCK_LIVE();
    live = live_capacity && live_slots[live_slot(m)] == m;
    UNLOCK_LIVE();
    return live;
}

/* Grow the set to hold one more instance at most half full; 0 when out of memory. */
static int live_reserve(void) {
    fmu_instance **old = live_slots;
    size_t old_capacity = live_capacity, capacity, i;
    if (2 * (live_count + 1) <= live_capacity) return 1;
    capacity = live_capacity ? 2 * live_capacity : 64;
    live_slots = (fmu_instance **)calloc(capacity, sizeof *live_slots);
    if (!live_slots) {
        live_slots = old;
        return 0;
    }
    live_capacity = capacity;
    for (i = 0; i < old_capacity; i++) {
        if (old[i]) live_slots[live_slot(old[i])] = old[i];
    }
    free(old);
    return 1;
}

static int add_live(fmu_instance *m) {
    int added;
    LOCK_LIVE();
    added = live_reserve();
    if (added) {
        live_slots[live_slot(m)] = m;
        live_count++;
    }
    UNLOCK_LIVE();
    return added;
}

/* Remove m (backward-shift deletion keeps every probe sequence unbroken); 0 if m is not live. */
static int remove_live(fmu_instance *m) {
    size_t hole, j, home, mask;
    int found = 0;
    LOCK_LIVE();
    if (live_capacity && live_slots[hole = live_slot(m)] == m) {
        found = 1;
        mask = live_capacity - 1;
        for (j = (hole + 1) & mask; live_slots[j]; j = (j + 1) & mask) {
            home = live_home(live_slots[j], live_capacity);
            /* the entry at j may fill the hole unless its home lies cyclically in (hole, j] */
            if (hole <= j ? (home <= hole || home > j) : (home <= hole && home > j)) {
                live_slots[hole] = live_slots[j];
                hole = j;
            }
        }
        live_slots[hole] = NULL;
        if (--live_count == 0) {
            free(live_slots);
            live_slots = NULL;
            live_capacity = 0;
        }
    }
    UNLOCK_LIVE();
    return found;
}

/* ---------------------------------------------------------------------------------------------
 * Logging
 */
static const char *category_name(unsigned category) {
    size_t i;
    for (i = 0; i < N_CATEGORIES; i++) {
        if (category == 1u << i) return category_names[i];
    }
    return FMU_LOG_ALL_NAME;
}

static void vlog(const fmu_instance *m, fmu_status status, unsigned category, const char *format,
                 va_list args) {
    char message[MESSAGE_SIZE];
    vsnprintf(message, sizeof message, format, args);
    m->host.log(&m->host, m->name, status, category_name(category), message);
}

int fmu_logs(const fmu_instance *m, unsigned category) {
    return (m->log_mask & category) && m->host.log;
}

void fmu_log(const fmu_instance *m, fmu_status status, unsigned category, const char *format,
             ...) {
    va_list args;
    if (!fmu_logs(m, category)) return;
    va_start(args, format);
    vlog(m, status, category, format, args);
    va_end(args);
}

fmu_status fmu_error(const fmu_instance *m, const char *format, ...) {
    char message[MESSAGE_SIZE];
    va_list args;
    if (!fmu_logs(m, FMU_LOG_ERROR)) return FMU_ERROR;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    fmu_log(m, FMU_ERROR, FMU_LOG_ERROR, "%s: %s", m->function ? m->function : "FMU", message);
    return FMU_ERROR;
}

static void host_error(const fmu_host *host, const char *name, const char *format, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void host_error(const fmu_host *host, const char *name, const char *format, ...) {
    char message[MESSAGE_SIZE];
    va_list args;
    if (!host->log) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    host->log(host, name, FMU_ERROR, FMU_LOG_ERROR_NAME, message);
}

fmu_status fmu_set_debug_logging(fmu_instance *m, int on, size_t n,
                                 const char *const categories[]) {
    unsigned bits = 0;
    size_t i, k;
    if (n == 0) {
        m->log_mask = on ? FMU_LOG_ALL : 0u;
        return FMU_OK;
    }
    if (!categories) return fmu_error(m, "categories[] is NULL but nCategories = %zu", n);
    for (i = 0; i < n; i++) {
        if (!categories[i]) return fmu_error(m, "categories[%zu] is NULL", i);
        if (strcmp(categories[i], FMU_LOG_ALL_NAME) == 0) {
            bits |= FMU_LOG_ALL;
            continue;
        }
        for (k = 0; k < N_CATEGORIES && strcmp(categories[i], category_names[k]) != 0; k++) {
        }
        if (k == N_CATEGORIES) {
            return fmu_error(m, "unknown log category '%s' (known: %s)", categories[i],
                             FMU_LOG_KNOWN);
        }
        bits |= 1u << k;
    }
    m->log_mask = on ? (m->log_mask | bits) : (m->log_mask & ~bits);
    return FMU_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Instances
 */
static void load_start_values(fmu_instance *m) {
    unsigned vr;
    memset(&m->s, 0, sizeof m->s);
    m->s.mode = FMU_INSTANTIATED;
    m->c_stale = 0;
    for (vr = 0; vr < MODEL_N_VARIABLES; vr++) {
        const fmu_variable *v = &model_variables[vr];
        if (v->causality == FMU_PARAMETER) m->s.p[v->index] = v->start;
        if (v->causality == FMU_INPUT) m->s.u[v->index] = v->start;
    }
}

typedef int work_function(fmu_casadi_int *sz_arg, fmu_casadi_int *sz_res, fmu_casadi_int *sz_iw,
                          fmu_casadi_int *sz_w);

static int work_fits(work_function *work) {
    fmu_casadi_int arg = 0, res = 0, iw = 0, w = 0;
    if (work(&arg, &res, &iw, &w)) return 0;
    return arg <= FMU_LEN(MODEL_SZ_ARG) && res <= FMU_LEN(MODEL_SZ_RES) &&
           iw <= FMU_LEN(MODEL_SZ_IW) && w <= FMU_LEN(MODEL_SZ_W);
}

fmu_instance *fmu_instantiate(const char *function, const char *name, const char *guid,
                              const fmu_host *host, unsigned log_mask) {
    fmu_instance *m;
    size_t length;
    if (!host || !host->allocate || !host->deallocate) return NULL;
    if (!name) {
        host_error(host, "?", "%s: instanceName is NULL", function);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        host_error(host, name, "%s: GUID %s does not match this FMU's %s", function,
                   guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    if (!work_fits(MODEL_INIT_WORK) || !work_fits(MODEL_STEP_WORK)) {
        host_error(host, name, "%s: CasADi work arrays larger than compiled in", function);
        return NULL;
    }
    m = (fmu_instance *)host->allocate(1, sizeof *m);
    length = strlen(name) + 1;
    if (m) m->name = (char *)host->allocate(length, 1);
    if (!m || !m->name) {
        host_error(host, name, "%s: out of memory", function);
        if (m) host->deallocate(m);
        return NULL;
    }
    memcpy(m->name, name, length);
    m->host = *host;
    m->log_mask = log_mask & FMU_LOG_ALL;
    load_start_values(m);
    if (!add_live(m)) {
        host_error(host, name, "%s: out of memory (the set of live instances)", function);
        host->deallocate(m->name);
        host->deallocate(m);
        return NULL;
    }
    m->init_mem = MODEL_INIT_CHECKOUT();
    m->step_mem = MODEL_STEP_CHECKOUT();
    return m;
}

void fmu_free(fmu_instance *m) {
    void (*deallocate)(void *);
    if (!remove_live(m)) return;
    MODEL_INIT_RELEASE(m->init_mem);
    MODEL_STEP_RELEASE(m->step_mem);
    deallocate = m->host.deallocate;
    deallocate(m->name);
    deallocate(m);
}

static const char *mode_name(unsigned mode) {
    switch (mode) {
    case FMU_INSTANTIATED: return "Instantiated";
    case FMU_INITIALIZATION: return "InitializationMode";
#if FMI_VERSION == 3
    case FMU_STEP_COMPLETE: return "StepMode";
    case FMU_STEP_FAILED: return "StepDiscarded";
#else
    case FMU_STEP_COMPLETE: return "StepComplete";
    case FMU_STEP_FAILED: return "StepFailed";
#endif
    case FMU_STEP_IN_PROGRESS: return "StepInProgress";
    case FMU_STEP_CANCELED: return "StepCanceled";
    case FMU_TERMINATED: return "Terminated";
    case FMU_ERROR_MODE: return "Error";
    case FMU_FATAL_MODE: return "Fatal";
    case FMU_EVENT_MODE: return "EventMode";
    case FMU_CONFIGURATION: return "ConfigurationMode";
    case FMU_RECONFIGURATION: return "ReconfigurationMode";
    case FMU_INTERMEDIATE_UPDATE: return "IntermediateUpdateMode";
    default: return "StartAndEnd";
    }
}

int fmu_allowed(fmu_instance *m, unsigned mask, const char *function) {
    m->function = function;
    if (m->s.mode & mask) return 1;
    fmu_error(m, "illegal call sequence (the FMU is in %s mode)", mode_name(m->s.mode));
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * Evaluation
 */
/* (x0, c) = init(p) into the given vectors (x0 not computed when NULL); nonzero on failure. */
static int eval_init_into(fmu_instance *m, const double *p, double *x0, double *c) {
    m->arg[0] = p;
    m->res[0] = x0;
    m->res[1] = c;
    return MODEL_INIT(m->arg, m->res, m->iw, m->w, m->init_mem);
}

static int eval_init(fmu_instance *m, int with_x0) {
    return eval_init_into(m, m->s.p, with_x0 ? m->s.x : NULL, m->s.c);
}

static void bind_step(fmu_instance *m) {
    const double **arg = m->arg;
#if MODEL_STEP_BRANCH_P >= 0
    *arg++ = &m->s.p[MODEL_STEP_BRANCH_P]; /* the branch the step evaluates */
#endif
    arg[0] = m->s.x;
    arg[1] = m->s.u;
    arg[2] = m->s.p;
    arg[3] = m->s.c;
    m->res[0] = m->x_next;
    m->res[1] = m->s.y;
}

static fmu_status failed(fmu_instance *m, const char *what) {
    m->s.mode = FMU_ERROR_MODE;
    return fmu_error(m, "the model's %s function failed; the FMU is in Error mode", what);
}

static fmu_status initial_outputs(fmu_instance *m) {
    if (eval_init(m, 1)) return failed(m, "init");
    bind_step(m);
    if (MODEL_STEP(m->arg, m->res, m->iw, m->w, m->step_mem)) return failed(m, "step");
    m->s.outputs_current = 1;
    m->c_stale = 0;
    return FMU_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Parameter checks, shared by setting values, the end of initialization and restoring a state.
 * `what` prefixes the message ("" or "serialized FMU state: ").
 */
static fmu_status check_value(const fmu_instance *m, const fmu_variable *v, double value,
                              const char *what) {
    if (!isfinite(value)) return fmu_error(m, "%s'%s' = %g is not finite", what, v->name, value);
    if (value < v->min || value > v->max) {
        return fmu_error(m, "%s'%s' = %.17g is outside its range [%.17g, %.17g]", what, v->name,
                         value, v->min, v->max);
    }
    return FMU_OK;
}

/* Every ordered pair (lower, upper, equal) of the model must have lower < upper in p, or
 * lower <= upper where equal is set. */
static fmu_status check_order(const fmu_instance *m, const double *p, const char *what) {
    int i;
    for (i = 0; i < MODEL_N_ORDERED; i++) {
        const fmu_variable *low = &model_variables[model_ordered[i][0]];
        const fmu_variable *high = &model_variables[model_ordered[i][1]];
        const int equal = model_ordered[i][2] != 0u;
        const double a = p[low->index], b = p[high->index];
        if (!(equal ? a <= b : a < b)) {
            return fmu_error(m, "%s'%s' = %.17g must be %s '%s' = %.17g", what, low->name, a,
                             equal ? "at most" : "below", high->name, b);
        }
    }
    return FMU_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Modes and time
 */
fmu_status fmu_setup(fmu_instance *m, double start_time, int stop_defined, double stop_time) {
    if (!isfinite(start_time)) return fmu_error(m, "startTime %g is not finite", start_time);
    if (stop_defined && !(stop_time >= start_time)) {
        return fmu_error(m, "stopTime = %.17g s is before startTime = %.17g s", stop_time,
                         start_time);
    }
    m->s.start_time = start_time;
    m->s.end_time = start_time;
    m->s.stop_defined = stop_defined != 0;
    m->s.stop_time = stop_defined ? stop_time : 0.0;
    return FMU_OK;
}

fmu_status fmu_enter_initialization(fmu_instance *m) {
    m->s.mode = FMU_INITIALIZATION;
    m->s.outputs_current = 0;
    return FMU_OK;
}

fmu_status fmu_exit_initialization(fmu_instance *m) {
    fmu_status status;
    if (check_order(m, m->s.p, "") != FMU_OK) return FMU_ERROR;
    status = initial_outputs(m);
    if (status == FMU_OK) m->s.mode = FMU_STEP_COMPLETE;
    return status;
}

fmu_status fmu_terminate(fmu_instance *m) {
    m->s.mode = FMU_TERMINATED;
    return FMU_OK;
}

fmu_status fmu_reset(fmu_instance *m) {
    load_start_values(m);
    return FMU_OK;
}

double fmu_time(const fmu_instance *m) {
    return m->s.end_time;
}

/* How far a communication point may lie from the end t of the previous step. */
static double time_tolerance(double t) {
    return MODEL_GRID_TOLERANCE * MODEL_STEP_SIZE + MODEL_TIME_TOLERANCE * fabs(t);
}

/* Whether a step ending at `end` passes a defined stop time by more than the tolerance there
 * (masters round their last point). */
static int past_stop(const fmu_state *s, double end) {
    return s->stop_defined && !(end <= s->stop_time + time_tolerance(s->stop_time));
}

/* How far before a grid point the FMU's own time may end and still reach it (s):
 * MODEL_GRID_TOLERANCE of a step plus four ulps of the master's time t. */
static double grid_slack(double t) {
    return MODEL_GRID_TOLERANCE * MODEL_STEP_SIZE + 4.0 * DBL_EPSILON * fabs(t);
}

/* The grid points a step of h reaches from the FMU's own time since_grid past the last one,
 * the master's time at its end being t; *since_grid becomes the time past the last of them. */
static uint64_t grid_points_reached(double *since_grid, double h, double t) {
    const double ahead = *since_grid + h;
    const double k = floor((ahead + grid_slack(t)) / MODEL_STEP_SIZE);
    const uint64_t count = k > 0.0 ? (uint64_t)k : 0u;
    *since_grid = count ? ahead - k * MODEL_STEP_SIZE : ahead;
    return count;
}

fmu_status fmu_do_step(fmu_instance *m, double t, double h) {
    fmu_state *s = &m->s;
    const double t_tol = time_tolerance(s->end_time);
    double end, since_grid;
    uint64_t k, count;
    if (!(fabs(t - s->end_time) <= t_tol)) {
        return fmu_error(m,
                         "currentCommunicationPoint = %.17g s but the FMU is at %.17g s, the end "
                         "of the previous communication step (tolerance %.3g s)",
                         t, s->end_time, t_tol);
    }
    if (!(h >= 0.0 && h < FMU_INF)) {
        return fmu_error(m, "communicationStepSize = %.17g s must be finite and >= 0", h);
    }
    if (h > MODEL_MAX_STEP_SIZE) {
        return fmu_error(m,
                         "communicationStepSize = %.17g s is longer than the largest step this "
                         "FMU takes in one call, %.17g s (%.0f internal steps); split it",
                         h, MODEL_MAX_STEP_SIZE, MODEL_MAX_STEP_SIZE / MODEL_STEP_SIZE);
    }
    end = t + h;
    if (past_stop(s, end)) {
        return fmu_error(m, "the step would end at %.17g s, past stopTime = %.17g s", end,
                         s->stop_time);
    }
    since_grid = s->since_grid;
    count = grid_points_reached(&since_grid, h, end);
    bind_step(m);
    for (k = 0; k < count; k++) {
#if MODEL_HELD_FLAG >= 0
        s->x[MODEL_HELD_FLAG] = k ? 1.0 : 0.0; /* 0: inputs set at this communication point */
#endif
        if (MODEL_STEP(m->arg, m->res, m->iw, m->w, m->step_mem)) return failed(m, "step");
        memcpy(s->x, m->x_next, sizeof(double) * MODEL_N_X);
    }
    s->end_time = end;
    s->since_grid = since_grid;
    return FMU_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Variables
 */
/* The variable with value reference vr if it has the type asked for, else NULL (logged). */
static const fmu_variable *lookup(const fmu_instance *m, fmu_type type, unsigned vr) {
    const fmu_variable *v;
    if (vr >= MODEL_N_VARIABLES) {
        fmu_foreign_type(m, vr, type_names[type]);
        return NULL;
    }
    v = &model_variables[vr];
    if (v->type != type) {
        fmu_error(m, "'%s' (value reference %u) is of type %s, not %s", v->name, vr,
                  type_names[v->type], type_names[type]);
        return NULL;
    }
    return v;
}

fmu_status fmu_foreign_type(const fmu_instance *m, unsigned vr, const char *type_name) {
#if FMI_VERSION == 3
    if (vr == MODEL_VR_TIME) { /* FMI 3.0's independent variable, after the table */
        return fmu_error(m, "'time' (value reference %u) is of type %s, not %s", vr,
                         type_names[FMU_REAL], type_name);
    }
#endif
    if (vr >= MODEL_N_VARIABLES) return fmu_error(m, "unknown value reference %u", vr);
    return fmu_error(m, "'%s' (value reference %u) is of type %s, not %s",
                     model_variables[vr].name, vr, type_names[model_variables[vr].type],
                     type_name);
}

void fmu_begin_set(fmu_instance *m) {
    memcpy(m->p_set, m->s.p, sizeof(double) * MODEL_N_P);
}

fmu_status fmu_check_set(fmu_instance *m, fmu_type type, unsigned vr, double value) {
    const fmu_variable *v = lookup(m, type, vr);
    if (!v) return FMU_ERROR;
    if (v->causality == FMU_OUTPUT) {
        return fmu_error(m, "'%s' (value reference %u) is an output and cannot be set", v->name,
                         vr);
    }
    if (v->causality != FMU_PARAMETER) return FMU_OK;
    if (v->variability == FMU_FIXED && !(m->s.mode & (FMU_INSTANTIATED | FMU_INITIALIZATION))) {
        return fmu_error(m, "'%s' is a fixed parameter and cannot be set after initialization",
                         v->name);
    }
    if (check_value(m, v, value, "") != FMU_OK) return FMU_ERROR;
    m->p_set[v->index] = value;
    return FMU_OK;
}

fmu_status fmu_check_set_order(const fmu_instance *m) {
    /* before step mode a pair may pass through disorder; exitInitializationMode checks it */
    if (m->s.mode != FMU_STEP_COMPLETE) return FMU_OK;
    return check_order(m, m->p_set, "");
}

void fmu_store(fmu_instance *m, unsigned vr, double value) {
    const fmu_variable *v = &model_variables[vr];
    double *slot = v->causality == FMU_PARAMETER ? &m->s.p[v->index] : &m->s.u[v->index];
    if (m->s.mode & (FMU_INSTANTIATED | FMU_INITIALIZATION)) {
        m->s.outputs_current = 0;
    } else if (v->causality == FMU_PARAMETER && *slot != value) {
        m->c_stale = 1;
    }
    *slot = value;
}

fmu_status fmu_finish_set(fmu_instance *m) {
    if (!m->c_stale) return FMU_OK;
    m->c_stale = 0;
    if (eval_init(m, 0)) return failed(m, "init");
    return FMU_OK;
}

fmu_status fmu_get(fmu_instance *m, fmu_type type, unsigned vr, double *value) {
    const fmu_variable *v = lookup(m, type, vr);
    if (!v) return FMU_ERROR;
    switch (v->causality) {
    case FMU_PARAMETER: *value = m->s.p[v->index]; break;
    case FMU_INPUT: *value = m->s.u[v->index]; break;
    default:
        if (!m->s.outputs_current && m->s.mode == FMU_INITIALIZATION &&
            initial_outputs(m) != FMU_OK) {
            return FMU_ERROR;
        }
        *value = m->s.y[v->index];
    }
    return FMU_OK;
}

/* ---------------------------------------------------------------------------------------------
 * FMU states: in memory (a copy of fmu_state) and serialized (a portable byte layout, version 3,
 * little-endian, IEEE doubles):
 *   0 magic "CASFMUST" | 8 u32 version | 12 u32 flags (1: outputs current, 2: stop time defined)
 *  16 u64 FNV-1a hash of the model GUID | 24 u32 n_x, n_c, n_u, n_p, n_y | 44 u32 mode
 *  48 f64 the FMU's own time since the last grid point reached | 56 f64 start time | 64 f64
 *  stop time | 72 f64 end of the last communication step | 80 f64 x, c, u, p, y | end u64
 *  FNV-1a hash of all bytes before it
 * A deserialized state is checked like a set (parameters in range and ordered, a mode this FMU
 * can be in, consistent times) and its c is evaluated again from its p.
 */
static uint64_t fnv1a(const unsigned char *bytes, size_t n) {
    uint64_t hash = 0xcbf29ce484222325ull;
    size_t i;
    for (i = 0; i < n; i++) {
        hash ^= bytes[i];
        hash *= 0x100000001b3ull;
    }
    return hash;
}

static uint64_t model_hash(void) {
    return fnv1a((const unsigned char *)MODEL_GUID, strlen(MODEL_GUID));
}

static const fmu_snapshot *snapshot_of(const fmu_instance *m, const void *state) {
    const fmu_snapshot *snap = (const fmu_snapshot *)state;
    if (!snap) {
        fmu_error(m, "the FMU state is NULL");
        return NULL;
    }
    if (snap->magic != SNAPSHOT_MAGIC || snap->model != model_hash()) {
        fmu_error(m, "not an FMU state of this model (freed, or from another FMU)");
        return NULL;
    }
    return snap;
}

/* The snapshot *state names (checked), or a new one stored there. */
static fmu_snapshot *snapshot_for(fmu_instance *m, void **state) {
    fmu_snapshot *snap;
    if (!state) {
        fmu_error(m, "FMUstate pointer is NULL");
        return NULL;
    }
    if (*state) return (fmu_snapshot *)snapshot_of(m, *state);
    snap = (fmu_snapshot *)m->host.allocate(1, sizeof *snap);
    if (!snap) {
        fmu_error(m, "out of memory");
        return NULL;
    }
    snap->magic = SNAPSHOT_MAGIC;
    snap->model = model_hash();
    *state = snap;
    return snap;
}

fmu_status fmu_state_get(fmu_instance *m, void **state) {
    fmu_snapshot *snap = snapshot_for(m, state);
    if (!snap) return FMU_ERROR;
    snap->s = m->s;
    return FMU_OK;
}

fmu_status fmu_state_set(fmu_instance *m, const void *state) {
    const fmu_snapshot *snap = snapshot_of(m, state);
    if (!snap) return FMU_ERROR;
    m->s = snap->s;
    m->c_stale = 0;
    return FMU_OK;
}

fmu_status fmu_state_free(fmu_instance *m, void **state) {
    fmu_snapshot *snap;
    if (!state || !*state) return FMU_OK;
    if (!snapshot_of(m, *state)) return FMU_ERROR;
    snap = (fmu_snapshot *)*state;
    snap->magic = 0;
    m->host.deallocate(snap);
    *state = NULL;
    return FMU_OK;
}

fmu_status fmu_state_size(fmu_instance *m, const void *state, size_t *size) {
    if (!size) return fmu_error(m, "size pointer is NULL");
    if (!snapshot_of(m, state)) return FMU_ERROR;
    *size = SERIAL_SIZE;
    return FMU_OK;
}

static unsigned char *put_u64(unsigned char *out, uint64_t value) {
    int i;
    for (i = 0; i < 8; i++) out[i] = (unsigned char)(value >> (8 * i));
    return out + 8;
}

static unsigned char *put_u32(unsigned char *out, uint32_t value) {
    int i;
    for (i = 0; i < 4; i++) out[i] = (unsigned char)(value >> (8 * i));
    return out + 4;
}

static unsigned char *put_doubles(unsigned char *out, const double *values, size_t n) {
    size_t i;
    uint64_t bits;
    for (i = 0; i < n; i++) {
        memcpy(&bits, &values[i], sizeof bits);
        out = put_u64(out, bits);
    }
    return out;
}

static const unsigned char *get_u64(const unsigned char *in, uint64_t *value) {
    int i;
    *value = 0;
    for (i = 0; i < 8; i++) *value |= (uint64_t)in[i] << (8 * i);
    return in + 8;
}

static const unsigned char *get_u32(const unsigned char *in, uint32_t *value) {
    int i;
    *value = 0;
    for (i = 0; i < 4; i++) *value |= (uint32_t)in[i] << (8 * i);
    return in + 4;
}

static const unsigned char *get_doubles(const unsigned char *in, double *values, size_t n) {
    size_t i;
    uint64_t bits;
    for (i = 0; i < n; i++) {
        in = get_u64(in, &bits);
        memcpy(&values[i], &bits, sizeof bits);
    }
    return in;
}

fmu_status fmu_state_serialize(fmu_instance *m, const void *state, unsigned char *bytes,
                               size_t size) {
    const fmu_snapshot *snap = snapshot_of(m, state);
    const fmu_state *s;
    unsigned char *out = bytes;
    if (!snap) return FMU_ERROR;
    if (!bytes) return fmu_error(m, "serializedState is NULL");
    if (size < SERIAL_SIZE) {
        return fmu_error(m, "buffer of %zu bytes is smaller than the %zu the state needs", size,
                         SERIAL_SIZE);
    }
    s = &snap->s;
    memcpy(out, SERIAL_MAGIC, 8);
    out = put_u32(out + 8, SERIAL_VERSION);
    out = put_u32(out, (uint32_t)((s->outputs_current ? 1u : 0u) | (s->stop_defined ? 2u : 0u)));
    out = put_u64(out, model_hash());
    out = put_u32(out, MODEL_N_X);
    out = put_u32(out, MODEL_N_C);
    out = put_u32(out, MODEL_N_U);
    out = put_u32(out, MODEL_N_P);
    out = put_u32(out, MODEL_N_Y);
    out = put_u32(out, s->mode);
    out = put_doubles(out, &s->since_grid, 1);
    out = put_doubles(out, &s->start_time, 1);
    out = put_doubles(out, &s->stop_time, 1);
    out = put_doubles(out, &s->end_time, 1);
    out = put_doubles(out, s->x, MODEL_N_X);
    out = put_doubles(out, s->c, MODEL_N_C);
    out = put_doubles(out, s->u, MODEL_N_U);
    out = put_doubles(out, s->p, MODEL_N_P);
    out = put_doubles(out, s->y, MODEL_N_Y);
    put_u64(out, fnv1a(bytes, (size_t)(out - bytes)));
    return FMU_OK;
}

/* A parsed state is one this FMU could have been in: a reachable mode, consistent times (the
 * last step ending by a defined stop time), finite outputs, parameters in range, integral where
 * they are Integer or Boolean, and ordered. */
static fmu_status check_restored(const fmu_instance *m, const fmu_state *s) {
    static const char what[] = "serialized FMU state: ";
    unsigned vr;
    if ((s->mode & (s->mode - 1)) != 0 || !(s->mode & REACHABLE_MODES)) {
        return fmu_error(m, "%smode %u (%s) is not one this FMU is ever in", what, s->mode,
                         (s->mode & (s->mode - 1)) ? "several" : mode_name(s->mode));
    }
    if (!isfinite(s->start_time) || !isfinite(s->end_time) ||
        (s->stop_defined && !(s->stop_time >= s->start_time)) ||
        past_stop(s, s->end_time) ||
        !(s->end_time >= s->start_time - time_tolerance(s->start_time)) ||
        (s->mode != FMU_ERROR_MODE &&
         !(s->since_grid >= -grid_slack(fmax(fabs(s->start_time), fabs(s->end_time))) &&
           s->since_grid < MODEL_STEP_SIZE))) {
        return fmu_error(m,
                         "%sinconsistent time: start %.17g s, stop %.17g s (defined: %d), end "
                         "of the last step %.17g s, %.17g s past the last grid point reached",
                         what, s->start_time, s->stop_time, s->stop_defined, s->end_time,
                         s->since_grid);
    }
    for (vr = 0; vr < MODEL_N_VARIABLES; vr++) {
        const fmu_variable *v = &model_variables[vr];
        if (v->causality == FMU_OUTPUT && !isfinite(s->y[v->index])) {
            return fmu_error(m, "%soutput '%s' = %g is not finite (no step of this FMU gives it)",
                             what, v->name, s->y[v->index]);
        }
    }
    for (vr = 0; vr < MODEL_N_VARIABLES; vr++) {
        const fmu_variable *v = &model_variables[vr];
        const double value = s->p[v->index];
        if (v->causality != FMU_PARAMETER) continue;
        if (check_value(m, v, value, what) != FMU_OK) return FMU_ERROR;
        if ((v->type != FMU_REAL && value != floor(value)) ||
            (v->type == FMU_BOOLEAN && value != 0.0 && value != 1.0)) {
            return fmu_error(m, "%s'%s' = %.17g is not a value of type %s", what, v->name, value,
                             type_names[v->type]);
        }
    }
    return check_order(m, s->p, what);
}

static fmu_status parse_state(const fmu_instance *m, const unsigned char *bytes, size_t size,
                              fmu_state *s) {
    static const uint32_t sizes[5] = {MODEL_N_X, MODEL_N_C, MODEL_N_U, MODEL_N_P, MODEL_N_Y};
    const unsigned char *in = bytes;
    uint32_t version, flags, n, mode;
    uint64_t hash, check;
    int i;
    if (!bytes) return fmu_error(m, "serializedState is NULL");
    if (size < SERIAL_HEADER || memcmp(bytes, SERIAL_MAGIC, 8) != 0) {
        return fmu_error(m, "not a serialized FMU state (no %s header)", SERIAL_MAGIC);
    }
    in = get_u32(in + 8, &version);
    if (version != SERIAL_VERSION) {
        return fmu_error(m, "serialized FMU state has layout version %u; this FMU reads %u",
                         (unsigned)version, SERIAL_VERSION);
    }
    in = get_u32(in, &flags);
    in = get_u64(in, &hash);
    if (hash != model_hash()) {
        return fmu_error(m, "serialized FMU state belongs to another model (GUID hash %016llx, "
                            "this FMU has %016llx)",
                         (unsigned long long)hash, (unsigned long long)model_hash());
    }
    for (i = 0; i < 5; i++) {
        in = get_u32(in, &n);
        if (n != sizes[i]) {
            return fmu_error(m, "serialized FMU state has %u values in vector %d, expected %u",
                             (unsigned)n, i, (unsigned)sizes[i]);
        }
    }
    if (size != SERIAL_SIZE) {
        return fmu_error(m, "serialized FMU state has %zu bytes, expected %zu", size,
                         SERIAL_SIZE);
    }
    get_u64(bytes + SERIAL_SIZE - 8, &check);
    if (check != fnv1a(bytes, SERIAL_SIZE - 8)) {
        return fmu_error(m, "serialized FMU state is corrupted (checksum mismatch)");
    }
    in = get_u32(in, &mode);
    if (flags > 3u) return fmu_error(m, "serialized FMU state has invalid flags %u", flags);
    memset(s, 0, sizeof *s);
    s->mode = mode;
    s->outputs_current = (flags & 1u) != 0;
    s->stop_defined = (flags & 2u) != 0;
    in = get_doubles(in, &s->since_grid, 1);
    in = get_doubles(in, &s->start_time, 1);
    in = get_doubles(in, &s->stop_time, 1);
    in = get_doubles(in, &s->end_time, 1);
    in = get_doubles(in, s->x, MODEL_N_X);
    in = get_doubles(in, s->c, MODEL_N_C);
    in = get_doubles(in, s->u, MODEL_N_U);
    in = get_doubles(in, s->p, MODEL_N_P);
    get_doubles(in, s->y, MODEL_N_Y);
    return check_restored(m, s);
}

fmu_status fmu_state_deserialize(fmu_instance *m, const unsigned char *bytes, size_t size,
                                 void **state) {
    fmu_state parsed;
    fmu_snapshot *snap;
    if (!state) return fmu_error(m, "FMUstate pointer is NULL");
    if (*state && !snapshot_of(m, *state)) return FMU_ERROR;
    if (parse_state(m, bytes, size, &parsed) != FMU_OK) return FMU_ERROR;
    /* c is derived from p: once initialized, take it from init, not from the bytes */
    if ((parsed.mode & (FMU_STEP_COMPLETE | FMU_TERMINATED | FMU_ERROR_MODE)) &&
        eval_init_into(m, parsed.p, NULL, parsed.c)) {
        return fmu_error(m, "serialized FMU state: the model's init function failed on its "
                            "parameters");
    }
    snap = snapshot_for(m, state);
    if (!snap) return FMU_ERROR;
    snap->s = parsed;
    return FMU_OK;
}
