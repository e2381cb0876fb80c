/* fmi2_truck.c: the FMI 2.0 Model Exchange interface of the generated truck.
 *
 * Model-independent: the model is truck_fmu_eval(x, u, a, P) -> (xdot, y) of
 * truck_fmu_model.h (CasADi's C of the toolkit's symbolic truck on symbolic
 * parameters), and every size, value reference, start value and bound
 * comes from truck_fmu_config.h, written with modelDescription.xml.
 *
 * Every Real is stored in one array by value reference: parameters, states,
 * state derivatives, inputs, outputs (see truck_fmu_config.h).  Derivatives
 * and outputs are evaluated when asked for after a change.  No events, no
 * FMU state, no directional derivatives (the capability flags say so).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "truck_fmu_config.h"
#include "truck_fmu_model.h"
#include "truck_fmu_road.h"

typedef enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS, TERMINATED, FAILED } Mode;

typedef struct {
    const fmi2CallbackFunctions *functions;
    char name[128];
    int logging;
    Mode mode;
    double time;
    int stale; /* derivatives and outputs out of date */
    double r[N_VR];
    int road[N_INT];      /* road, road_class, road_seed (Integer value references 0..2) */
    int phases_of;        /* the seed the ISO phases below are of (-1: none yet) */
    double phase[ISO_N_WAVES];
} Instance;

static void logf_(Instance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[512];
    va_list args;
    if (!m || !m->functions || !m->functions->logger) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    m->functions->logger(m->functions->componentEnvironment, m->name, status, category, "%s",
                         text);
}

static fmi2Status fail(Instance *m, const char *fmt, const char *what) {
    logf_(m, fmi2Error, "logStatusError", fmt, what);
    return fmi2Error;
}

static void set_defaults(Instance *m) {
    memset(m->r, 0, sizeof m->r);
    memcpy(m->r + VR_P, parameter_start, sizeof parameter_start);
    memcpy(m->road, integer_start, sizeof integer_start);
    m->r[VR_ROAD_SPEED] = ROAD_SPEED_START;
    m->phases_of = -1;
    m->stale = 1;
}

/* The road inputs of the built-in road at the present time (road = 1 or 2). */
static void road_inputs(Instance *m) {
    const double v = m->r[VR_ROAD_SPEED];
    /* as Road.wheel_inputs: the rear wheel at v (t - L/v), L = a13 + a23 */
    const double lag = (m->r[VR_P + P_A13] + m->r[VR_P + P_A23]) / v;
    const double x[2] = {v * (m->time - lag), v * m->time};
    double *u = m->r + VR_U;
    int k;
    if (m->road[0] == 2 && m->phases_of != m->road[2]) {
        iso_phases((uint64_t)m->road[2], m->phase);
        m->phases_of = m->road[2];
    }
    for (k = 0; k < 2; k++) {
        double z = 0.0, dz = 0.0;
        if (m->road[0] == 2) {
            iso_height(m->road[1], m->phase, x[k], &z, &dz);
        } else if (x[k] >= 0.0) {
            const casadi_real *arg[1];
            casadi_real *res[2];
            casadi_int iw[truck_fmu_paper_road_SZ_IW + 1];
            casadi_real w[truck_fmu_paper_road_SZ_W + 1];
            arg[0] = &x[k];
            res[0] = &z;
            res[1] = &dz;
            truck_fmu_paper_road(arg, res, iw, w, 0);
        }
        u[k] = z;          /* u_rear, u_front */
        u[2 + k] = v * dz; /* their rates */
    }
}

static int evaluate(Instance *m) {
    casadi_int iw[truck_fmu_eval_SZ_IW + 1];
    casadi_real w[truck_fmu_eval_SZ_W + 1];
    const casadi_real *arg[truck_fmu_eval_SZ_ARG + 1];
    casadi_real *res[truck_fmu_eval_SZ_RES + 1];
    int i;
    if (!m->stale) return 0;
    if (m->road[0] != 0) road_inputs(m);
    arg[0] = m->r + VR_X;
    arg[1] = m->r + VR_U;
    arg[2] = m->r + VR_U + N_ROAD;
    arg[3] = m->r + VR_P;
    res[0] = m->r + VR_DX;
    res[1] = m->r + VR_Y;
    if (truck_fmu_eval(arg, res, iw, w, 0)) return 1;
    for (i = VR_DX; i < VR_ROAD_SPEED; i++)
        if (!isfinite(m->r[i]) && (i < VR_U || i >= VR_Y)) return 1;
    m->stale = 0;
    return 0;
}

