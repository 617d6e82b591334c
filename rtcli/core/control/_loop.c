/* The closed loop in C: the controller, the adaptation law and the ETD2 step of the plant,
 * sample by sample (rtcli/core/control/compiled_loop.py builds the structs and calls
 * rtcli_loop through ctypes; rtcli/core/control/closed_loop.py is the same loop in Python).
 *
 * The two loops give the same numbers to the bit: each performs the operations written
 * here, in this order, in IEEE double precision. Every sum runs from its first term to its
 * last, one addition at a time (no blocked, pairwise or fused sums); build without
 * -ffast-math and with -ffp-contract=off, so that no multiply-add is fused. The only
 * library functions are tanh (friction; the Python loop calls the C library's through
 * math.tanh) and nearbyint (the encoders; Python's round, both half to even).
 *
 * Arrays are C-contiguous; shapes are given in the comments, N samples, n mechanical DOF,
 * s = 2 n + 2 states ([q, q', currents], as rtcli.core.mechanics.plant.Plant orders them),
 * G grid points, P parameters, M model parameters, A adapted parameters.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

/* Why a run stopped: status[1] (rtcli.core.control.run_result.StopCode mirrors these,
 * and a test reads them from this file). */
#define STOP_NONE 0
#define STOP_NON_FINITE_STATE 1
#define STOP_OUT_OF_STROKE 2
#define STOP_ERROR_BOUND 3
#define STOP_NON_FINITE_VOLTAGE 4
#define STOP_RUNAWAY_VOLTAGE 5
#define STOP_PARAMETER_BOUND 6

/* How the voltage computed at t_k acts (the computation delay τ; rtcli.core.control.
 * sample_hold.Hold mirrors these): over [t_k, t_k+1) (τ = 0), over [t_k+1, t_k+2)
 * (τ = Ts), or from t_k + τ, the previous one held over [t_k, t_k + τ). */
#define HOLD_NOW 0
#define HOLD_PREVIOUS 1
#define HOLD_SPLIT 2

/* The plant and its step tables: what every run of one plant shares. */
typedef struct {
    int64_t n, s, xi, grid, frictions;
    const int64_t *measured;     /* (3,) state index of φm, φ, x */
    const double *motor_column;  /* (n,) the rotation motor's speed from the velocities */
    const double *inductance;    /* (2,) H */
    const double *voltage_limit; /* (2,) V */
    const double *x_grid;        /* (G,) m */
    double spacing;              /* m */
    int64_t hold;                /* HOLD_* */
    double lead;                 /* τ / Ts: how far ahead the board reads its table */
    const double *phi_a, *phi1_a, *phi2_a; /* (G, s, s) over the sample's first part */
    const double *phi_b, *phi1_b, *phi2_b; /* (G, s, s) over its second (HOLD_SPLIT) */
    const double *inverse_mass;      /* (G, n, n) */
    const double *drift;             /* (G, n, s) */
    const double *stiffness_dx;      /* (G, n, n) */
    const double *mass_dx;           /* (G, n, n) */
    const double *directions;        /* (frictions, n) */
    const double *levels, *speeds;   /* (frictions,) */
} Plant;

