/* The closed loop of rtcli.core.control.closed_loop.run in C: the controller, the adaptation law
 * and the ETD2 step, sample by sample (see rtcli/core/control/compiled_loop.py, which compiles
 * this file once per machine and calls it through ctypes).
 *
 * Every operation is the Python loop's, in its order, in IEEE double precision: build
 * without -ffast-math and with -ffp-contract=off, so that no multiply-add is fused and
 * the numbers are the same on every machine. Arrays are C-contiguous; shapes are given
 * in the comments of `Loop`, N samples, s = 3 n + 2 states (positions, velocities,
 * currents... as `rtcli.core.mechanics.plant.Plant` orders them), G grid points, P parameters, M
 * model parameters, A adapted parameters.
 */
#include <math.h>
#include <stdint.h>

typedef struct {
    /* the plant and its tables */
    int64_t n, s, xi, grid, frictions;
    const int64_t *measured;     /* (3,) state index of φm, φ, x */
    const double *motor_column;  /* (n,) the rotation motor's speed from the velocities */
    const double *inductance;    /* (2,) H */
    const double *voltage_limit; /* (2,) V */
    double x_grid0, spacing;     /* m */
    const double *phi, *phi1, *phi2; /* (G, s, s) */
    const double *inverse_mass;      /* (G, n, n) */
    const double *drift;             /* (G, n, s) */
    const double *stiffness_dx;      /* (G, n, n) */
    const double *mass_dx;           /* (G, n, n) */
    const double *directions;        /* (frictions, n) */
    const double *levels, *speeds;   /* (frictions,) */
    /* sensors, schedule, regressors, settings */
    const double *resolution;  /* (3,) */
    const double *tacho_noise; /* (N,) rad/s */
    int64_t samples, models, count;
    const double *t;           /* (N,) s */
    const double *q_d, *dq_d;  /* (N, 3) */
    const double *u_stored;    /* (N, 2) V */
    const double *voltage;     /* (N, M, 2), or nothing when no model parameter moves */
    const double *windup, *windup_rate; /* (N,) */
    int64_t windup_moves, payload;
    double ts;
    int64_t feedforward;
    double x_min, x_max;
    const double *max_error; /* (3,) */
    double runaway;
    /* the adaptation */
    int64_t adaptive, n_adapted, n_moving;
    double windup_weight;
    const double *gain;       /* (A, A) Γ of the adapted parameters */
    const int64_t *adapted;   /* (A,) */
    const int64_t *moving;    /* the adapted model parameters */
    const double *reference;  /* (P,) */
    int64_t normalized, projected;
    const double *lower, *upper; /* (P,) */
    const double *dead_zone;     /* (3,) */
    const double *p2, *p3;       /* (3, 3) */
    const double *actuator_map;  /* (2, 3) */
    const double *sigma;         /* (P,) leakage rates */
    double proportional_ratio;
    int64_t update_every;
    const int64_t *gain_actuator; /* (6,) */
    const double *theta_stored;   /* (P,) */
    /* state carried between calls */
    double *z;           /* (s,) */
    double *previous_e;  /* (3,) */
    double *theta, *integral; /* (P,) */
    double *delta;       /* (M,) */
    double *history;     /* (updates, P) */
    double *update_times;
    int64_t *updates;    /* (1,) */
    double *scratch;     /* (4 s + 4 n + 2 P + A,) */
    /* outputs */
    double *out_q_true, *out_q_meas, *out_dq_meas, *out_e, *out_de; /* (N, 3) */
    double *out_ff, *out_fb, *out_cmd, *out_applied;                 /* (N, 2) */
    double *status; /* (4,) samples done, stop code, index, value */
} Loop;

/* Python's min and max of two numbers (the first when they compare equal). */
static double lesser(double a, double b) { return b < a ? b : a; }
static double greater(double a, double b) { return b > a ? b : a; }

static double sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : v); }