/* ---------------------------------------------------------------- common */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance probe, *m;
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.functions = functions;
    snprintf(probe.name, sizeof probe.name, "%s", instanceName ? instanceName : "truck");
    if (fmuType != fmi2ModelExchange) {
        fail(&probe, "%s: this FMU supports Model Exchange only", probe.name);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fail(&probe, "%s: the GUID does not match this binary's modelDescription.xml",
             probe.name);
        return NULL;
    }
    m = functions && functions->allocateMemory
            ? (Instance *)functions->allocateMemory(1, sizeof(Instance))
            : (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    *m = probe;
    m->logging = loggingOn;
    m->mode = INSTANTIATED;
    set_defaults(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    if (m->functions && m->functions->freeMemory)
        m->functions->freeMemory(m);
    else
        free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!c) return fmi2Error;
    ((Instance *)c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Instance *)c)->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    m->stale = 1;
    if (evaluate(m)) {
        m->mode = FAILED;
        return fail(m, "%s: the model is not finite at the start: these parameters give no "
                       "static equilibrium (a singular equilibrium system)", m->name);
    }
    m->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Instance *)c)->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    m->mode = INSTANTIATED;
    m->time = 0.0;
    set_defaults(m);
    return fmi2OK;
}

/* ---------------------------------------------------------------- values */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) return fail(m, "%s: fmi2GetReal: unknown value reference", m->name);
        /* a state derivative or an output, or an input the built-in road gives */
        if (vr[i] >= VR_DX && vr[i] < VR_ROAD_SPEED &&
            (vr[i] < VR_U || vr[i] >= VR_Y || m->road[0] != 0) && evaluate(m))
            return fail(m, "%s: the model evaluated to a value that is not finite", m->name);
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

static fmi2Status set_parameter(Instance *m, fmi2ValueReference vr, double value) {
    const int k = (int)(vr - VR_P);
    const double lower = parameter_lower[k];
    const int ok = isfinite(value) && (parameter_strict[k] ? value > lower : value >= lower);
    if (m->mode != INSTANTIATED && m->mode != INITIALIZATION)
        return fail(m, "parameter '%s' can only be set before the end of initialization",
                    parameter_names[k]);
    if (!ok) {
        logf_(m, fmi2Error, "logStatusError",
              "parameter '%s' (%s) must be a finite number %s %g %s, got %g",
              parameter_names[k], parameter_docs[k], parameter_strict[k] ? ">" : ">=", lower,
              parameter_units[k], value);
        return fmi2Error;
    }
    m->r[vr] = value;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < VR_X) {
            if (set_parameter(m, vr[i], value[i]) != fmi2OK) return fmi2Error;
        } else if (vr[i] < VR_DX) {
            if (m->mode != INSTANTIATED && m->mode != INITIALIZATION)
                return fail(m, "%s: states are set by fmi2SetContinuousStates after "
                               "initialization", m->name);
            m->r[vr[i]] = value[i];
        } else if (vr[i] >= VR_U && vr[i] < VR_Y) {
            m->r[vr[i]] = value[i]; /* with a built-in road, its own values replace these */
        } else if (vr[i] == VR_ROAD_SPEED) {
            if (m->mode != INSTANTIATED && m->mode != INITIALIZATION)
                return fail(m, "%s: road_speed can only be set before the end of "
                               "initialization", m->name);
            if (!(isfinite(value[i]) && value[i] > 0.0 && value[i] <= ROAD_SPEED_MAX)) {
                logf_(m, fmi2Error, "logStatusError",
                      "road_speed must be a speed in (0, %g] m/s, got %g", ROAD_SPEED_MAX,
                      value[i]);
                return fmi2Error;
            }
            m->r[vr[i]] = value[i];
        } else {
            return fail(m, "%s: fmi2SetReal: the value reference is not settable (a state "
                           "derivative, an output or unknown)", m->name);
        }
    }
    m->stale = 1;
    return fmi2OK;
}