/* One run: sensors, schedule, regressors, bounds, the law, its state and its outputs. */
typedef struct {
    const Plant *plant;
    const double *resolution;  /* (3,) encoders, 0: exact */
    const double *tacho_noise; /* (N,) rad/s */
    int64_t samples;
    double ts;
    const double *t;           /* (N,) s */
    const double *q_d, *dq_d;  /* (N, 3) */
    const double *u_stored;    /* (N, 2) V */
    int64_t feedforward;
    int64_t models, paths;     /* M, W */
    const double *voltage;     /* (N, M, 2), or nothing when no model parameter moves */
    const double *windup, *windup_rate; /* (N, W): the motor path per unit of each */
    const int64_t *path_parameters;     /* (W,) the parameters that move the motor path */
    const int64_t *path_column_of;      /* (M,) each model parameter's column, or -1 */
    double x_min, x_max;
    const double *max_error;   /* (3,) */
    double runaway;
    int64_t gains;                 /* the feedback gains, P = M + gains */
    const int64_t *gain_actuator;  /* (gains,) the motor each acts on */
    const int64_t *gain_signal;    /* (gains,) its signal in [e (3), e' (3)] */
    int64_t adaptive, count, n_adapted, n_moving, n_path_moving;
    double windup_weight;
    const double *gain;       /* (A, A) Γ of the adapted parameters */
    const int64_t *adapted;   /* (A,) */
    const int64_t *moving;    /* the adapted model parameters */
    const int64_t *path_moving; /* (n_path_moving,) the columns of the adapted path ones */
    const double *reference;  /* (P,) */
    int64_t normalized, projected;
    const double *lower, *upper; /* (P,) */
    const double *dead_zone;     /* (3,) */
    const double *p2, *p3;       /* (3, 3) */
    const double *actuator_map;  /* (2, 3) */
    const double *sigma;         /* (P,) leakage rates */
    double proportional_ratio;
    int64_t update_every;
    const double *theta_stored;  /* (P,) */
    /* state carried between calls */
    double *z;           /* (s,) */
    double *previous_e;  /* (3,) */
    double *previous_u;  /* (2,) the voltage acting at the start of the sample */
    double *theta, *integral; /* (P,) */
    double *delta;       /* (M,) */
    double *history;     /* (updates, P) */
    double *update_times;
    int64_t *updates;    /* (1,) */
    double *scratch;     /* (4 s + 4 n + 2 P + A,) */
    /* outputs, (N, 3) and (N, 2) */
    double *out_q_true, *out_q_meas, *out_dq_meas, *out_e, *out_de, *out_e_true, *out_de_true;
    double *out_ff, *out_fb, *out_cmd, *out_applied;
    double *status; /* (4,) samples done, stop code, index, value */
} Loop;

/* Python's min and max of two numbers (the first when they compare equal). */
static double lesser(double a, double b) { return b < a ? b : a; }
static double greater(double a, double b) { return b > a ? b : a; }

static double sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : v); }

/* Σ a[c] b[c], c = 0 .. size - 1, from the first term (size >= 1). */
static double dot(const double *a, const double *b, int64_t size) {
    double acc = a[0] * b[0];
    for (int64_t c = 1; c < size; c++) acc += a[c] * b[c];
    return acc;
}

/* rtcli.core.mechanics.plant.remainder into g (s,), with work (4 n,) as scratch. */
static void plant_remainder(const Plant *P, int64_t j, const double *z, double *g, double *work) {
    const int64_t n = P->n, s = P->s, xi = P->xi;
    const double dx = z[xi] - P->x_grid[j];
    double *spring = work, *inertia = work + n, *nonlinear = work + 2 * n;
    const double *kdx = P->stiffness_dx + j * n * n, *mdx = P->mass_dx + j * n * n;
    for (int64_t r = 0; r < n; r++) {
        spring[r] = dot(kdx + r * n, z, n);
        inertia[r] = dot(mdx + r * n, z + n, n);
    }
    const double qkq = dot(z, spring, n), vmv = dot(z + n, inertia, n);
    const double dxdot = z[n + xi];
    for (int64_t r = 0; r < n; r++) nonlinear[r] = -dx * spring[r] - dxdot * inertia[r];
    nonlinear[xi] += 0.5 * (vmv - qkq);
    for (int64_t f = 0; f < P->frictions; f++) {
        const double *d = P->directions + f * n;
        const double v = dot(d, z + n, n);
        const double force = P->levels[f] * (P->speeds[f] > 0.0 ? tanh(v / P->speeds[f]) : sign(v));
        for (int64_t c = 0; c < n; c++) nonlinear[c] -= d[c] * force;
    }
    for (int64_t r = 0; r < s; r++) g[r] = 0.0;
    const double *im = P->inverse_mass + j * n * n, *dr = P->drift + j * n * s;
    for (int64_t r = 0; r < n; r++) g[n + r] = dot(im + r * n, nonlinear, n) - dx * dot(dr + r * s, z, s);
}

/* The plant across one part of a sample with the voltages u held: ETD2RK, as
 * rtcli.core.mechanics.plant.etd2_step; scratch (4 s + 4 n,). */
