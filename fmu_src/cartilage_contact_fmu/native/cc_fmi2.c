/*
 * FMI 2.0 co-simulation layer of the native CartilageContact FMUs: one file for every model
 * (CartilageContactNative: cc_force.c; CartilageContactApproachNative: cc_approach.c), compiled
 * with the model's generated cc_interface.h; the model is reached through cc_slave.h only.
 *
 * Semantics (the README's "Semantics", as the pythonfmu FMUs): direct feedthrough of the input u
 * (F or delta0); fmi2DoStep holds u on [t, t + h) unless a first-order input derivative was set
 * after u (fmi2SetRealInputDerivatives), in which case u(t + tau) = u + du/dt tau is integrated
 * exactly and u becomes u + du/dt h (refused, state unchanged, when that is not finite).
 * fmi2GetDirectionalDerivative: the partial derivatives of the outputs with respect to the input
 * at the current state (cc_slave_input_derivatives).
 *
 * Argument and call-order checks in the spirit of modelica/Reference-FMUs:
 * every function checks the instance pointer, the state machine, NULL arrays,
 * value references, non-finite inputs and step sizes.  Errors and warnings
 * always reach the logger callback (debug logging only adds information
 * messages); they name the offending value.  Any fmi2Error puts the instance
 * into the error state, from which fmi2SetFMUstate (rollback), fmi2Reset and
 * fmi2FreeInstance recover.
 *
 * Headers fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h: the
 * standard FMI 2.0 headers (shipped by fmpy under fmpy/c-code, taken from
 * there at build time).  cc_interface.h is generated from
 * cartilage_contact_fmu.interface.VARIABLES by the build.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#include "cc_slave.h"

/* ------------------------------------------------------------------------ */
/* Instance data                                                              */
/* ------------------------------------------------------------------------ */

enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4
};

#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
#define MASK_SET_INPUT (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)
#define MASK_SET_PARAMETER (ST_INSTANTIATED | ST_INIT)
#define MASK_GET (ST_INIT | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
#define MASK_GET_OUTPUT_DERIVATIVES (ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
/* fmi2Get*Status: stepComplete, stepInProgress, stepFailed, terminated (FMI 2.0 CS state table;
 * this FMU never enters stepInProgress or stepFailed) */
#define MASK_STATUS (ST_STEP_COMPLETE | ST_TERMINATED)

/* Everything an FMU state holds: the whole internal state (with the field arrays I, P of
 * cc_field when ms.fs.nodes > 0). */
typedef struct {
    int machine;                 /* ST_* */
    double par[CC_N_PARAMETERS]; /* Real parameters (cc_model.h order) */
    cc_settings set;             /* closed_form_only, stop_when_invalid */
    int history_nodes;
    double start_time;
    double time; /* the end of the last step [s] */
    int initialized;
    cc_constants c;
    cc_model_state ms; /* the input, its derivative and the model's history (cc_slave.h) */
} cc_data;

typedef struct {
    cc_data d;
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on;
    /* cache of the outputs for the current input (direct feedthrough) */
    int out_fresh;
    cc_values out;
    int prov_fresh, prov_ok; /* provisional constants in initialization mode */
    cc_constants prov;
    char prov_msg[512];
    /* the history field's arrays: one block of cc_field_bytes(field.n) bytes (NULL: none) */
    void *field_block;
    cc_field field;
} cc_instance;

/* An FMU state object: the cc_data, then I[d.ms.fs.nodes] and P[d.ms.fs.nodes]. */
typedef struct {
    cc_data d;
    double arrays[];
} cc_state;

static size_t state_object_bytes(int nodes) { return offsetof(cc_state, arrays) + 2 * (size_t)nodes * sizeof(double); }

/* Serialized FMU state, format version 4 (little-endian):
 *   bytes  0..7   magic "CCNATIVE" (force model), "CCAPPRCH" (approach model)
 *          8..11  format version (4)
 *         12..15  payload size (the bytes after this 24-byte header)
 *         16..23  FNV-1a 64-bit checksum of the payload (two 32-bit words)
 *   payload: sizeof(cc_data) (32 bits), N = fs.nodes (32 bits), the cc_data bytes, I[N], P[N]
 * i.e. 32 + sizeof(cc_data) + 16 N bytes.  Version 2 (before the history field) had the cc_data
 * bytes alone as payload; version 3 the cc_data of the force model before the split into an FMI
 * layer and model files. */
static const char cc_state_magic[8] = CC_STATE_MAGIC;
#define CC_STATE_VERSION 4u
#define CC_STATE_HEADER 24u
#define CC_STATE_PREFIX 8u /* sizeof(cc_data) and N at the start of the payload */

/* ------------------------------------------------------------------------ */
/* Logging                                                                    */
/* ------------------------------------------------------------------------ */

static const char *category_of(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Log through the host's callback.  Warnings and errors always; information
 * (fmi2OK) only with debug logging on.  The message is formatted here and
 * '%' doubled, since hosts treat the message as a printf format. */
static void cc_log(cc_instance *inst, fmi2Status status, const char *fmt, ...) {
    char msg[1024], esc[2048];
    size_t i, k = 0;
    va_list ap;
    if (!inst || !inst->cb.logger) return;
    if (status == fmi2OK && !inst->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (i = 0; msg[i] && k < sizeof esc - 2; i++) {
        if (msg[i] == '%') esc[k++] = '%';
        esc[k++] = msg[i];
    }
    esc[k] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name ? inst->name : "?", status, category_of(status), esc);
}

/* log an error and enter the error state */
#define FAIL(inst, ...)                                                                                            \
    do {                                                                                                           \
        cc_log((inst), fmi2Error, __VA_ARGS__);                                                                    \
        (inst)->d.machine = ST_ERROR;                                                                              \
        return fmi2Error;                                                                                          \
    } while (0)

static const char *state_name(int machine) {
    switch (machine) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initialization mode";
    case ST_STEP_COMPLETE: return "step complete";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    default: return "unknown";
    }
}

#define CHECK_STATE(inst, mask, fname)                                                                             \
    do {                                                                                                           \
        if (!(inst)) return fmi2Error;                                                                             \
        if (!((inst)->d.machine & (mask)))                                                                         \
            FAIL((inst), "%s: illegal call sequence: not allowed in the %s state", (fname),                        \
                 state_name((inst)->d.machine));                                                                   \
    } while (0)

#define CHECK_ARRAY(inst, n, ptr, fname, what)                                                                     \
    do {                                                                                                           \
        if ((n) > 0 && (ptr) == NULL) FAIL((inst), "%s: argument %s is NULL", (fname), (what));                    \
    } while (0)

