/* The twin's episode as a plain scalar C loop: the baseline of figure 1 (bench/README.md).
 *
 * The same arithmetic as the numba kernels, in the same operation order, so that it gives the
 * same ISE (bench/run.py checks it to 1e-12 relative):
 *   control      cyl_arm_smc.laws.control_law with the `smc` sign law, computed torque on
 *                the nominal `lagrange` model (cyl_arm_sim.model.rigid_body_torque), the
 *                reference tabulated at the sample times (laws.tabulate_reference)
 *   advance      cyl_arm_sim.integrator.advance_state: RK4, zero-order hold over the period,
 *                `substeps` steps, f_ext at every stage time (no rows: the scenarios measured)
 *   acceleration cyl_arm_sim.model.lagrange_acceleration: q̈ = M⁻¹(τ − f_ext − C q̇ − F − G)
 *                of SPEC 1.1
 *   ISE          Δ·Σ_k Σ_i e_i(t_k)², summed in sample order
 * Parameters are packed as in PlantParams.as_array(): [m1, m2, m3, I1, g, Fv1, Fv2, Fv3,
 * model code]; only `lagrange` (code 0) is written here, the code is not read.
 * Built by bench/run.py with `gcc -O3 -march=native -ffp-contract=off` (no fused multiply-add:
 * the same roundings as the twin) and called through ctypes.
 */
#include <math.h>
#include <stdint.h>

enum { M1, M2, M3, I1, GRAVITY, FV1, FV2, FV3 };
enum { RUNNING, STATE_BOUND, SINGULAR_INERTIA };

static const double RCOND_SINGULAR = 1e-9;

static inline double dmin(double a, double b) { return a < b ? a : b; }
static inline double dmax(double a, double b) { return a > b ? a : b; }

/* q̈ of SPEC 1.1 at x = [q, q̇]; returns 0 when M is near-singular or q̈ is not finite. */
static inline int acceleration(const double *x, const double *tau, const double *p,
                               double *a) {
    const double f0 = 0.0, f1 = 0.0, f2 = 0.0;
    double m3q3 = p[M3] * x[2];
    double m11 = p[I1] + m3q3 * x[2];
    double m22 = p[M2] + p[M3];
    double m33 = p[M3];
    double rhs0 = tau[0] - f0 - 2.0 * m3q3 * x[5] * x[3] - p[FV1] * x[3];
    double rhs1 = tau[1] - f1 - p[FV2] * x[4] - (p[M2] + p[M3]) * p[GRAVITY];
    double rhs2 = tau[2] - f2 + m3q3 * x[3] * x[3] - p[FV3] * x[5];
    a[0] = rhs0 / m11;
    a[1] = rhs1 / m22;
    a[2] = rhs2 / m33;
    double rcond = dmin(m11, dmin(m22, m33)) / dmax(m11, dmax(m22, m33));
    return rcond >= RCOND_SINGULAR && isfinite(a[0] + a[1] + a[2]);
}

static inline int derivative(const double *x, const double *tau, const double *p, double *k) {
    double a[3];
    int ok = acceleration(x, tau, p, a);
    k[0] = x[3]; k[1] = x[4]; k[2] = x[5];
    k[3] = a[0]; k[4] = a[1]; k[5] = a[2];
    return ok;
}

/* One control period [t0, t0 + dt] with τ held, RK4 with `substeps` steps, in place. */
static int advance(double *x, const double *tau, double dt, int64_t substeps,
                   const double *p) {
    double k0[6], k1[6], k2[6], k3[6], stage[6], x0[6];
    for (int i = 0; i < 6; i++) x0[i] = x[i];
    double h = dt / (double)substeps;
    for (int64_t j = 0; j < substeps; j++) {
        int ok = derivative(x, tau, p, k0);
        for (int i = 0; i < 6; i++) stage[i] = x[i] + 0.5 * h * k0[i];
        ok &= derivative(stage, tau, p, k1);
        for (int i = 0; i < 6; i++) stage[i] = x[i] + 0.5 * h * k1[i];
        ok &= derivative(stage, tau, p, k2);
        for (int i = 0; i < 6; i++) stage[i] = x[i] + h * k2[i];
        ok &= derivative(stage, tau, p, k3);
        if (!ok) {
            for (int i = 0; i < 6; i++) x[i] = x0[i];
            return SINGULAR_INERTIA;
        }
        for (int i = 0; i < 6; i++)
            x[i] += h / 6.0 * (k0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]);
    }
    for (int i = 0; i < 3; i++)
        if (!(fabs(x[i]) < 100.0 && fabs(x[i + 3]) < 1e4)) return STATE_BOUND;
    return RUNNING;
}

static inline double sign(double s) { return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0); }

/* One episode of the sign-law SMC: genes [c1..c6, λ1..λ3], the reference tabulated at the
 * sample times (steps × 3 × 3: per joint q_d, q̇_d, q̈_d, as the twin tabulates it once per
 * scenario), nominal and plant parameters as above, |τ_i| limits (inf: none). Returns the
 * ISE; *status and *last_step as the twin's _episode. The gains' ratios a/b and λ/b are
 * computed once per episode, everything lives in registers or on the stack. */
double episode(const double *genes, const double *desired, const double *nominal,
               const double *plant, const double *torque_limit, const double *x0,
               int64_t period_ns, int64_t substeps, int64_t steps, int64_t *status,
               int64_t *last_step) {
    double x[6], tau[3], v[3], a_over_b[3], lam_over_b[3];
    for (int i = 0; i < 6; i++) x[i] = x0[i];
    for (int i = 0; i < 3; i++) {
        a_over_b[i] = genes[2 * i] / genes[2 * i + 1];
        lam_over_b[i] = genes[6 + i] / genes[2 * i + 1];
    }
    double dt = (double)period_ns / 1e9;
    double squared_error = 0.0;
    for (int64_t k = 0; k < steps; k++) {
        const double *row = desired + 9 * k;
        double err[3];
        for (int i = 0; i < 3; i++) {
            double a = genes[2 * i], b = genes[2 * i + 1];
            double e = row[3 * i] - x[i];
            double e_dot = row[3 * i + 1] - x[3 + i];
            double s = a * e + b * e_dot;
            v[i] = row[3 * i + 2] + a_over_b[i] * e_dot + lam_over_b[i] * sign(s);
            err[i] = e;
        }
        double m3q3 = nominal[M3] * x[2];
        tau[0] = (nominal[I1] + m3q3 * x[2]) * v[0] + 2.0 * m3q3 * x[5] * x[3];
        double m23 = nominal[M2] + nominal[M3];
        tau[1] = m23 * v[1] + m23 * nominal[GRAVITY];
        tau[2] = nominal[M3] * v[2] - m3q3 * x[3] * x[3];
        for (int i = 0; i < 3; i++)
            tau[i] = dmin(torque_limit[i], dmax(-torque_limit[i], tau[i]));
        for (int i = 0; i < 3; i++) squared_error += err[i] * err[i];
        int code = advance(x, tau, dt, substeps, plant);
        if (code != RUNNING) {
            *status = code;
            *last_step = k;
            return dt * squared_error;
        }
    }
    *status = RUNNING;
    *last_step = steps;
    return dt * squared_error;
}