static void etd2(const Plant *P, const double *phi_all, const double *phi1_all,
                 const double *phi2_all, double *z, const double *u, double *scratch) {
    const int64_t n = P->n, s = P->s;
    double *g0 = scratch, *g1 = g0 + s, *forced = g1 + s, *predicted = forced + s;
    double *work = predicted + s;
    int64_t j = (int64_t)nearbyint((z[P->xi] - P->x_grid[0]) / P->spacing);
    j = j < 0 ? 0 : (j > P->grid - 1 ? P->grid - 1 : j);
    plant_remainder(P, j, z, g0, work);
    /* the remainder acts on the accelerations only, the voltages on the currents */
    for (int64_t c = 0; c < s; c++) forced[c] = g0[c];
    forced[2 * n] = u[0] / P->inductance[0];
    forced[2 * n + 1] = u[1] / P->inductance[1];
    const double *phi = phi_all + j * s * s, *phi1 = phi1_all + j * s * s;
    const double *phi2 = phi2_all + j * s * s;
    for (int64_t row = 0; row < s; row++) {
        double acc = dot(phi + row * s, z, s);
        for (int64_t c = n; c < s; c++) acc += phi1[row * s + c] * forced[c];
        predicted[row] = acc;
    }
    plant_remainder(P, j, predicted, g1, work);
    for (int64_t row = 0; row < s; row++) {
        double acc = predicted[row];
        for (int64_t c = n; c < 2 * n; c++) acc += phi2[row * s + c] * (g1[c] - g0[c]);
        z[row] = acc;
    }
}

/* The zero-order hold's average over [t_k, t_k+1) of samples v[k * stride] of a
 * continuous signal (as PathRegressors.held): the mean of k and k + 1, the last as is. */
static double held(const Loop *L, const double *v, int64_t stride, int64_t k) {
    return k == L->samples - 1 ? v[k * stride] : 0.5 * (v[k * stride] + v[(k + 1) * stride]);
}

/* What a table of held values (row k for [t_k, t_k+1)) holds for the sample the voltage
 * computed at t_k acts in, from t_k + τ: the board knows its own delay and reads its
 * table τ ahead (a blend of rows k and k + 1; the last row past the end). `is_held`: the
 * table's rows are samples of a continuous signal, to be held first (`held`). */
static double ahead(const Loop *L, const double *table, int64_t stride, int64_t k, int is_held) {
    const int64_t next = k + 1 < L->samples ? k + 1 : L->samples - 1;
    const double now = is_held ? held(L, table, stride, k) : table[k * stride];
    if (L->plant->hold == HOLD_NOW) return now;
    const double then = is_held ? held(L, table, stride, next) : table[next * stride];
    if (L->plant->hold == HOLD_PREVIOUS) return then;
    return (1.0 - L->plant->lead) * now + L->plant->lead * then;
}

static void stop(const Loop *L, int64_t k, int code, int64_t index, double value) {
    L->status[0] = (double)k;
    L->status[1] = (double)code;
    L->status[2] = (double)index;
    L->status[3] = value;
}

/* Held inside the law's bounds when it projects; the feedback gains non-negative in any
 * case (p >= M). */
static double projected(const Loop *L, int64_t p, double value) {
    if (L->projected) return lesser(greater(value, L->lower[p]), L->upper[p]);
    if (p >= L->models && value < 0.0) return 0.0;
    return value;
}

/* One step of the adaptation law at sample k (k < N - 1): the integral and, at an
 * update, θ. Returns STOP_NONE, or STOP_PARAMETER_BOUND when an adapted parameter leaves
 * its bounds (status set). sig (6,) = [e, e']. */