static void repr(double v, char *buf) { cc_repr_double(v, buf, 40); }

/* ------------------------------------------------------------------------ */
/* Helpers                                                                    */
/* ------------------------------------------------------------------------ */

/* the host's memory functions when it gives both, else the C library's */
static void *cc_alloc(cc_instance *inst, size_t n) {
    if (inst && inst->cb.allocateMemory && inst->cb.freeMemory) return inst->cb.allocateMemory(1, n);
    return calloc(1, n);
}

static void cc_free(cc_instance *inst, void *p) {
    if (!p) return;
    if (inst && inst->cb.allocateMemory && inst->cb.freeMemory) inst->cb.freeMemory(p);
    else free(p);
}

/* The field arrays for n nodes (n = 0: none): allocated with the host's allocator, the old block
 * freed only once the new one exists.  Returns 0, or 1 when out of memory (nothing changed). */
static int field_memory(cc_instance *inst, int n) {
    void *block;
    if (n == (inst->field_block ? inst->field.n : 0)) return 0;
    block = NULL;
    if (n > 0) {
        block = cc_alloc(inst, cc_field_bytes(n));
        if (!block) return 1;
        memset(block, 0, cc_field_bytes(n));
    }
    cc_free(inst, inst->field_block);
    inst->field_block = block;
    memset(&inst->field, 0, sizeof inst->field);
    if (block) cc_field_attach(&inst->field, block, n);
    return 0;
}

/* Is the history field run with these settings? (ContactHistory: not closed_form_only, chi > 0) */
static int runs_field(const cc_data *d) { return !d->set.closed_form_only && d->c.chi > 0.0; }

void cc_warn(cc_report *r, const char *fmt, ...) {
    va_list ap;
    if (r->n_warnings >= CC_MAX_WARNINGS) return;
    va_start(ap, fmt);
    vsnprintf(r->warning[r->n_warnings++], sizeof r->warning[0], fmt, ap);
    va_end(ap);
}

int cc_error(cc_report *r, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->error, sizeof r->error, fmt, ap);
    va_end(ap);
    return 1;
}

/* log the warnings of a report; fmi2Warning if there was one */
static fmi2Status log_warnings(cc_instance *inst, const cc_report *r) {
    int i;
    for (i = 0; i < r->n_warnings; i++) cc_log(inst, fmi2Warning, "%s", r->warning[i]);
    return r->n_warnings > 0 ? fmi2Warning : fmi2OK;
}

static void set_start_values(cc_data *d) {
    memset(d, 0, sizeof *d);
    d->machine = ST_INSTANTIATED;
    d->par[CC_BODY1_R1] = CC_START_BODY1_R1;
    d->par[CC_BODY1_R2] = CC_START_BODY1_R2;
    d->par[CC_BODY2_R1] = CC_START_BODY2_R1;
    d->par[CC_BODY2_R2] = CC_START_BODY2_R2;
    d->par[CC_BODY1_H] = CC_START_BODY1_H;
    d->par[CC_BODY2_H] = CC_START_BODY2_H;
    d->par[CC_BODY1_MU_S] = CC_START_BODY1_MU_S;
    d->par[CC_BODY2_MU_S] = CC_START_BODY2_MU_S;
    d->par[CC_BODY1_K] = CC_START_BODY1_K;
    d->par[CC_BODY2_K] = CC_START_BODY2_K;
    d->par[CC_PSI] = CC_START_PSI;
    d->set.stop_when_invalid = CC_START_STOP_WHEN_INVALID;
    d->set.closed_form_only = CC_START_CLOSED_FORM_ONLY;
    d->history_nodes = CC_START_HISTORY_NODES;
    d->ms.u = CC_START_INPUT;
    d->ms.dudt = 0.0;
    cc_slave_start(NULL, 0, 0.0, &d->ms);
}

/* value reference -> index in cc_data.par, or -1 */
static int parameter_index(fmi2ValueReference vr) {
    switch (vr) {
    case CC_VR_BODY1_R1: return CC_BODY1_R1;
    case CC_VR_BODY1_R2: return CC_BODY1_R2;
    case CC_VR_BODY2_R1: return CC_BODY2_R1;
    case CC_VR_BODY2_R2: return CC_BODY2_R2;
    case CC_VR_BODY1_H: return CC_BODY1_H;
    case CC_VR_BODY2_H: return CC_BODY2_H;
    case CC_VR_BODY1_MU_S: return CC_BODY1_MU_S;
    case CC_VR_BODY2_MU_S: return CC_BODY2_MU_S;
    case CC_VR_BODY1_K: return CC_BODY1_K;
    case CC_VR_BODY2_K: return CC_BODY2_K;
    case CC_VR_PSI: return CC_PSI;
    default: return -1;
    }
}

static const char *variable_name(fmi2ValueReference vr) {
    return vr < CC_N_VARIABLES ? cc_variable_names[vr] : "(unknown)";
}

/* Constants to evaluate with: final after initialization, provisional before. */
static const cc_constants *constants(cc_instance *inst, const char *fname, fmi2Status *status) {
    if (inst->d.initialized) return &inst->d.c;
    if (!inst->prov_fresh) {
        inst->prov_ok = cc_derive(inst->d.par, &inst->prov, inst->prov_msg, sizeof inst->prov_msg) == 0;
        inst->prov_fresh = 1;
    }
    if (!inst->prov_ok) {
        cc_log(inst, fmi2Error, "%s: outputs cannot be evaluated: %s", fname, inst->prov_msg);
        inst->d.machine = ST_ERROR;
        *status = fmi2Error;
        return NULL;
    }
    return &inst->prov;
}

static void mark_dirty(cc_instance *inst) { inst->out_fresh = 0; }

/* The model state to evaluate with: the instance's after initialization; before, the unloaded
 * history with the input set (into *tmp). */
static const cc_model_state *model_state(const cc_instance *inst, cc_model_state *tmp) {
    if (inst->d.initialized) return &inst->d.ms;
    *tmp = inst->d.ms;
    cc_slave_start(NULL, 0, inst->d.start_time, tmp);
    return tmp;
}

/* The outputs for the current input, cached (direct feedthrough: the field's elastic response
 * to a new input is solved here and kept for the following fmi2DoStep).  NULL after logging an
 * error and entering the error state (a field that cannot be solved: never NaN outputs). */
