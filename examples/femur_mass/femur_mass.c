/*
 * FemurMass: a one-body dynamics FMU (FMI 2.0 co-simulation, C99, libm only) for the
 * co-simulation example examples/cosim_libcosim.py.
 *
 * A femur-like rigid mass on the tibia, moving along the joint axis only.  x is the approach
 * of the bones (positive pressing them together, 0 at first contact), v = dx/dt:
 *
 *     m dv/dt = m g + f_muscle(t) - c v - F_c(t),        dx/dt = v
 *
 *     f_muscle(t) = muscle_peak * S(t / rise_time),  S(u) = u^3 (10 - 15 u + 6 u^2) on [0, 1],
 *                   1 beyond (a C2 rise then a hold)
 *     F_c(t)      = max(0, F + stiffness (x(t) - delta0_ref))
 *
 * F is the contact force (input, from the contact FMU), stiffness its tangent dF/d delta0
 * (input, default 0) and delta0_ref the approach at which both were evaluated (input).  With
 * stiffness = 0 the contact force is held over the step (plain explicit exchange); with the
 * contact FMU's stiffness the contact acts as a linearised spring inside the step
 * (linearly implicit coupling).  c stands for the damping of the joint's soft tissue.
 *
 * fmi2DoStep integrates with the classical fourth-order Runge-Kutta method on equal
 * sub-steps of at most 0.02 / rho, rho = c/m + sqrt(stiffness/m) (a bound on the spectral
 * radius of the linearised system), so that the sub-stepping error stays far below any
 * coupling error.  Outputs: delta0 = x, velocity = v, muscle_force = f_muscle(t), and
 * delta0_start, the approach at the start of the last step (what a Jacobi master such as
 * libcosim's gave the contact FMU for the contact force that arrives next).
 *
 * Headers: the standard FMI 2.0 headers (fmi2Functions.h and the two it includes).
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef FM_GUID /* given by the builder (-DFM_GUID=...) */
#error "FM_GUID undefined"
#endif

enum {
    VR_F,
    VR_STIFFNESS,
    VR_DELTA0_REF,
    VR_DELTA0,
    VR_VELOCITY,
    VR_MUSCLE_FORCE,
    VR_DELTA0_START,
    VR_MASS,
    VR_DAMPING,
    VR_GRAVITY,
    VR_MUSCLE_PEAK,
    VR_RISE_TIME,
    VR_DELTA0_INITIAL,
    VR_VELOCITY_INITIAL,
    N_VR
};

#define FIRST_PARAMETER VR_MASS
#define MAX_SUBSTEPS 100000000.0

enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR };

typedef struct {
    double value[N_VR];
    double time;
    int machine;
    fmi2CallbackFunctions cb;
    char *name;
} fm_instance;

static const double START[N_VR] = {
    0.0, 0.0, 0.0,       /* F, stiffness, delta0_ref */
    0.0, 0.0, 0.0, 0.0,  /* outputs */
    10.0, 1.0e4, 9.81,   /* mass [kg], damping [N s/m], gravity [m/s2] */
    1500.0, 0.5,         /* muscle_peak [N], rise_time [s] */
    0.0, 0.0,            /* delta0_initial [m], velocity_initial [m/s] */
};

static void logf_(fm_instance *fm, fmi2Status status, const char *fmt, ...) {
    char buffer[512];
    va_list ap;
    if (fm->cb.logger == NULL) return;
    va_start(ap, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, ap);
    va_end(ap);
    fm->cb.logger(fm->cb.componentEnvironment, fm->name, status, status == fmi2OK ? "logAll" : "logStatusError",
                  "%s", buffer);
}

static fmi2Status fail(fm_instance *fm, const char *fmt, const char *what, double value) {
    char message[256];
    snprintf(message, sizeof message, fmt, what, value);
    logf_(fm, fmi2Error, "%s", message);
    fm->machine = ST_ERROR;
    return fmi2Error;
}