static int adapt(const Loop *L, int64_t k, const double *e, const double *de,
                 const double *sig, double *w, double *step_w, double *w_adapted) {
    const int64_t models = L->models, count = L->count, A = L->n_adapted;
    double e_dz[3], terms[3], r[3], r_u[2];
    for (int i = 0; i < 3; i++) {
        const double beyond = fabs(e[i]) - L->dead_zone[i];
        e_dz[i] = beyond > 0.0 ? (e[i] > 0.0 ? 1.0 : -1.0) * beyond : 0.0;
    }
    for (int i = 0; i < 3; i++) {
        for (int c = 0; c < 3; c++) terms[c] = L->p2[i * 3 + c] * e_dz[c] + L->p3[i * 3 + c] * de[c];
        r[i] = terms[0] + terms[1] + terms[2];
    }
    for (int a = 0; a < 2; a++) r_u[a] = dot(L->actuator_map + a * 3, r, 3);
    double norm = 1.0;
    for (int64_t i = 0; i < L->n_moving; i++) {
        const int64_t p = L->moving[i];
        const double *v = L->voltage + (k * models + p) * 2;
        double learning = v[0];
        const int64_t column = L->path_column_of[p];
        if (column >= 0) learning += L->windup_weight * L->windup[k * L->paths + column];
        w[p] = learning * r_u[0] + v[1] * r_u[1];
        if (L->normalized) {
            const double ref = L->reference[p];
            norm += (learning * learning + v[1] * v[1]) / (ref * ref);
        }
    }
    for (int64_t i = 0; i < L->n_moving; i++) w[L->moving[i]] /= norm;
    for (int64_t g = 0; g < L->gains; g++) {
        const double signal = sig[L->gain_signal[g]];
        w[models + g] = r_u[L->gain_actuator[g]] * signal;
        if (L->normalized) {
            const double ratio = signal / L->reference[models + g];
            w[models + g] /= 1.0 + ratio * ratio;
        }
    }
    for (int64_t j = 0; j < A; j++) w_adapted[j] = w[L->adapted[j]];
    for (int64_t i = 0; i < A; i++) step_w[L->adapted[i]] = dot(L->gain + i * A, w_adapted, A);
    for (int64_t i = 0; i < A; i++) {
        const int64_t p = L->adapted[i];
        const double leak = L->sigma[p] * (L->integral[p] - L->theta_stored[p]);
        L->integral[p] = projected(L, p, L->integral[p] + L->ts * (step_w[p] - leak));
    }
    if ((k + 1) % L->update_every == 0 || k == L->samples - 2) {
        for (int64_t i = 0; i < A; i++) {
            const int64_t p = L->adapted[i];
            const double value = projected(L, p, L->integral[p] + L->proportional_ratio * step_w[p]);
            if (!(L->lower[p] <= value && value <= L->upper[p])) {
                stop(L, k + 1, STOP_PARAMETER_BOUND, p, value);
                return STOP_PARAMETER_BOUND;
            }
            L->theta[p] = value;
        }
        double *row = L->history + L->updates[0] * count;
        for (int64_t p = 0; p < count; p++) row[p] = L->theta[p];
        for (int64_t i = 0; i < L->n_moving; i++) {
            const int64_t p = L->moving[i];
            L->delta[p] = L->theta[p] - L->theta_stored[p];
        }
        L->update_times[L->updates[0]] = L->t[k + 1];
        L->updates[0] += 1;
    }
    return STOP_NONE;
}

