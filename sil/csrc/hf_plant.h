/*
 * hf_plant.h - the SIL's simulated ship stepped in C: the same hull (eq. 1, RK4), environment look-up (eq. 45,
 * precomputed series) and thruster model as sil/holdfast_sil/vessel.py, environment.py and thrusters.py.
 *
 * Not firmware: this is the world the firmware is tested against, written a second time in C because a
 * capability rose is thousands of runs and the Python loop costs most of each (docs/capability.md, "Speed").
 * Every expression is the Python one, in the same order, in IEEE double without contraction (-std=c99), calling
 * the same libm (cos, sin, floor) as Python's math module: the results are bit-identical
 * (tests/python/test_sil_plant_c.py runs both planes side by side, step by step, and whole scenarios).
 * The Python modules stay the readable reference; sim.py uses this one when it is built.
 */
#ifndef HF_PLANT_H
#define HF_PLANT_H

#include <stdint.h>

#define HF_PLANT_MAX_THR 16
#define HF_PLANT_MAX_FAULTS 32

/** Fault kinds (thrusters.FAULT_KINDS, same order). */
#define HF_FAULT_FAIL_ZERO 0
#define HF_FAULT_STUCK_AZIMUTH 1
#define HF_FAULT_REDUCED_THRUST 2

/** hf_plant_t.err: why the last call stopped (0: none). */
#define HF_ERR_GRID 1 /**< a time past the environment's precomputed grid (Python: IndexError) */

typedef struct {
    /* ---- hull (vessel.Vessel) */
    double eta[3];  /**< x m (north), y m (east), psi rad (unwrapped) */
    double nu[3];   /**< u, v m/s, r rad/s */
    double t;       /**< s */
    double Minv[9]; /**< M^-1, row-major */
    double A[9];    /**< -M^-1 D, row-major */
    /* ---- environment (environment.Environment; env_on = 0: NoEnvironment, d = 0) */
    int32_t env_on;
    int32_t same_cw; /**< current direction == wind direction (the look-up is done once) */
    int32_t same_ac; /**< wave direction == current direction */
    int64_t n_grid;  /**< length of qw, Ex, Ey, En */
    double inv_dt;   /**< 1 / dt_grid */
    double wf, cf, af; /**< wind, current, wave directions (from), deg */
    double qc;       /**< 0.5 rho_w Vc^2 L^2 */
    double L;        /**< ship length, m (yaw moments) */
    const double *qw;  /**< 0.5 rho_a V(t)^2 L^2 on the grid */
    const double *Ex, *Ey, *En; /**< slowly varying wave drift |z|^2 on the grid */
    const double *wind_ld, *cur_ld, *dir_ld; /**< per 1-deg interval (a0, a1, a2, b0-a0, b1-a1, b2-a2) */
    int64_t n_ld;    /**< entries of each *_ld table */
    const double *g2; /**< growing weather: w(t)^2 on the grid, scaling every load (NULL: no ramp) */
    /* ---- thrusters (thrusters.Thrusters) */
    int32_t n_thr;
    double f[HF_PLANT_MAX_THR];
    double alpha[HF_PLANT_MAX_THR];
    double x[HF_PLANT_MAX_THR], y[HF_PLANT_MAX_THR];
    double fmax[HF_PLANT_MAX_THR], fmin[HF_PLANT_MAX_THR];       /**< present limits (a derating scales them) */
    double fmax0[HF_PLANT_MAX_THR], fmin0[HF_PLANT_MAX_THR];     /**< the specs' limits */
    double df_up[HF_PLANT_MAX_THR], df_dn[HF_PLANT_MAX_THR];
    double T_f[HF_PLANT_MAX_THR], T_a[HF_PLANT_MAX_THR], wmax[HF_PLANT_MAX_THR];
    int32_t tunnel[HF_PLANT_MAX_THR], dead[HF_PLANT_MAX_THR], stuck[HF_PLANT_MAX_THR];
    int64_t n_saturated;
    /* pending faults, sorted by time (stable, as Python's sorted) */
    int32_t n_faults, next_fault;
    double fault_t[HF_PLANT_MAX_FAULTS];
    int32_t fault_kind[HF_PLANT_MAX_FAULTS];
    int32_t fault_thr[HF_PLANT_MAX_FAULTS];
    double fault_factor[HF_PLANT_MAX_FAULTS];
    int32_t err;
} hf_plant_t;

/** d = tau_wind + tau_wave + tau_cu (eq. 2), body axes, at time t and heading psi (Environment.load). */
void hf_plant_load(hf_plant_t *p, double t, double psi, double out[3]);
/** tau_T = sum_i B_i(alpha_i) f_i (Thrusters.tau). */
void hf_plant_tau(const hf_plant_t *p, double out[3]);
/** Activate every fault whose time has come (Thrusters.apply_faults). */
void hf_plant_apply_faults(hf_plant_t *p, double t);
/** One RK4 step of h seconds with tau held (Vessel.step). */
void hf_plant_hull_step(hf_plant_t *p, double h, const double tau[3]);
/** Every thruster h seconds toward its command (Thrusters.step). */
void hf_plant_thr_step(hf_plant_t *p, double h, const double *f_cmd, const double *alpha_cmd);
/**
 * One control period of sim.py's loop after the controller's step: n_sub physics steps of h.
 * use_thr != 0 (section 4.2): tau_0 = tau0 (B(alpha) f of the state logged at the period's start), later
 * sub-steps apply due faults and re-form B(alpha) f; the thrusters move toward (f_cmd, alpha_cmd).
 * use_thr == 0 (section 4.1): tau0 (= tau_c) is held over the whole period.
 * Returns 0, or HF_ERR_GRID (state as far as it got).
 */
int32_t hf_plant_period(hf_plant_t *p, int32_t n_sub, double h, int32_t use_thr, const double tau0[3],
                        const double *f_cmd, const double *alpha_cmd);

/**
 * The environment's precomputation (Environment.__init__), the same values numpy forms:
 * hf_env_phasors: ph[i][j] = exp(i (w_j t_i + eps_j)) as cos + i sin, complex (re, im interleaved), row i of
 *                 n_w (glibc's sincos gives the bits of its cos and sin);
 * hf_env_cos: out[i][j] = amp_j cos(w_j t_i + phi_j) (the wind's gust terms; w_j = 2 pi f_j formed by the caller).
 */
void hf_env_phasors(const double *t, int64_t n_t, const double *w, const double *eps, int32_t n_w, double *ph);
void hf_env_cos(const double *t, int64_t n_t, const double *w, const double *phi, int32_t n_w, const double *amp,
                double *out);

#endif /* HF_PLANT_H */
