/*
 * CartilageContact native model, driven by the approach: the closed form in displacement control
 * (a port of model/cartilage_contact/approach_law.py) and its combination with the history field
 * (approach_history.py), in C99 with libm only.
 *
 * K F = Y(delta0) = C (delta0 / c)^3 (eqs. 2.3Ph, 2.7Phb; c = delta_coef), F = K^-1 Y (eq. 8.7):
 * dF_int/dt = Y - chi F_int, F = Y - chi F_int; F_int, F and P_c are each advanced by their own
 * recursion over a step with the approach linear, through phi_k(x) = int_0^1 exp(-x (1 - u)) u^k du.
 * Below its running maximum the approach is unloading: the history field's obstacle problem in
 * displacement control (cc_field_solve_approach), the load the field's integral of the pressure.
 */
#ifndef CC_APPROACH_H
#define CC_APPROACH_H

#include "cc_model.h"

/* Relative tolerance of the monitor of the running maximum of the approach (APPROACH_RTOL). */
#define CC_APPROACH_RTOL 1e-12

/* State of the closed form in displacement control (ApproachState), with the scalars of
 * ApproachHistoryState that the history field's state (cc_field_state) does not hold: there,
 * fs.delta0 is field_delta0 (-1: the field's P only a warm start) and fs.load is field_F. */
typedef struct {
    double time;       /* [s] */
    double F_int;      /* int_0^t F dtau [N s] */
    double delta0_end; /* approach [m] held at `time` */
    double F_end;      /* F = Y - chi F_int [N] at `time` with that approach held */
    double p_centre;   /* P_c = K^-1 p0 [Pa] at `time` with that approach held (eq. 8.13) */
    double delta0_max; /* largest approach so far [m] */
    int valid;         /* 0 once the approach fell below delta0_max */
    double field_stiffness; /* dF/d delta0 [N/m] of the field's solution at fs.delta0 */
} cc_approach_history;

/* phi_k(x) = int_0^1 exp(-x (1 - u)) u^k du, k = 0..3, x >= 0 (approach_law.phi). */
double cc_phi(int k, double x);

/* Y = K F = C (delta0 / c)^3 [N]; 0 for delta0 <= 0 (KF_from_approach). */
double cc_approach_Y(const cc_constants *c, double delta0);

#endif