/* rtcli.core.mechanics.plant.remainder into g (s,), with work (4 n,) as scratch. */
static void plant_remainder(const Loop *L, int64_t j, const double *z, double *g, double *work) {
    const int64_t n = L->n, s = L->s, xi = L->xi;
    const double dx = z[xi] - (L->x_grid0 + L->spacing * (double)j);
    double *spring = work, *inertia = work + n, *nonlinear = work + 2 * n;
    const double *kdx = L->stiffness_dx + j * n * n, *mdx = L->mass_dx + j * n * n;
    for (int64_t r = 0; r < n; r++) {
        double a = 0.0, b = 0.0;
        for (int64_t c = 0; c < n; c++) {
            a += kdx[r * n + c] * z[c];
            b += mdx[r * n + c] * z[n + c];
        }
        spring[r] = a;
        inertia[r] = b;
    }
    double qkq = 0.0, vmv = 0.0;
    for (int64_t r = 0; r < n; r++) {
        qkq += z[r] * spring[r];
        vmv += z[n + r] * inertia[r];
    }
    const double dxdot = z[n + xi];
    for (int64_t r = 0; r < n; r++) nonlinear[r] = -dx * spring[r] - dxdot * inertia[r];
    nonlinear[xi] += 0.5 * (vmv - qkq);
    for (int64_t f = 0; f < L->frictions; f++) {
        double v = 0.0;
        for (int64_t c = 0; c < n; c++) v += L->directions[f * n + c] * z[n + c];
        const double force = L->levels[f] * (L->speeds[f] > 0.0 ? tanh(v / L->speeds[f]) : sign(v));
        for (int64_t c = 0; c < n; c++) nonlinear[c] -= L->directions[f * n + c] * force;
    }
    for (int64_t r = 0; r < s; r++) g[r] = 0.0;
    const double *im = L->inverse_mass + j * n * n, *dr = L->drift + j * n * s;
    for (int64_t r = 0; r < n; r++) {
        double acc = 0.0, d = 0.0;
        for (int64_t c = 0; c < n; c++) acc += im[r * n + c] * nonlinear[c];
        for (int64_t c = 0; c < s; c++) d += dr[r * s + c] * z[c];
        g[n + r] = acc - dx * d;
    }
}

static void stop(const Loop *L, int64_t k, int code, int64_t index, double value) {
    L->status[0] = (double)k;
    L->status[1] = (double)code;
    L->status[2] = (double)index;
    L->status[3] = value;
}

/* One step of the adaptation law at sample k (k < N - 1): the integral and, at an
 * update, θ. Returns 0, or 6 when a parameter leaves its bounds (status set). */