/* Samples k0 .. k1 - 1 of the loop; status[0] = k1, or where and why the run stopped. */
void rtcli_loop(const Loop *L, int64_t k0, int64_t k1) {
    const Plant *P = L->plant;
    const int64_t n = P->n, s = P->s, models = L->models, N = L->samples;
    double *plant_scratch = L->scratch;
    double *w = plant_scratch + 4 * s + 4 * n, *step_w = w + L->count;
    double *w_adapted = step_w + L->count;
    double *z = L->z;
    for (int64_t p = 0; p < L->count; p++) step_w[p] = 0.0;
    for (int64_t k = k0; k < k1; k++) {
        double q_d[3], dq_d[3], q_now[3], dq_now[3], y[3], e[3], de[3], sig[6];
        double u_ff[2], u_fb[2], u[2];
        /* 1. the readings: encoders, the rotation motor's tacho, the errors */
        for (int i = 0; i < 3; i++) {
            q_d[i] = L->q_d[k * 3 + i];
            dq_d[i] = L->dq_d[k * 3 + i];
        }
        for (int64_t i = 0; i < L->n_path_moving; i++) {
            const int64_t column = L->path_moving[i], p = L->path_parameters[column];
            q_d[0] += L->windup[k * L->paths + column] * L->delta[p];
            dq_d[0] += L->windup_rate[k * L->paths + column] * L->delta[p];
        }
        for (int i = 0; i < 3; i++) {
            q_now[i] = z[P->measured[i]];
            dq_now[i] = z[n + P->measured[i]];
            const double res = L->resolution[i];
            y[i] = res <= 0.0 ? q_now[i] : nearbyint(q_now[i] / res) * res;
            e[i] = q_d[i] - y[i];
        }
        const double motor_speed = dot(P->motor_column, z + n, n) + L->tacho_noise[k];
        for (int i = 0; i < 3; i++) de[i] = k > 0 ? (e[i] - L->previous_e[i]) / L->ts : 0.0;
        de[0] = dq_d[0] - motor_speed;
        for (int i = 0; i < 3; i++) L->previous_e[i] = e[i];

        /* 2. a state beyond its bounds stops the run */
        double total = z[0];
        for (int64_t c = 1; c < s; c++) total += z[c];
        if (!isfinite(total)) {
            int64_t axis = 0;
            while (axis < 3 && isfinite(q_now[axis])) axis++;
            stop(L, k, STOP_NON_FINITE_STATE, axis < 3 ? axis : 0, 0.0);
            return;
        }
        if (!(L->x_min <= q_now[2] && q_now[2] <= L->x_max)) {
            stop(L, k, STOP_OUT_OF_STROKE, 2, q_now[2]);
            return;
        }
        static const int order[3] = {1, 2, 0};
        for (int o = 0; o < 3; o++) {
            const int i = order[o];
            if (fabs(e[i]) > L->max_error[i]) {
                stop(L, k, STOP_ERROR_BOUND, i, e[i]);
                return;
            }
        }

        /* 3. the voltages: the stored table with the adapted model part, and the PD */
        for (int i = 0; i < 3; i++) {
            sig[i] = e[i];
            sig[3 + i] = de[i];
        }
        for (int a = 0; a < 2; a++) {
            u_fb[a] = 0.0;
            u_ff[a] = 0.0;
            if (!L->feedforward) continue;
            double acc = ahead(L, L->u_stored + a, 2, k, 0);
            for (int64_t i = 0; i < L->n_moving; i++) {
                const int64_t p = L->moving[i];
                acc += ahead(L, L->voltage + p * 2 + a, models * 2, k, 1) * L->delta[p];
            }
            u_ff[a] = acc;
        }
        for (int64_t g = 0; g < L->gains; g++)
            u_fb[L->gain_actuator[g]] += L->theta[models + g] * sig[L->gain_signal[g]];
        for (int a = 0; a < 2; a++) {
            const double command = u_ff[a] + u_fb[a];
            const double limit = P->voltage_limit[a];
            if (!isfinite(command)) {
                stop(L, k, STOP_NON_FINITE_VOLTAGE, a, 0.0);
                return;
            }
            if (fabs(u_ff[a]) > L->runaway * limit) {
                stop(L, k, STOP_RUNAWAY_VOLTAGE, a, u_ff[a]);
                return;
            }
            u[a] = lesser(greater(command, -limit), limit);
            L->out_ff[k * 2 + a] = u_ff[a];
            L->out_fb[k * 2 + a] = u_fb[a];
            L->out_cmd[k * 2 + a] = command;
            L->out_applied[k * 2 + a] = u[a];
        }
        for (int i = 0; i < 3; i++) {
            L->out_q_true[k * 3 + i] = q_now[i];
            L->out_q_meas[k * 3 + i] = y[i];
            L->out_e[k * 3 + i] = e[i];
            L->out_de[k * 3 + i] = de[i];
            L->out_e_true[k * 3 + i] = q_d[i] - q_now[i];
            L->out_de_true[k * 3 + i] = dq_d[i] - dq_now[i];
            L->out_dq_meas[k * 3 + i] = dq_d[i] - de[i];
        }

        /* 4. the adaptation law */
        if (L->adaptive && k < N - 1 && adapt(L, k, e, de, sig, w, step_w, w_adapted)) return;

        /* 5. the plant across the sample, the voltage acting as the board's delay says */
        if (P->hold == HOLD_NOW) {
            etd2(P, P->phi_a, P->phi1_a, P->phi2_a, z, u, plant_scratch);
        } else {
            etd2(P, P->phi_a, P->phi1_a, P->phi2_a, z, L->previous_u, plant_scratch);
            if (P->hold == HOLD_SPLIT) etd2(P, P->phi_b, P->phi1_b, P->phi2_b, z, u, plant_scratch);
        }
        L->previous_u[0] = u[0];
        L->previous_u[1] = u[1];
    }
    L->status[0] = (double)k1;
}