static const cc_values *outputs(cc_instance *inst, const cc_constants *c, const char *fname) {
    if (!inst->out_fresh) {
        cc_model_state tmp;
        cc_report rep;
        rep.n_warnings = 0;
        if (cc_slave_outputs(&inst->field, c, model_state(inst, &tmp), &inst->d.set, &inst->out, &rep)) {
            cc_log(inst, fmi2Error, "%s: %s", fname, rep.error);
            inst->d.machine = ST_ERROR;
            return NULL;
        }
        inst->out_fresh = inst->d.initialized; /* provisional values are not cached */
    }
    return &inst->out;
}

/* ------------------------------------------------------------------------ */
/* Common functions                                                           */
/* ------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    CHECK_STATE(inst, ST_ANY, "fmi2SetDebugLogging");
    CHECK_ARRAY(inst, nCategories, categories, "fmi2SetDebugLogging", "categories[]");
    for (i = 0; i < nCategories; i++) {
        const char *cat = categories[i];
        if (!cat) FAIL(inst, "fmi2SetDebugLogging: categories[%u] is NULL", (unsigned)i);
        if (strcmp(cat, "logStatusWarning") && strcmp(cat, "logStatusDiscard") && strcmp(cat, "logStatusError") &&
            strcmp(cat, "logStatusFatal") && strcmp(cat, "logAll"))
            FAIL(inst, "fmi2SetDebugLogging: unknown log category \"%s\"", cat);
    }
    /* warnings and errors are always logged; the switch governs information messages */
    inst->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    cc_instance *inst;
    fmi2CallbackFunctions cb;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* nowhere to report */
    cb = *functions;
    if (!instanceName || !*instanceName) {
        cb.logger(cb.componentEnvironment, "?", fmi2Error, "logStatusError",
                  "fmi2Instantiate: instanceName is NULL or empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        cb.logger(cb.componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: " CC_MODEL_IDENTIFIER " supports co-simulation only (fmuType = fmi2CoSimulation)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, CC_GUID) != 0) {
        cb.logger(cb.componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: fmuGUID does not match the GUID " CC_GUID " of this binary");
        return NULL;
    }
    inst = (cc_instance *)(cb.allocateMemory && cb.freeMemory ? cb.allocateMemory(1, sizeof *inst)
                                                               : calloc(1, sizeof *inst));
    if (!inst) {
        cb.logger(cb.componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(inst, 0, sizeof *inst);
    inst->cb = cb;
    inst->name = (char *)cc_alloc(inst, strlen(instanceName) + 1);
    if (!inst->name) {
        cb.logger(cb.componentEnvironment, instanceName, fmi2Error, "logStatusError",
                  "fmi2Instantiate: out of memory");
        cc_free(inst, inst);
        return NULL;
    }
    strcpy(inst->name, instanceName);
    inst->logging_on = loggingOn != fmi2False;
    set_start_values(&inst->d);
    cc_log(inst, fmi2OK, "fmi2Instantiate: instance \"%s\" of " CC_MODEL_IDENTIFIER " created", instanceName);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    if (!inst) return;
    field_memory(inst, 0);
    cc_free(inst, inst->name);
    inst->name = NULL;
    cc_free(inst, inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    cc_instance *inst = (cc_instance *)c;
    char r[40], r2[40];
    (void)toleranceDefined;
    (void)tolerance;
    CHECK_STATE(inst, ST_INSTANTIATED, "fmi2SetupExperiment");
    if (!isfinite(startTime)) {
        repr(startTime, r);
        FAIL(inst, "fmi2SetupExperiment: startTime = %s s is not finite", r);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        repr(startTime, r);
        repr(stopTime, r2);
        FAIL(inst, "fmi2SetupExperiment: stopTime = %s s is before startTime = %s s", r2, r);
    }
    inst->d.start_time = startTime;
    inst->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_INSTANTIATED, "fmi2EnterInitializationMode");
    inst->d.machine = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    char msg[512];
    cc_data *d;
    CHECK_STATE(inst, ST_INIT, "fmi2ExitInitializationMode");
    d = &inst->d;
    if (cc_derive(d->par, &d->c, msg, sizeof msg)) FAIL(inst, "initialization refused: %s", msg);
    /* checked whatever the mode, like the other parameters */
    if (cc_field_check_nodes(d->history_nodes, msg, sizeof msg)) FAIL(inst, "initialization refused: %s", msg);
    if (field_memory(inst, runs_field(d) ? d->history_nodes : 0))
        FAIL(inst, "initialization refused: out of memory for the history field (%lu bytes, history_nodes = %d)",
             (unsigned long)cc_field_bytes(d->history_nodes), d->history_nodes);
    d->time = d->start_time;
    cc_slave_start(&inst->field, runs_field(d) ? d->history_nodes : 0, d->start_time, &d->ms);
    d->initialized = 1;
    d->machine = ST_STEP_COMPLETE;
    mark_dirty(inst);
    {
        char r[5][40];
        repr(d->c.s, r[0]);
        repr(d->c.m, r[1]);
        repr(d->c.chi, r[2]);
        repr(d->c.C, r[3]);
        repr(d->c.theta, r[4]);
        cc_log(inst, fmi2OK, "initialized: s = %s, m = %s Pa/m3, chi = %s 1/s, C = %s N/m6, theta = %s rad", r[0],
               r[1], r[2], r[3], r[4]);
    }
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_STEP_COMPLETE, "fmi2Terminate");
    inst->d.machine = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_ANY, "fmi2Reset");
    field_memory(inst, 0); /* freeing cannot fail */
    set_start_values(&inst->d);
    inst->prov_fresh = 0;
    mark_dirty(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------------ */
/* Getters and setters                                                        */
/* ------------------------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    cc_instance *inst = (cc_instance *)c;
    fmi2Status status = fmi2OK;
    const cc_constants *k = NULL;
    const cc_values *o = NULL;
    size_t i;
    CHECK_STATE(inst, MASK_GET, "fmi2GetReal");
    CHECK_ARRAY(inst, nvr, vr, "fmi2GetReal", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2GetReal", "value[]");
    for (i = 0; i < nvr; i++) {
        const int p = parameter_index(vr[i]);
        if (p >= 0) {
            value[i] = inst->d.par[p];
            continue;
        }
        if (vr[i] == CC_VR_INPUT) {
            value[i] = inst->d.ms.u;
            continue;
        }
        switch (vr[i]) {
        case CC_VR_F_INT: value[i] = inst->d.initialized ? inst->d.ms.hist.F_int : 0.0; continue;
        case CC_VR_F: case CC_VR_DELTA0: case CC_VR_A: case CC_VR_B: case CC_VR_P_MAX: case CC_VR_CONTACT_AREA:
        case CC_VR_R1: case CC_VR_R2: case CC_VR_S: case CC_VR_CHI: case CC_VR_M: case CC_VR_THETA:
        case CC_VR_STRAIN:
#ifdef CC_VR_STIFFNESS
        case CC_VR_STIFFNESS:
#endif
            break;
        default:
            FAIL(inst, "fmi2GetReal: value reference %u is not a Real variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        }
        if (!k && !(k = constants(inst, "fmi2GetReal", &status))) return status;
        switch (vr[i]) {
        case CC_VR_R1: value[i] = k->R1; continue;
        case CC_VR_R2: value[i] = k->R2; continue;
        case CC_VR_S: value[i] = k->s; continue;
        case CC_VR_CHI: value[i] = k->chi; continue;
        case CC_VR_M: value[i] = k->m; continue;
        case CC_VR_THETA: value[i] = k->theta; continue;
        default: break;
        }
        if (!o && !(o = outputs(inst, k, "fmi2GetReal"))) return fmi2Error;
        switch (vr[i]) {
        case CC_VR_F: value[i] = o->F; break;
        case CC_VR_DELTA0: value[i] = o->delta0; break;
        case CC_VR_A: value[i] = o->a; break;
        case CC_VR_B: value[i] = o->b; break;
        case CC_VR_P_MAX: value[i] = o->p_max; break;
        case CC_VR_STRAIN: value[i] = o->delta0 / (inst->d.par[CC_BODY1_H] + inst->d.par[CC_BODY2_H]); break;
#ifdef CC_VR_STIFFNESS
        case CC_VR_STIFFNESS: value[i] = o->stiffness; break;
#endif
        default: value[i] = o->contact_area; break;
        }
        if (!isfinite(value[i])) {
            char r[40];
            repr(inst->d.ms.u, r);
            FAIL(inst, "fmi2GetReal: %s is not finite with " CC_INPUT_NAME " = %s " CC_INPUT_UNIT " (" CC_INPUT_NOUN
                       " out of floating-point range)", variable_name(vr[i]), r);
        }
    }
    return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    CHECK_STATE(inst, MASK_GET, "fmi2GetInteger");
    CHECK_ARRAY(inst, nvr, vr, "fmi2GetInteger", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2GetInteger", "value[]");
    for (i = 0; i < nvr; i++) {
        if (vr[i] != CC_VR_HISTORY_NODES)
            FAIL(inst, "fmi2GetInteger: value reference %u is not an Integer variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        value[i] = inst->d.history_nodes;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    cc_instance *inst = (cc_instance *)c;
    fmi2Status status = fmi2OK;
    size_t i;
    CHECK_STATE(inst, MASK_GET, "fmi2GetBoolean");
    CHECK_ARRAY(inst, nvr, vr, "fmi2GetBoolean", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2GetBoolean", "value[]");
    for (i = 0; i < nvr; i++) {
        if (vr[i] == CC_VR_STOP_WHEN_INVALID) {
            value[i] = inst->d.set.stop_when_invalid ? fmi2True : fmi2False;
        } else if (vr[i] == CC_VR_CLOSED_FORM_ONLY) {
            value[i] = inst->d.set.closed_form_only ? fmi2True : fmi2False;
        } else if (vr[i] == CC_VR_VALID || vr[i] == CC_VR_UNLOADING) {
            const cc_constants *k = constants(inst, "fmi2GetBoolean", &status);
            const cc_values *o;
            if (!k) return status;
            if (!(o = outputs(inst, k, "fmi2GetBoolean"))) return fmi2Error;
            value[i] = (vr[i] == CC_VR_VALID ? o->valid : o->unloading) ? fmi2True : fmi2False;
        } else {
            FAIL(inst, "fmi2GetBoolean: value reference %u is not a Boolean variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        }
    }
    return status;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, MASK_GET, "fmi2GetString");
    CHECK_ARRAY(inst, nvr, vr, "fmi2GetString", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2GetString", "value[]");
    if (nvr > 0)
        FAIL(inst, "fmi2GetString: value reference %u is not a String variable (" CC_MODEL_IDENTIFIER
                   " has none)", (unsigned)vr[0]);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    char r[40];
    CHECK_STATE(inst, MASK_SET_INPUT, "fmi2SetReal");
    CHECK_ARRAY(inst, nvr, vr, "fmi2SetReal", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2SetReal", "value[]");
    for (i = 0; i < nvr; i++) {
        const int p = parameter_index(vr[i]);
        if (vr[i] == CC_VR_INPUT) {
            if (!isfinite(value[i])) {
                repr(value[i], r);
                FAIL(inst, CC_INPUT_NOUN " " CC_INPUT_NAME " = %s " CC_INPUT_UNIT " is not finite: value refused (the "
                     CC_INPUT_NOUN " must be a finite number)", r);
            }
            inst->d.ms.u = value[i];
            inst->d.ms.dudt = 0.0; /* a new value holds unless a derivative is set after it */
            mark_dirty(inst);
        } else if (p >= 0) {
            if (!(inst->d.machine & MASK_SET_PARAMETER))
                FAIL(inst, "fmi2SetReal: %s is a fixed parameter: it cannot be set in the %s state",
                     cc_parameter_names[p], state_name(inst->d.machine));
            inst->d.par[p] = value[i]; /* checked at fmi2ExitInitializationMode */
            inst->prov_fresh = 0;
            mark_dirty(inst);
        } else if (vr[i] < CC_N_VARIABLES && cc_variable_types[vr[i]] == 'R') {
            FAIL(inst, "fmi2SetReal: %s (value reference %u) is not an input or a parameter: it cannot be set",
                 variable_name(vr[i]), (unsigned)vr[i]);
        } else {
            FAIL(inst, "fmi2SetReal: value reference %u is not a Real variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    CHECK_STATE(inst, MASK_SET_INPUT, "fmi2SetInteger");
    CHECK_ARRAY(inst, nvr, vr, "fmi2SetInteger", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2SetInteger", "value[]");
    for (i = 0; i < nvr; i++) {
        if (vr[i] != CC_VR_HISTORY_NODES)
            FAIL(inst, "fmi2SetInteger: value reference %u is not an Integer variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        if (!(inst->d.machine & MASK_SET_PARAMETER))
            FAIL(inst, "fmi2SetInteger: history_nodes is a fixed parameter: it cannot be set in the %s state",
                 state_name(inst->d.machine));
        inst->d.history_nodes = value[i]; /* checked at fmi2ExitInitializationMode */
        mark_dirty(inst);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    CHECK_STATE(inst, MASK_SET_INPUT, "fmi2SetBoolean");
    CHECK_ARRAY(inst, nvr, vr, "fmi2SetBoolean", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2SetBoolean", "value[]");
    for (i = 0; i < nvr; i++) {
        if (vr[i] == CC_VR_STOP_WHEN_INVALID || vr[i] == CC_VR_CLOSED_FORM_ONLY) {
            if (!(inst->d.machine & MASK_SET_PARAMETER))
                FAIL(inst, "fmi2SetBoolean: %s is a fixed parameter: it cannot be set in the %s state",
                     variable_name(vr[i]), state_name(inst->d.machine));
            if (vr[i] == CC_VR_STOP_WHEN_INVALID) inst->d.set.stop_when_invalid = value[i] != fmi2False;
            else inst->d.set.closed_form_only = value[i] != fmi2False;
            mark_dirty(inst);
        } else if (vr[i] == CC_VR_VALID || vr[i] == CC_VR_UNLOADING) {
            FAIL(inst, "fmi2SetBoolean: %s (value reference %u) is an output: it cannot be set", variable_name(vr[i]),
                 (unsigned)vr[i]);
        } else {
            FAIL(inst, "fmi2SetBoolean: value reference %u is not a Boolean variable of " CC_MODEL_IDENTIFIER,
                 (unsigned)vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, MASK_SET_INPUT, "fmi2SetString");
    CHECK_ARRAY(inst, nvr, vr, "fmi2SetString", "vr[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2SetString", "value[]");
    if (nvr > 0)
        FAIL(inst, "fmi2SetString: value reference %u is not a String variable (" CC_MODEL_IDENTIFIER
                   " has none)", (unsigned)vr[0]);
    return fmi2OK;
}

/* ------------------------------------------------------------------------ */
/* FMU state                                                                  */
/* ------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    cc_instance *inst = (cc_instance *)c;
    cc_state *copy;
    int n;
    CHECK_STATE(inst, ST_ANY, "fmi2GetFMUstate");
    if (!FMUstate) FAIL(inst, "fmi2GetFMUstate: argument FMUstate is NULL");
    n = inst->d.ms.fs.nodes;
    copy = (cc_state *)*FMUstate;
    if (copy && copy->d.ms.fs.nodes != n) { /* a state object of another size: replaced */
        cc_free(inst, copy);
        *FMUstate = copy = NULL;
    }
    if (!copy) {
        copy = (cc_state *)cc_alloc(inst, state_object_bytes(n));
        if (!copy) FAIL(inst, "fmi2GetFMUstate: out of memory");
    }
    copy->d = inst->d;
    if (n > 0) {
        memcpy(copy->arrays, inst->field.I, (size_t)n * sizeof(double));
        memcpy(copy->arrays + n, inst->field.P, (size_t)n * sizeof(double));
    }
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    cc_instance *inst = (cc_instance *)c;
    const cc_state *st = (const cc_state *)FMUstate;
    int n;
    CHECK_STATE(inst, ST_ANY, "fmi2SetFMUstate");
    if (!FMUstate) FAIL(inst, "fmi2SetFMUstate: argument FMUstate is NULL");
    n = st->d.ms.fs.nodes;
    if (n > 0 && field_memory(inst, n))
        FAIL(inst, "fmi2SetFMUstate: out of memory for the history field (%lu bytes): state not restored",
             (unsigned long)cc_field_bytes(n));
    inst->d = st->d;
    if (n > 0) {
        memcpy(inst->field.I, st->arrays, (size_t)n * sizeof(double));
        memcpy(inst->field.P, st->arrays + n, (size_t)n * sizeof(double));
        cc_field_forget(&inst->field);
    }
    inst->prov_fresh = 0;
    mark_dirty(inst);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_ANY, "fmi2FreeFMUstate");
    if (!FMUstate) FAIL(inst, "fmi2FreeFMUstate: argument FMUstate is NULL");
    cc_free(inst, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

/* bytes of the serialized form of a state with n field nodes */
static size_t serialized_bytes(int n) {
    return CC_STATE_HEADER + CC_STATE_PREFIX + sizeof(cc_data) + 2 * (size_t)n * sizeof(double);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_ANY, "fmi2SerializedFMUstateSize");
    if (!FMUstate) FAIL(inst, "fmi2SerializedFMUstateSize: argument FMUstate is NULL");
    if (!size) FAIL(inst, "fmi2SerializedFMUstateSize: argument size is NULL");
    *size = serialized_bytes(((const cc_state *)FMUstate)->d.ms.fs.nodes);
    return fmi2OK;
}

static void put_u32(fmi2Byte *p, unsigned long v) {
    int i;
    for (i = 0; i < 4; i++) p[i] = (fmi2Byte)((v >> (8 * i)) & 0xffu);
}

static unsigned long get_u32(const fmi2Byte *p) {
    unsigned long v = 0;
    int i;
    for (i = 0; i < 4; i++) v |= (unsigned long)(unsigned char)p[i] << (8 * i);
    return v;
}

/* FNV-1a, 64 bits, over n bytes */
static void fnv1a64(const fmi2Byte *p, size_t n, unsigned long *lo, unsigned long *hi) {
    unsigned long long h = 0xcbf29ce484222325ULL;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= (unsigned char)p[i];
        h *= 0x100000001b3ULL;
    }
    *lo = (unsigned long)(h & 0xffffffffULL);
    *hi = (unsigned long)((h >> 32) & 0xffffffffULL);
}

static int is_flag(int v) { return v == 0 || v == 1; }

static int finite_nonnegative(const double *v, int n) {
    int j;
    for (j = 0; j < n; j++)
        if (!(v[j] >= 0.0 && v[j] <= DBL_MAX)) return 0;
    return 1;
}

/* What is wrong with a deserialized state (cc_data d and its field arrays I, P), or NULL: a blob
 * whose checksum matches but whose content this binary could not have written (machine state,
 * flags, non-finite numbers, constants that are not those of its parameters, a field that does
 * not belong to its settings) is refused all the same. */
static const char *state_problem(const cc_data *d, const double *I, const double *P) {
    const cc_field_state *fs = &d->ms.fs;
    const int running = d->machine == ST_STEP_COMPLETE || d->machine == ST_TERMINATED;
    cc_constants c;
    if (!(d->machine == ST_INSTANTIATED || d->machine == ST_INIT || running || d->machine == ST_ERROR))
        return "machine state";
    if (!(is_flag(d->set.stop_when_invalid) && is_flag(d->initialized) && is_flag(d->set.closed_form_only) &&
          is_flag(fs->has_unloaded)))
        return "flags";
    if (running ? !d->initialized : (d->machine != ST_ERROR && d->initialized)) return "machine state";
    if (!(isfinite(d->ms.u) && isfinite(d->ms.dudt) && isfinite(d->start_time) && isfinite(d->time)))
        return CC_INPUT_NOUN " or time";
    if (d->initialized) {
        char msg[512];
        if (cc_derive(d->par, &c, msg, sizeof msg) || memcmp(&c, &d->c, sizeof c) != 0) return "derived constants";
        if (cc_field_check_nodes(d->history_nodes, msg, sizeof msg)) return "history_nodes";
    }
    if (fs->nodes != (d->initialized && runs_field(d) ? d->history_nodes : 0)) return "history field size";
    if (!(fs->dr >= 0.0 && fs->dr <= DBL_MAX && (fs->load >= 0.0 || fs->load == -1.0) &&
          fs->load <= DBL_MAX && isfinite(fs->delta0)))
        return "history field";
    if (fs->nodes > 0 && !(finite_nonnegative(I, fs->nodes) && finite_nonnegative(P, fs->nodes)))
        return "history field";
    return cc_slave_state_problem(d->initialized ? &c : NULL, &d->ms);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    cc_instance *inst = (cc_instance *)c;
    const cc_state *st = (const cc_state *)FMUstate;
    size_t expected;
    int n;
    CHECK_STATE(inst, ST_ANY, "fmi2SerializeFMUstate");
    if (!FMUstate) FAIL(inst, "fmi2SerializeFMUstate: argument FMUstate is NULL");
    if (!serializedState) FAIL(inst, "fmi2SerializeFMUstate: argument serializedState is NULL");
    n = st->d.ms.fs.nodes;
    expected = serialized_bytes(n);
    if (size != expected)
        FAIL(inst, "fmi2SerializeFMUstate: size = %lu, expected %lu (fmi2SerializedFMUstateSize)",
             (unsigned long)size, (unsigned long)expected);
    memcpy(serializedState, cc_state_magic, 8);
    put_u32(serializedState + 8, CC_STATE_VERSION);
    put_u32(serializedState + 12, (unsigned long)(size - CC_STATE_HEADER));
    put_u32(serializedState + CC_STATE_HEADER, (unsigned long)sizeof(cc_data));
    put_u32(serializedState + CC_STATE_HEADER + 4, (unsigned long)n);
    memcpy(serializedState + CC_STATE_HEADER + CC_STATE_PREFIX, &st->d, sizeof(cc_data));
    if (n > 0)
        memcpy(serializedState + CC_STATE_HEADER + CC_STATE_PREFIX + sizeof(cc_data), st->arrays,
               2 * (size_t)n * sizeof(double));
    {
        unsigned long lo, hi;
        fnv1a64(serializedState + CC_STATE_HEADER, size - CC_STATE_HEADER, &lo, &hi);
        put_u32(serializedState + 16, lo);
        put_u32(serializedState + 20, hi);
    }
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    cc_instance *inst = (cc_instance *)c;
    const fmi2Byte *blob = (const fmi2Byte *)serializedState;
    cc_data tmp;
    cc_state *dest;
    const char *problem;
    const double *arrays;
    unsigned long lo, hi, version, n;
    CHECK_STATE(inst, ST_ANY, "fmi2DeSerializeFMUstate");
    if (!serializedState) FAIL(inst, "fmi2DeSerializeFMUstate: argument serializedState is NULL");
    if (!FMUstate) FAIL(inst, "fmi2DeSerializeFMUstate: argument FMUstate is NULL");
    if (size < CC_STATE_HEADER || memcmp(blob, cc_state_magic, 8) != 0)
        FAIL(inst, "fmi2DeSerializeFMUstate: the %lu bytes are not an FMU state serialized by this binary "
                   "(format " CC_MODEL_IDENTIFIER " state version %u)", (unsigned long)size, CC_STATE_VERSION);
    version = get_u32(blob + 8);
    if (version != CC_STATE_VERSION) {
        if (version >= 1 && version < CC_STATE_VERSION)
            FAIL(inst, "fmi2DeSerializeFMUstate: serialized FMU state version %lu is from an earlier "
                       CC_MODEL_IDENTIFIER "; this FMU reads version %u: refused", version, CC_STATE_VERSION);
        FAIL(inst, "fmi2DeSerializeFMUstate: serialized FMU state version %lu is not one this FMU reads (version %u): "
                   "refused", version, CC_STATE_VERSION);
    }
    if (size < CC_STATE_HEADER + CC_STATE_PREFIX + sizeof(cc_data) || get_u32(blob + 12) != size - CC_STATE_HEADER ||
        get_u32(blob + CC_STATE_HEADER) != sizeof(cc_data) ||
        (n = get_u32(blob + CC_STATE_HEADER + 4)) > CC_FIELD_MAX_NODES || size != serialized_bytes((int)n))
        FAIL(inst, "fmi2DeSerializeFMUstate: the %lu bytes are not an FMU state serialized by this binary "
                   "(format " CC_MODEL_IDENTIFIER " state version %u)", (unsigned long)size, CC_STATE_VERSION);
    fnv1a64(blob + CC_STATE_HEADER, size - CC_STATE_HEADER, &lo, &hi);
    if (get_u32(blob + 16) != lo || get_u32(blob + 20) != hi)
        FAIL(inst, "fmi2DeSerializeFMUstate: corrupt FMU state (checksum mismatch): refused");
    memcpy(&tmp, blob + CC_STATE_HEADER + CC_STATE_PREFIX, sizeof tmp);
    if (tmp.ms.fs.nodes != (int)n) FAIL(inst, "fmi2DeSerializeFMUstate: corrupt FMU state (history field size): refused");
    if (tmp.history_nodes != inst->d.history_nodes)
        FAIL(inst, "fmi2DeSerializeFMUstate: the FMU state has history_nodes = %d, this instance %d: refused (set "
                   "history_nodes = %d before fmi2ExitInitializationMode to restore it)", tmp.history_nodes,
             inst->d.history_nodes, tmp.history_nodes);
    dest = (cc_state *)cc_alloc(inst, state_object_bytes((int)n));
    if (!dest) FAIL(inst, "fmi2DeSerializeFMUstate: out of memory");
    /* the arrays copied out of the blob, which need not be aligned for doubles */
    if (n > 0) memcpy(dest->arrays, blob + CC_STATE_HEADER + CC_STATE_PREFIX + sizeof(cc_data), 2 * n * sizeof(double));
    arrays = dest->arrays;
    if ((problem = state_problem(&tmp, arrays, arrays + n)) != NULL) {
        cc_free(inst, dest);
        FAIL(inst, "fmi2DeSerializeFMUstate: corrupt FMU state (%s): refused", problem);
    }
    dest->d = tmp;
    if (*FMUstate) cc_free(inst, *FMUstate); /* a state object given to be reused: replaced */
    *FMUstate = dest;
    return fmi2OK;
}

/* the value of the Real output vr in v (values or derivatives); 0 if vr is not a Real output
 * (the callers treat the input first) */
static int real_output_of(const cc_instance *inst, fmi2ValueReference vr, const cc_values *v, double *value) {
    switch (vr) {
    case CC_VR_F: *value = v->F; return 1;
    case CC_VR_DELTA0: *value = v->delta0; return 1;
    case CC_VR_A: *value = v->a; return 1;
    case CC_VR_B: *value = v->b; return 1;
    case CC_VR_P_MAX: *value = v->p_max; return 1;
    case CC_VR_CONTACT_AREA: *value = v->contact_area; return 1;
    case CC_VR_STRAIN: *value = v->delta0 / (inst->d.par[CC_BODY1_H] + inst->d.par[CC_BODY2_H]); return 1;
#ifdef CC_VR_STIFFNESS
    case CC_VR_STIFFNESS: *value = v->stiffness; return 1;
#endif
    case CC_VR_THETA: *value = 0.0; return 1; /* depends on parameters only */
    default: return 0;
    }
}

/* FMI 2.0 section 2.1.9: dvUnknown = J dvKnown with J the partial derivatives of the unknowns
 * (Real outputs) with respect to the knowns (the input), at the current state. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    cc_instance *inst = (cc_instance *)c;
    fmi2Status status = fmi2OK;
    const cc_constants *k;
    cc_model_state tmp;
    cc_values dd;
    cc_report rep;
    double seed = 0.0;
    size_t i;
    CHECK_STATE(inst, MASK_GET, "fmi2GetDirectionalDerivative");
    CHECK_ARRAY(inst, nUnknown, vUnknown_ref, "fmi2GetDirectionalDerivative", "vUnknown_ref[]");
    CHECK_ARRAY(inst, nUnknown, dvUnknown, "fmi2GetDirectionalDerivative", "dvUnknown[]");
    CHECK_ARRAY(inst, nKnown, vKnown_ref, "fmi2GetDirectionalDerivative", "vKnown_ref[]");
    CHECK_ARRAY(inst, nKnown, dvKnown, "fmi2GetDirectionalDerivative", "dvKnown[]");
    for (i = 0; i < nKnown; i++) {
        if (vKnown_ref[i] != CC_VR_INPUT)
            FAIL(inst, "fmi2GetDirectionalDerivative: known value reference %u (%s) is not the input "
                       CC_INPUT_NAME ": only derivatives with respect to the input are provided",
                 (unsigned)vKnown_ref[i], variable_name(vKnown_ref[i]));
        if (!isfinite(dvKnown[i])) {
            char r[40];
            repr(dvKnown[i], r);
            FAIL(inst, "fmi2GetDirectionalDerivative: seed dvKnown[%u] = %s for " CC_INPUT_NAME " is not finite",
                 (unsigned)i, r);
        }
        seed += dvKnown[i];
    }
    if (nUnknown == 0) return fmi2OK;
    if (!(k = constants(inst, "fmi2GetDirectionalDerivative", &status))) return status;
    rep.n_warnings = 0;
    if (cc_slave_input_derivatives(&inst->field, k, model_state(inst, &tmp), &inst->d.set, &dd, &rep))
        FAIL(inst, "fmi2GetDirectionalDerivative: %s", rep.error);
    for (i = 0; i < nUnknown; i++) {
        double d;
        if (vUnknown_ref[i] == CC_VR_INPUT) {
            d = 1.0;
        } else if (!real_output_of(inst, vUnknown_ref[i], &dd, &d)) {
            FAIL(inst, "fmi2GetDirectionalDerivative: unknown value reference %u (%s) is not a Real output",
                 (unsigned)vUnknown_ref[i], variable_name(vUnknown_ref[i]));
        }
        dvUnknown[i] = d * seed;
        if (!isfinite(dvUnknown[i]))
            FAIL(inst, "fmi2GetDirectionalDerivative: the derivative of %s is not finite (" CC_INPUT_NOUN
                       " out of floating-point range)", variable_name(vUnknown_ref[i]));
    }
    /* the history field's tangent used the solver's work arrays: the cached outputs stay valid */
    return fmi2OK;
}

/* ------------------------------------------------------------------------ */
/* Co-simulation                                                              */
/* ------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    cc_instance *inst = (cc_instance *)c;
    size_t i;
    char r[40];
    CHECK_STATE(inst, MASK_SET_INPUT, "fmi2SetRealInputDerivatives");
    CHECK_ARRAY(inst, nvr, vr, "fmi2SetRealInputDerivatives", "vr[]");
    CHECK_ARRAY(inst, nvr, order, "fmi2SetRealInputDerivatives", "order[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2SetRealInputDerivatives", "value[]");
    for (i = 0; i < nvr; i++) {
        if (vr[i] != CC_VR_INPUT)
            FAIL(inst, "fmi2SetRealInputDerivatives: value reference %u (%s) is not a Real input", (unsigned)vr[i],
                 variable_name(vr[i]));
        if (order[i] != 1)
            FAIL(inst, "fmi2SetRealInputDerivatives: order = %d for " CC_INPUT_NAME ": only first-order derivatives "
                       "are supported (maxOutputDerivativeOrder = 1, linear interpolation of the input)",
                 (int)order[i]);
        if (!isfinite(value[i])) {
            repr(value[i], r);
            FAIL(inst, "input derivative d" CC_INPUT_NAME "/dt = %s " CC_INPUT_UNIT "/s is not finite: value refused",
                 r);
        }
        inst->d.ms.dudt = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    cc_instance *inst = (cc_instance *)c;
    cc_values dout;
    cc_report rep;
    size_t i;
    CHECK_STATE(inst, MASK_GET_OUTPUT_DERIVATIVES, "fmi2GetRealOutputDerivatives");
    CHECK_ARRAY(inst, nvr, vr, "fmi2GetRealOutputDerivatives", "vr[]");
    CHECK_ARRAY(inst, nvr, order, "fmi2GetRealOutputDerivatives", "order[]");
    CHECK_ARRAY(inst, nvr, value, "fmi2GetRealOutputDerivatives", "value[]");
    if (nvr == 0) return fmi2OK;
    if (!inst->d.initialized)
        FAIL(inst, "fmi2GetRealOutputDerivatives: not available before fmi2ExitInitializationMode (the instance "
                   "entered the error state before initialization)");
    rep.n_warnings = 0;
    if (cc_slave_output_derivatives(&inst->field, &inst->d.c, &inst->d.ms, &inst->d.set, &dout, &rep))
        FAIL(inst, "fmi2GetRealOutputDerivatives: %s", rep.error);
    for (i = 0; i < nvr; i++) {
        if (order[i] != 1)
            FAIL(inst, "fmi2GetRealOutputDerivatives: order = %d for %s: only first-order derivatives are provided",
                 (int)order[i], variable_name(vr[i]));
        if (vr[i] == CC_VR_INPUT || !real_output_of(inst, vr[i], &dout, &value[i]))
            FAIL(inst, "fmi2GetRealOutputDerivatives: value reference %u (%s) is not a Real output", (unsigned)vr[i],
                 variable_name(vr[i]));
        if (!isfinite(value[i]))
            FAIL(inst, "fmi2GetRealOutputDerivatives: d%s/dt is not finite (" CC_INPUT_NOUN
                       " out of floating-point range)", variable_name(vr[i]));
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    cc_instance *inst = (cc_instance *)c;
    cc_data *d;
    cc_report rep;
    fmi2Status status;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    char rt[40], rh[40], ru[40];
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK_STATE(inst, ST_STEP_COMPLETE, "fmi2DoStep");
    d = &inst->d;
#define REPRS() (repr(t, rt), repr(h, rh), repr(d->ms.u, ru)) /* formatted only when a message is logged */
    if (!isfinite(t)) {
        REPRS();
        FAIL(inst, "fmi2DoStep: currentCommunicationPoint = %s s is not finite: step refused", rt);
    }
    if (!(isfinite(h) && h > 0.0)) {
        REPRS();
        FAIL(inst, "fmi2DoStep: communication step size %s s is invalid (must be finite and > 0): step refused", rh);
    }
    if (!isfinite(t + h)) {
        REPRS();
        FAIL(inst, "fmi2DoStep: the step of %s s from %s s ends beyond the floating-point range: step refused", rh,
             rt);
    }
    if (fabs(t - d->time) > 1e-9 * (1.0 + fabs(d->time))) {
        char re[40];
        REPRS();
        repr(d->time, re);
        FAIL(inst, "fmi2DoStep: currentCommunicationPoint = %s s, expected %s s (the end of the last step): "
                   "step refused", rt, re);
    }
    /* the extrapolated input u + du/dt h, refused before anything changes when it (or du/dt h)
     * leaves the floating-point range: no non-finite input ever reaches the law or the state */
    if (d->ms.dudt != 0.0 && !(isfinite(d->ms.dudt * h) && isfinite(d->ms.u + d->ms.dudt * h))) {
        char rd[40], re[40];
        REPRS();
        repr(d->ms.dudt, rd);
        repr(d->ms.u + d->ms.dudt * h, re);
        FAIL(inst, "fmi2DoStep: the extrapolated " CC_INPUT_NOUN " " CC_INPUT_NAME " + d" CC_INPUT_NAME "/dt h = %s "
                   CC_INPUT_UNIT " + %s " CC_INPUT_UNIT "/s * %s s = %s " CC_INPUT_UNIT " at t + h is not finite: "
                   "step refused (the state is unchanged)", ru, rd, rh, re);
    }
    rep.n_warnings = 0;
    {
        const int failed = cc_slave_step(&inst->field, &d->c, &d->ms, &d->set, t, h, &rep);
        status = log_warnings(inst, &rep);
        if (failed) FAIL(inst, "%s", rep.error);
    }
    d->time = t + h;
    mark_dirty(inst);
    return status;
#undef REPRS
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, ST_ANY, "fmi2CancelStep");
    FAIL(inst, "fmi2CancelStep: fmi2DoStep is synchronous: there is no step in progress to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    cc_instance *inst = (cc_instance *)c;
    (void)s;
    (void)value;
    CHECK_STATE(inst, MASK_STATUS, "fmi2GetStatus");
    cc_log(inst, fmi2Discard, "fmi2GetStatus: no asynchronous step: nothing to report");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, MASK_STATUS, "fmi2GetRealStatus");
    if (!value) FAIL(inst, "fmi2GetRealStatus: argument value is NULL");
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->d.time;
        return fmi2OK;
    }
    cc_log(inst, fmi2Discard, "fmi2GetRealStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    cc_instance *inst = (cc_instance *)c;
    (void)value;
    CHECK_STATE(inst, MASK_STATUS, "fmi2GetIntegerStatus");
    cc_log(inst, fmi2Discard, "fmi2GetIntegerStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    cc_instance *inst = (cc_instance *)c;
    CHECK_STATE(inst, MASK_STATUS, "fmi2GetBooleanStatus");
    if (!value) FAIL(inst, "fmi2GetBooleanStatus: argument value is NULL");
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    cc_log(inst, fmi2Discard, "fmi2GetBooleanStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    cc_instance *inst = (cc_instance *)c;
    (void)value;
    CHECK_STATE(inst, MASK_STATUS, "fmi2GetStringStatus");
    cc_log(inst, fmi2Discard, "fmi2GetStringStatus: status kind %d is not available", (int)s);
    return fmi2Discard;
}

/* ------------------------------------------------------------------------ */
/* Model exchange: not supported (exported so that every FMI 2.0 symbol      */
/* resolves; each call is an error)                                           */
/* ------------------------------------------------------------------------ */

#define NOT_ME(fname)                                                                                              \
    do {                                                                                                           \
        cc_instance *inst = (cc_instance *)c;                                                                      \
        if (!inst) return fmi2Error;                                                                               \
        FAIL(inst, fname ": model exchange is not supported by " CC_MODEL_IDENTIFIER " (co-simulation only)");     \
    } while (0)

fmi2Status fmi2EnterEventMode(fmi2Component c) { NOT_ME("fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) { (void)e; NOT_ME("fmi2NewDiscreteStates"); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { NOT_ME("fmi2EnterContinuousTimeMode"); }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean nse, fmi2Boolean *em, fmi2Boolean *ts) {
    (void)nse; (void)em; (void)ts;
    NOT_ME("fmi2CompletedIntegratorStep");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { (void)time; NOT_ME("fmi2SetTime"); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NOT_ME("fmi2SetContinuousStates");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    NOT_ME("fmi2GetDerivatives");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    NOT_ME("fmi2GetEventIndicators");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NOT_ME("fmi2GetContinuousStates");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    NOT_ME("fmi2GetNominalsOfContinuousStates");
}