static int adapt(const Loop *L, int64_t k, const double *e, const double *de,
                 const double *sig, double *w, double *step_w, double *w_adapted) {
    const int64_t models = L->models, count = L->count, A = L->n_adapted;
    double e_dz[3], r[3], r_u[2];
    for (int i = 0; i < 3; i++) {
        const double beyond = fabs(e[i]) - L->dead_zone[i];
        e_dz[i] = beyond > 0.0 ? (e[i] > 0.0 ? 1.0 : -1.0) * beyond : 0.0;
    }
    for (int i = 0; i < 3; i++) {
        double acc = 0.0;
        for (int c = 0; c < 3; c++) acc += L->p2[i * 3 + c] * e_dz[c] + L->p3[i * 3 + c] * de[c];
        r[i] = acc;
    }
    for (int a = 0; a < 2; a++) {
        double acc = 0.0;
        for (int c = 0; c < 3; c++) acc += L->actuator_map[a * 3 + c] * r[c];
        r_u[a] = acc;
    }
    double norm = 1.0;
    for (int64_t i = 0; i < L->n_moving; i++) {
        const int64_t p = L->moving[i];
        const double *v = L->voltage + (k * models + p) * 2;
        double learning = v[0];
        if (p == L->payload) learning += L->windup_weight * L->windup[k];
        w[p] = learning * r_u[0] + v[1] * r_u[1];
        if (L->normalized) {
            const double size = learning * learning + v[1] * v[1];
            const double ref = L->reference[p];
            norm += size / (ref * ref);
        }
    }
    for (int64_t i = 0; i < L->n_moving; i++) w[L->moving[i]] /= norm;
    for (int g = 0; g < 6; g++) {
        w[models + g] = r_u[L->gain_actuator[g]] * sig[g];
        if (L->normalized) {
            const double ratio = sig[g] / L->reference[models + g];
            w[models + g] /= 1.0 + ratio * ratio;
        }
    }
    for (int64_t j = 0; j < A; j++) w_adapted[j] = w[L->adapted[j]];
    for (int64_t i = 0; i < A; i++) {
        double acc = 0.0;
        for (int64_t j = 0; j < A; j++) acc += L->gain[i * A + j] * w_adapted[j];
        step_w[L->adapted[i]] = acc;
    }
    for (int64_t i = 0; i < A; i++) {
        const int64_t p = L->adapted[i];
        w[p] = step_w[p];
        double value = L->integral[p]
                     + L->ts * (w[p] - L->sigma[p] * (L->integral[p] - L->theta_stored[p]));
        if (L->projected) value = lesser(greater(value, L->lower[p]), L->upper[p]);
        else if (p >= models && value < 0.0) value = 0.0;
        L->integral[p] = value;
    }
    if ((k + 1) % L->update_every == 0 || k == L->samples - 2) {
        for (int64_t i = 0; i < A; i++) {
            const int64_t p = L->adapted[i];
            double value = L->integral[p] + L->proportional_ratio * w[p];
            if (L->projected) value = lesser(greater(value, L->lower[p]), L->upper[p]);
            else if (p >= models && value < 0.0) value = 0.0;
            if (!(L->lower[p] <= value && value <= L->upper[p])) {
                stop(L, k + 1, 6, p, value);
                return 6;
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
    return 0;
}

/* Samples k0 .. k1 - 1 of the loop; status[0] = k1, or where and why the run stopped:
 * 1 non-finite state, 2 arm out of the stroke, 3 error bound, 4 non-finite voltage,
 * 5 runaway model voltage, 6 a parameter beyond its bounds. */
void rtcli_loop(const Loop *L, int64_t k0, int64_t k1) {
    const int64_t n = L->n, s = L->s, models = L->models, N = L->samples;
    double *g0 = L->scratch, *g1 = g0 + s, *forced = g1 + s, *predicted = forced + s;
    double *work = predicted + s, *w = work + 4 * n, *step_w = w + L->count;
    double *w_adapted = step_w + L->count;
    double *z = L->z;
    for (int64_t p = 0; p < L->count; p++) step_w[p] = 0.0;
    for (int64_t k = k0; k < k1; k++) {
        double q_now[3], y[3], e[3], de[3], sig[6], u_ff[2], u_fb[2], u[2];
        double path_offset = 0.0, rate_offset = 0.0;
        if (L->windup_moves) {
            path_offset = L->windup[k] * L->delta[L->payload];
            rate_offset = L->windup_rate[k] * L->delta[L->payload];
        }
        for (int i = 0; i < 3; i++) {
            q_now[i] = z[L->measured[i]];
            const double res = L->resolution[i];
            y[i] = res <= 0.0 ? q_now[i] : nearbyint(q_now[i] / res) * res;
            e[i] = L->q_d[k * 3 + i] - y[i];
        }
        e[0] += path_offset;
        double motor_speed = L->tacho_noise[k];
        for (int64_t c = 0; c < n; c++) motor_speed += L->motor_column[c] * z[n + c];
        for (int i = 0; i < 3; i++) de[i] = k > 0 ? (e[i] - L->previous_e[i]) / L->ts : 0.0;
        de[0] = L->dq_d[k * 3] + rate_offset - motor_speed;
        for (int i = 0; i < 3; i++) L->previous_e[i] = e[i];

        double total = 0.0;
        for (int64_t c = 0; c < s; c++) total += z[c];
        if (!isfinite(total)) {
            stop(L, k, 1, 0, 0.0);
            return;
        }
        if (!(L->x_min <= q_now[2] && q_now[2] <= L->x_max)) {
            stop(L, k, 2, 2, q_now[2]);
            return;
        }
        static const int order[3] = {1, 2, 0};
        for (int o = 0; o < 3; o++) {
            const int i = order[o];
            if (fabs(e[i]) > L->max_error[i]) {
                stop(L, k, 3, i, e[i]);
                return;
            }
        }

        for (int i = 0; i < 3; i++) {
            sig[i] = e[i];
            sig[3 + i] = de[i];
        }
        u_ff[0] = u_ff[1] = u_fb[0] = u_fb[1] = 0.0;
        if (L->feedforward) {
            for (int a = 0; a < 2; a++) {
                double acc = L->u_stored[k * 2 + a];
                for (int64_t i = 0; i < L->n_moving; i++) {
                    const int64_t p = L->moving[i];
                    const double *v = L->voltage + (k * models + p) * 2 + a;
                    /* the zero-order hold's average, as PathRegressors.held */
                    const double held = k == N - 1 ? v[0] : 0.5 * (v[0] + v[models * 2]);
                    acc += held * L->delta[p];
                }
                u_ff[a] = acc;
            }
        }
        for (int g = 0; g < 6; g++) u_fb[L->gain_actuator[g]] += L->theta[models + g] * sig[g];
        for (int a = 0; a < 2; a++) {
            const double command = u_ff[a] + u_fb[a];
            const double limit = L->voltage_limit[a];
            if (!isfinite(command)) {
                stop(L, k, 4, a, 0.0);
                return;
            }
            if (fabs(u_ff[a]) > L->runaway * limit) {
                stop(L, k, 5, a, u_ff[a]);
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
        }
        L->out_dq_meas[k * 3] = L->dq_d[k * 3] + rate_offset - de[0];
        L->out_dq_meas[k * 3 + 1] = L->dq_d[k * 3 + 1] - de[1];
        L->out_dq_meas[k * 3 + 2] = L->dq_d[k * 3 + 2] - de[2];

        if (L->adaptive && k < N - 1 && adapt(L, k, e, de, sig, w, step_w, w_adapted)) return;

        /* the plant across the sample: ETD2RK, as rtcli.core.mechanics.plant.etd2_step */
        int64_t jj = (int64_t)nearbyint((z[L->xi] - L->x_grid0) / L->spacing);
        jj = jj < 0 ? 0 : (jj > L->grid - 1 ? L->grid - 1 : jj);
        plant_remainder(L, jj, z, g0, work);
        /* the remainder acts on the accelerations only, the voltages on the currents */
        for (int64_t c = 0; c < s; c++) forced[c] = g0[c];
        forced[2 * n] = u[0] / L->inductance[0];
        forced[2 * n + 1] = u[1] / L->inductance[1];
        const double *phi = L->phi + jj * s * s, *phi1 = L->phi1 + jj * s * s;
        const double *phi2 = L->phi2 + jj * s * s;
        for (int64_t row = 0; row < s; row++) {
            double acc = 0.0;
            for (int64_t c = 0; c < s; c++) acc += phi[row * s + c] * z[c];
            for (int64_t c = n; c < s; c++) acc += phi1[row * s + c] * forced[c];
            predicted[row] = acc;
        }
        plant_remainder(L, jj, predicted, g1, work);
        for (int64_t row = 0; row < s; row++) {
            double acc = predicted[row];
            for (int64_t c = n; c < 2 * n; c++) acc += phi2[row * s + c] * (g1[c] - g0[c]);
            z[row] = acc;
        }
    }
    L->status[0] = (double)k1;
}

/* sizeof(Loop): the Python side checks that its view of the struct is this one. */
int64_t rtcli_loop_size(void) { return (int64_t)sizeof(Loop); }