static fmi2Status none(Instance *m, size_t nvr, const char *what) {
    if (nvr == 0) return fmi2OK;
    return fail(m, "%s: this FMU has no variables of that type", what);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_INT) return fail(m, "%s: fmi2GetInteger: unknown value reference", m->name);
        value[i] = m->road[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr, (void)value;
    return none((Instance *)c, nvr, "fmi2GetBoolean");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr, (void)value;
    return none((Instance *)c, nvr, "fmi2GetString");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= N_INT) return fail(m, "%s: fmi2SetInteger: unknown value reference", m->name);
        if (m->mode != INSTANTIATED && m->mode != INITIALIZATION)
            return fail(m, "parameter '%s' can only be set before the end of initialization",
                        integer_names[vr[i]]);
        if (value[i] < integer_lower[vr[i]] || value[i] > integer_upper[vr[i]]) {
            logf_(m, fmi2Error, "logStatusError", "%s must be an integer from %d to %d (%s), got %d",
                  integer_names[vr[i]], integer_lower[vr[i]], integer_upper[vr[i]],
                  integer_docs[vr[i]], value[i]);
            return fmi2Error;
        }
        m->road[vr[i]] = value[i];
    }
    m->stale = 1;
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr, (void)value;
    return none((Instance *)c, nvr, "fmi2SetBoolean");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr, (void)value;
    return none((Instance *)c, nvr, "fmi2SetString");
}

/* ------------------------------------------- capabilities this FMU does not have */
#define UNSUPPORTED(what) fail((Instance *)c, "%s is not supported by this FMU", what)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return UNSUPPORTED("fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return UNSUPPORTED("fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return UNSUPPORTED("fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s, (void)n;
    return UNSUPPORTED("fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s, (void)b, (void)n;
    return UNSUPPORTED("fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)s, (void)b, (void)n;
    return UNSUPPORTED("fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return UNSUPPORTED("fmi2GetDirectionalDerivative");
}
/* Co-simulation entry points, for importers that bind every symbol */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean flag) {
    (void)t, (void)h, (void)flag;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return UNSUPPORTED("co-simulation"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s, (void)v;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)s, (void)v;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s, (void)v;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)s, (void)v;
    return UNSUPPORTED("co-simulation");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s, (void)v;
    return UNSUPPORTED("co-simulation");
}

/* ---------------------------------------------------------- model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Instance *)c)->mode = EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    if (!c) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Instance *)c)->mode = CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    if (!c) return fmi2Error;
    ((Instance *)c)->time = time; /* time enters through u (the built-in road's, if any) */
    if (((Instance *)c)->road[0] != 0) ((Instance *)c)->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (nx != N_X) return fail(m, "%s: fmi2SetContinuousStates: wrong number of states", m->name);
    memcpy(m->r + VR_X, x, N_X * sizeof(double));
    m->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (nx != N_X) return fail(m, "%s: fmi2GetDerivatives: wrong number of states", m->name);
    if (evaluate(m)) return fail(m, "%s: the derivatives are not finite", m->name);
    memcpy(dx, m->r + VR_DX, N_X * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni) {
    (void)z;
    if (!c) return fmi2Error;
    return ni == 0 ? fmi2OK : fail((Instance *)c, "%s: this FMU has no event indicators", ((Instance *)c)->name);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (nx != N_X) return fail(m, "%s: fmi2GetContinuousStates: wrong number of states", m->name);
    memcpy(x, m->r + VR_X, N_X * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    size_t i;
    if (!c) return fmi2Error;
    for (i = 0; i < nx && i < N_X; i++) x_nominal[i] = state_nominal[i];
    return fmi2OK;
}