/* The structs' layouts, so that the Python side can check its view of them field by
 * field: each field's name and offset, in declaration order. */
#define PLANT_FIELDS(X)                                                                     \
    X(Plant, n) X(Plant, s) X(Plant, xi) X(Plant, grid) X(Plant, frictions)                 \
    X(Plant, measured) X(Plant, motor_column) X(Plant, inductance) X(Plant, voltage_limit)  \
    X(Plant, x_grid) X(Plant, spacing) X(Plant, hold) X(Plant, lead) X(Plant, phi_a)        \
    X(Plant, phi1_a)                                                                        \
    X(Plant, phi2_a) X(Plant, phi_b) X(Plant, phi1_b) X(Plant, phi2_b)                      \
    X(Plant, inverse_mass) X(Plant, drift) X(Plant, stiffness_dx) X(Plant, mass_dx)         \
    X(Plant, directions) X(Plant, levels) X(Plant, speeds)
#define LOOP_FIELDS(X)                                                                      \
    X(Loop, plant) X(Loop, resolution) X(Loop, tacho_noise) X(Loop, samples) X(Loop, ts)    \
    X(Loop, t) X(Loop, q_d) X(Loop, dq_d) X(Loop, u_stored) X(Loop, feedforward)            \
    X(Loop, models) X(Loop, paths) X(Loop, voltage) X(Loop, windup) X(Loop, windup_rate)    \
    X(Loop, path_parameters) X(Loop, path_column_of) X(Loop, x_min) X(Loop, x_max)          \
    X(Loop, max_error) X(Loop, runaway) X(Loop, gains) X(Loop, gain_actuator)               \
    X(Loop, gain_signal) X(Loop, adaptive) X(Loop, count) X(Loop, n_adapted)                \
    X(Loop, n_moving) X(Loop, n_path_moving) X(Loop, windup_weight) X(Loop, gain)           \
    X(Loop, adapted) X(Loop, moving) X(Loop, path_moving) X(Loop, reference)                \
    X(Loop, normalized)                                                                     \
    X(Loop, projected) X(Loop, lower) X(Loop, upper) X(Loop, dead_zone) X(Loop, p2)         \
    X(Loop, p3) X(Loop, actuator_map) X(Loop, sigma) X(Loop, proportional_ratio)            \
    X(Loop, update_every) X(Loop, theta_stored) X(Loop, z) X(Loop, previous_e)              \
    X(Loop, previous_u) X(Loop, theta) X(Loop, integral) X(Loop, delta) X(Loop, history)    \
    X(Loop, update_times) X(Loop, updates) X(Loop, scratch) X(Loop, out_q_true)             \
    X(Loop, out_q_meas) X(Loop, out_dq_meas) X(Loop, out_e) X(Loop, out_de)                 \
    X(Loop, out_e_true) X(Loop, out_de_true) X(Loop, out_ff) X(Loop, out_fb)                \
    X(Loop, out_cmd) X(Loop, out_applied) X(Loop, status)
#define OFFSET(type, field) (int64_t) offsetof(type, field),
#define NAME(type, field) #field "\0"

static const int64_t plant_offsets[] = {PLANT_FIELDS(OFFSET) (int64_t)sizeof(Plant)};
static const int64_t loop_offsets[] = {LOOP_FIELDS(OFFSET) (int64_t)sizeof(Loop)};
static const char plant_names[] = PLANT_FIELDS(NAME);
static const char loop_names[] = LOOP_FIELDS(NAME);

/* The offsets of struct `which` (0: Plant, 1: Loop), its size last; *names its field names,
 * each ended by a NUL. Returns the number of fields. */
int64_t rtcli_layout(int64_t which, const int64_t **offsets, const char **names) {
    *offsets = which == 0 ? plant_offsets : loop_offsets;
    *names = which == 0 ? plant_names : loop_names;
    return which == 0 ? (int64_t)(sizeof(plant_offsets) / sizeof(int64_t)) - 1
                      : (int64_t)(sizeof(loop_offsets) / sizeof(int64_t)) - 1;
}