static double muscle_force(const fm_instance *fm, double t) {
    double peak = fm->value[VR_MUSCLE_PEAK], rise = fm->value[VR_RISE_TIME];
    double u = t / rise;
    if (u <= 0.0) return 0.0;
    if (u >= 1.0) return peak;
    return peak * u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

/* dx/dt, dv/dt at time t */
static void rhs(const fm_instance *fm, double t, double x, double v, double *dx, double *dv) {
    const double *p = fm->value;
    double contact = p[VR_F] + p[VR_STIFFNESS] * (x - p[VR_DELTA0_REF]);
    if (contact < 0.0) contact = 0.0; /* the bones push, never pull */
    *dx = v;
    *dv = p[VR_GRAVITY] + (muscle_force(fm, t) - p[VR_DAMPING] * v - contact) / p[VR_MASS];
}

static void update_outputs(fm_instance *fm) { fm->value[VR_MUSCLE_FORCE] = muscle_force(fm, fm->time); }

/* ------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)on;
    (void)n;
    (void)categories;
    return c == NULL ? fmi2Error : fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fm_instance *fm;
    (void)fmuResourceLocation;
    (void)visible;
    (void)loggingOn;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, FM_GUID) != 0) {
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "FemurMass: co-simulation only, GUID %s expected", FM_GUID);
        return NULL;
    }
    fm = (fm_instance *)functions->allocateMemory(1, sizeof(fm_instance));
    if (fm == NULL) return NULL;
    memset(fm, 0, sizeof *fm);
    fm->cb = *functions;
    if (instanceName == NULL) instanceName = "FemurMass";
    fm->name = (char *)functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (fm->name == NULL) {
        functions->freeMemory(fm);
        return NULL;
    }
    strcpy(fm->name, instanceName);
    memcpy(fm->value, START, sizeof START);
    fm->machine = ST_INSTANTIATED;
    return fm;
}

void fmi2FreeInstance(fmi2Component c) {
    fm_instance *fm = (fm_instance *)c;
    if (fm == NULL) return;
    fm->cb.freeMemory(fm->name);
    fm->cb.freeMemory(fm);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    fm_instance *fm = (fm_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (fm == NULL || fm->machine != ST_INSTANTIATED) return fmi2Error;
    fm->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    fm_instance *fm = (fm_instance *)c;
    if (fm == NULL || fm->machine != ST_INSTANTIATED) return fmi2Error;
    fm->machine = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fm_instance *fm = (fm_instance *)c;
    const double *p;
    if (fm == NULL || fm->machine != ST_INIT) return fmi2Error;
    p = fm->value;
    if (!(p[VR_MASS] > 0.0 && isfinite(p[VR_MASS]))) return fail(fm, "FemurMass: %s = %g must be > 0", "mass", p[VR_MASS]);
    if (!(p[VR_DAMPING] >= 0.0 && isfinite(p[VR_DAMPING])))
        return fail(fm, "FemurMass: %s = %g must be >= 0", "damping", p[VR_DAMPING]);
    if (!(p[VR_RISE_TIME] > 0.0 && isfinite(p[VR_RISE_TIME])))
        return fail(fm, "FemurMass: %s = %g must be > 0", "rise_time", p[VR_RISE_TIME]);
    if (!isfinite(p[VR_GRAVITY] + p[VR_MUSCLE_PEAK] + p[VR_DELTA0_INITIAL] + p[VR_VELOCITY_INITIAL]))
        return fail(fm, "FemurMass: %s must be finite (sum %g)", "gravity, muscle_peak and the initial state",
                    p[VR_GRAVITY] + p[VR_MUSCLE_PEAK] + p[VR_DELTA0_INITIAL] + p[VR_VELOCITY_INITIAL]);
    fm->value[VR_DELTA0] = p[VR_DELTA0_INITIAL];
    fm->value[VR_VELOCITY] = p[VR_VELOCITY_INITIAL];
    fm->value[VR_DELTA0_START] = p[VR_DELTA0_INITIAL];
    update_outputs(fm);
    fm->machine = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    fm_instance *fm = (fm_instance *)c;
    if (fm == NULL) return fmi2Error;
    fm->machine = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fm_instance *fm = (fm_instance *)c;
    if (fm == NULL) return fmi2Error;
    memcpy(fm->value, START, sizeof START);
    fm->time = 0.0;
    fm->machine = ST_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    fm_instance *fm = (fm_instance *)c;
    size_t i;
    if (fm == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) return fail(fm, "FemurMass: %s %g unknown", "value reference", (double)vr[i]);
        value[i] = fm->value[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    fm_instance *fm = (fm_instance *)c;
    size_t i;
    if (fm == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR || (vr[i] > VR_DELTA0_REF && vr[i] < FIRST_PARAMETER))
            return fail(fm, "FemurMass: %s %g cannot be set", "value reference", (double)vr[i]);
        if (vr[i] >= FIRST_PARAMETER && fm->machine != ST_INSTANTIATED && fm->machine != ST_INIT)
            return fail(fm, "FemurMass: %s %g is a fixed parameter, set before initialization", "value reference",
                        (double)vr[i]);
        if (!isfinite(value[i])) return fail(fm, "FemurMass: %s = %g must be finite", "input", value[i]);
        fm->value[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t0, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    fm_instance *fm = (fm_instance *)c;
    double x, v, t, rho, n, dt;
    long k, steps;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (fm == NULL || fm->machine != ST_STEP) return fmi2Error;
    if (!(h > 0.0 && isfinite(h))) return fail(fm, "FemurMass: %s = %g must be > 0", "step size", h);
    rho = fm->value[VR_DAMPING] / fm->value[VR_MASS];
    if (fm->value[VR_STIFFNESS] > 0.0) rho += sqrt(fm->value[VR_STIFFNESS] / fm->value[VR_MASS]);
    n = ceil(h * rho / 0.02);
    if (n < 1.0) n = 1.0;
    if (n > MAX_SUBSTEPS) return fail(fm, "FemurMass: %s %g: more than 1e8 sub-steps", "step size", h);
    steps = (long)n;
    dt = h / n;
    x = fm->value[VR_DELTA0];
    v = fm->value[VR_VELOCITY];
    fm->value[VR_DELTA0_START] = x;
    for (k = 0; k < steps; k++) {
        double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
        t = t0 + (double)k * dt;
        rhs(fm, t, x, v, &k1x, &k1v);
        rhs(fm, t + 0.5 * dt, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, &k2x, &k2v);
        rhs(fm, t + 0.5 * dt, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, &k3x, &k3v);
        rhs(fm, t + dt, x + dt * k3x, v + dt * k3v, &k4x, &k4v);
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    if (!(isfinite(x) && isfinite(v))) return fail(fm, "FemurMass: %s %g: the state left the floating-point range", "step at t", t0);
    fm->value[VR_DELTA0] = x;
    fm->value[VR_VELOCITY] = v;
    fm->time = t0 + h;
    update_outputs(fm);
    return fmi2OK;
}

/* ---- not supported: a minimal FMU without Integer/Boolean/String variables, FMU states,
 * directional derivatives or input derivatives --------------------------------------- */

#define UNSUPPORTED(fn)                                                                 \
    do {                                                                                \
        if (c != NULL) logf_((fm_instance *)c, fmi2Error, "FemurMass: %s is not supported", fn); \
        return fmi2Error;                                                               \
    } while (0)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2GetInteger");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2GetBoolean");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2GetString");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2SetInteger");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2SetBoolean");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED("fmi2SetString");
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    UNSUPPORTED("fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    UNSUPPORTED("fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    UNSUPPORTED("fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s;
    (void)size;
    UNSUPPORTED("fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)s;
    (void)b;
    (void)size;
    UNSUPPORTED("fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    (void)s;
    (void)b;
    (void)size;
    UNSUPPORTED("fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    (void)u;
    (void)nu;
    (void)k;
    (void)nk;
    (void)dk;
    (void)du;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED("fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    UNSUPPORTED("fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    fm_instance *fm = (fm_instance *)c;
    if (fm != NULL && value != NULL && s == fmi2LastSuccessfulTime) {
        *value = fm->time;
        return fmi2OK;
    }
    UNSUPPORTED("fmi2GetRealStatus (other than fmi2LastSuccessfulTime)");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    UNSUPPORTED("fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    UNSUPPORTED("fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    UNSUPPORTED("fmi2GetStringStatus");
}
