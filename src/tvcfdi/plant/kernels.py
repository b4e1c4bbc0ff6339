"""Compiled kernels of the nonlinear EMA-TVC plant (numba, ``cache=True``).

Everything here works on float64 arrays and scalars only: the state ``x``
(:mod:`tvcfdi.plant.layout`), the packed parameters ``p``
(:func:`tvcfdi.plant.parameters.pack_plant`), the held voltages ``v_d, v_q`` [V] and the
vehicle-induced load ``load`` [N m] (at the motor shaft or about the gimbal, as packed). The
equations, the stick-slip scheme and the energy bookkeeping are in ``docs/plant.md``; the
comments here name the equations they implement.

Public kernels
--------------
``derivatives(x, v_d, v_q, load, p, dx)``
    the right-hand side at ``x`` (the shaft frozen when ``x[SLIP] == 0`` and a set-valued
    friction term is on); ``dx[SLIP] = 0``.
``step(x, v_d, v_q, load, p, h, n_sub)``
    advance ``x`` in place by ``n_sub`` fixed steps of size ``h`` each (``n_sub * h`` in all:
    one current-loop tick is ``h = 1 / (current_rate n_sub)``), voltages and load held;
    classical RK4 with the stick-slip events of docs/plant.md.
``step_batch_vector(X, V_D, V_Q, LOAD, C, CTF, h, n_sub, W, VF)``
    :func:`step_prepared` for a batch of runs, the rigid-nut sliding runs in vectorised stages
    (tiles of ``LANES`` runs), the others by the scalar step; the same bits; the closed-loop
    simulator's plant step.
``step_tracked(x, v_d, v_q, load, p, h, n_sub, e)``
    the same, and adds the energy of each flow over the interval to ``e`` (``N_ENERGY``
    entries, joules, order of :data:`tvcfdi.plant.layout.ENERGY_NAMES`).
``inverter_limit(v_d, v_q, v_dc)``
    the SVPWM limit: phase-voltage amplitude at most ``v_dc / sqrt(3)``, which in the
    project's power-invariant dq scaling is ``|v_dq| <= v_dc / sqrt(2)``.
power and energy functions
    ``power_terms``, ``electrical_power``, ``load_power``, ``copper_loss_power``,
    ``friction_loss_power``, ``hysteresis_loss_power``, ``transmission_loss_power``,
    ``damping_loss_power``, ``gimbal_damping_power``, ``nozzle_power``, ``stored_energy``,
    ``nozzle_energy``.
signals
    ``compliance_force`` (F_e, what a load cell measures; ``compliance_force_prepared`` with
    the prepared constants), ``stroke`` (the nut position, what
    the LVDT measures), ``motor_torque``, ``transmission``, ``holding_torque``,
    ``vehicle_load`` (the nozzle equation's load from vehicle accelerations;
    ``vehicle_load_rows`` for a batch, vectorised, the same bits).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import tvcfdi.plant.layout as layout
from tvcfdi.plant.layout import (
    P_B_A,
    P_B_E,
    P_BACKLASH,
    P_C_S,
    P_COGGING_PERIODS,
    P_COGGING_TORQUE,
    P_CONTACT_RATIO,
    P_COULOMB_FORCE,
    P_DC_BUS,
    P_ETA_BACK,
    P_ETA_DIRECT,
    P_HYSTERESIS_TORQUE,
    P_J_E,
    P_J_R,
    P_J_SCREW,
    P_K_E,
    P_K_S,
    P_K_T,
    P_L_A,
    P_L_E,
    P_L_G,
    P_L_M,
    P_LOAD_AT,
    P_LOAD_FRICTION,
    P_M_E,
    P_MOTOR_COULOMB,
    P_POLE_PAIRS,
    P_R_M,
    P_ROD_MASS,
    P_SMOOTH_FORCE,
    P_SMOOTH_VELOCITY,
    P_STRIBECK_FORCE,
    P_STRIBECK_VELOCITY,
    P_SW_BACK_EMF,
    P_SW_BACKLASH,
    P_SW_COGGING,
    P_SW_CROSS_COUPLING,
    P_SW_FOUR_QUADRANT,
    P_SW_FRICTION,
    P_SW_HYSTERESIS,
    P_SW_INVERTER_LIMIT,
    P_SW_ROD_MASS,
    P_SW_SMOOTH,
    P_VISCOUS_FRICTION,
    SLIP,
)
from tvcfdi.tvc.params import SVPWM_DQ_VOLTAGE_FACTOR

#: The layout these kernels were written for. Numba folds the layout's integers into the cached
#: machine code and does not notice when layout.py changes; a mismatch here means: update the
#: kernels for the new layout, then this literal (which also invalidates numba's cache).
BUILT_FOR_LAYOUT = "2700c98df767df7a"
if layout.signature() != BUILT_FOR_LAYOUT:  # pragma: no cover - a development-time guard
    raise ImportError(f"tvcfdi.plant.kernels was written for layout {BUILT_FOR_LAYOUT}, but "
                      f"tvcfdi.plant.layout is now {layout.signature()}: update the kernels "
                      "and BUILT_FOR_LAYOUT")

#: SVPWM: phase amplitude <= v_dc / sqrt(3), i.e. |v_dq| <= sqrt(3/2) v_dc / sqrt(3) in the
#: power-invariant dq scaling of this project (docs/plant.md, "Inverter"); the ACC limits its
#: voltage vector at the same radius (tvcfdi.tvc.params.Limits.dq_voltage_limit).
DQ_VOLTAGE_LIMIT_FACTOR = SVPWM_DQ_VOLTAGE_FACTOR

#: relative slack of the voltage limit (keeps inverter_limit idempotent under rounding)
LIMIT_SLACK = 1e-12
#: at most this many friction events (stop, reversal, breakaway) inside one step
MAX_EVENTS = 8
#: the Stribeck term exp(-(v/v_s)^2) is dropped beyond this (v/v_s)^2: exp(-40) = 4e-18
STRIBECK_CUTOFF = 40.0
#: halvings tried when locating a zero crossing of the shaft speed by bisection (fallback)
MAX_HALVINGS = 60
#: regula-falsi iterations locating a stop or a breakaway inside a step, and their tolerances
#: (the speed left when the shaft is stopped, relative to its speed at the step's start; the
#: bracket width relative to the step)
MAX_REFINE = 40
EVENT_SPEED_TOL = 1e-10
EVENT_TIME_TOL = 1e-10

# --- sin, cos and log without libm ---------------------------------------------------------------
# fdlibm's polynomial kernels (the coefficients of musl's __sin.c, __cos.c and log.c), in plain
# arithmetic: inlined, they need no call into libm, and a loop over the runs that uses them
# vectorises (its lanes and its scalar remainder round alike: no fastmath, no FMA contraction,
# so a run's bits do not depend on its place in the batch). Error at most 1 ulp against glibc
# (tests/plant/test_plant_libm.py checks); docs/simulator-performance.md has the figures.
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5, _LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_PIO2 = 1.57079632679489661923
_INVPIO2 = 6.36619772367581382433e-01
# pi/2 in two parts, the first with 33 bits (n * _PIO2_1 is exact for |n| < 2^20)
_PIO2_1, _PIO2_1T = 1.57079632673412561417e+00, 6.07710050650619224932e-11
#: |x| up to which sin_reduced is within 1 ulp (the two-part reduction of pi/2)
SIN_REDUCTION_LIMIT = 1.0e5


@njit(cache=True, inline="always")
def kernel_sin(x):
    """sin(x) for |x| <= pi/4 (fdlibm __kernel_sin without a tail)."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    return x + z * x * (_S1 + z * r)


@njit(cache=True, inline="always")
def kernel_cos(x):
    """cos(x) for |x| <= pi/4 (fdlibm __kernel_cos without a tail)."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + z * r)


@njit(cache=True, inline="always")
def _sin_cos_in_range(x):
    """``(sin x, cos x)`` for ``|x| <= SIN_REDUCTION_LIMIT`` (the reduction of
    :func:`sin_reduced` and :func:`cos_reduced`, which add libm beyond it): x = q pi/2 + y with
    pi/2 in two parts, then the quadrant's polynomial. Without a branch (both polynomials
    computed, one selected), so that a loop over runs that calls it vectorises; an unused
    result costs nothing once inlined."""
    n = math.floor(x * _INVPIO2 + 0.5)
    y = (x - n * _PIO2_1) - n * _PIO2_1T
    q = np.int64(n)
    ks = kernel_sin(y)
    kc = kernel_cos(y)
    # sin(q pi/2 + y) for q mod 4 = 0, 1, 2, 3: sin y, cos y, -sin y, -cos y;
    # cos(q pi/2 + y): cos y, -sin y, -cos y, sin y
    odd = (q & 1) != 0
    vs = kc if odd else ks
    vc = ks if odd else kc
    return (-vs if (q & 2) != 0 else vs), (-vc if ((q + 1) & 2) != 0 else vc)


@njit(cache=True, inline="always")
def sin_reduced(x):
    """sin(x), within 1 ulp of glibc's for |x| <= SIN_REDUCTION_LIMIT (math.sin beyond it)."""
    if not abs(x) <= SIN_REDUCTION_LIMIT:
        return math.sin(x)
    return _sin_cos_in_range(x)[0]


@njit(cache=True, inline="always")
def cos_reduced(x):
    """cos(x), within 1 ulp of glibc's for |x| <= SIN_REDUCTION_LIMIT (math.cos beyond it)."""
    if not abs(x) <= SIN_REDUCTION_LIMIT:
        return math.cos(x)
    return _sin_cos_in_range(x)[1]


@njit(cache=True, inline="always")
def cos_turns(m):
    """cos(2 pi m / 2^53) for an integer ``0 <= m < 2^53`` (uint64): the quarter turn and the
    remainder are exact in integers, so only the polynomial rounds."""
    i = np.int64(m)
    q = (i + (np.int64(1) << 50)) >> 51          # the nearest quarter turn, 0..4
    a = float(i - (q << 51)) * (_PIO2 / 2251799813685248.0)   # remainder in [-pi/4, pi/4]
    # cos(q pi/2 + a) for q mod 4 = 0, 1, 2, 3: cos a, -sin a, -cos a, sin a (two selects,
    # not a chain of branches: the loops over the runs vectorise)
    v = kernel_sin(a) if (q & 1) != 0 else kernel_cos(a)
    return -v if ((q + 1) & 2) != 0 else v


_P1, _P2 = 1.66666666666666019037e-01, -2.77777777770155933842e-03
_P3, _P4 = 6.61375632143793436117e-05, -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08
_INVLN2 = 1.44269504088896338700e+00


@njit(cache=True, inline="always")
def exp_stribeck(x):
    """exp(x) for ``-STRIBECK_CUTOFF <= x <= 0`` (fdlibm's e_exp.c algorithm; one division;
    the scale 2^k built from its bits: no subnormal in this range)."""
    k = math.floor(x * _INVLN2 + 0.5)
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    rr = r * r
    c = r - rr * (_P1 + rr * (_P2 + rr * (_P3 + rr * (_P4 + rr * _P5))))
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return y * np.uint64(np.uint64(k + 1023) << np.uint64(52)).view(np.float64)


@njit(cache=True, inline="always")
def log_positive(x):
    """log(x) for a positive normal ``x`` (fdlibm's e_log.c algorithm; one division)."""
    ix = np.float64(x).view(np.uint64)
    hx = np.int64(ix >> np.uint64(32)) + (0x3ff00000 - 0x3fe6a09e)
    k = (hx >> 20) - 0x3ff
    hx = (hx & 0x000fffff) + 0x3fe6a09e
    f = np.uint64((np.uint64(hx) << np.uint64(32)) | (ix & np.uint64(0xffffffff))).view(
        np.float64) - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    r = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7))) + w * (_LG2 + w * (_LG4 + w * _LG6))
    dk = float(k)
    return s * (hfsq + r) + dk * _LN2_LO - hfsq + f + dk * _LN2_HI


# --- derived constants, computed once per call from the packed parameters -----------------------
(C_R, C_INVL, C_KT, C_NP, C_PSIB, C_LX, C_JM, C_INVJM, C_BV, C_LG, C_KS, C_CS, C_LA, C_INVJG,
 C_JG, C_KE, C_BE, C_TF0, C_TS, C_INVVS, C_TH, C_MU, C_CBAR, C_DCL, C_FOURQ, C_TCOG, C_NCOG,
 C_MROD, C_RROD, C_COMPLIANT, C_GAP, C_KC, C_CC, C_KR, C_CR, C_INVM, C_LOADM, C_LOADN, C_SMOOTH,
 C_INVVR, C_EPS, C_SETVAL, C_VLIM, C_L) = range(44)
N_DERIVED = 44


@njit(cache=True)
def prepare_into(p, c):
    """Fill ``c`` (``N_DERIVED`` entries) with the constants of the right-hand side, derived
    from the packed parameters ``p`` with the switches applied."""
    fric = p[P_SW_FRICTION] != 0.0
    hyst = p[P_SW_HYSTERESIS] != 0.0
    fourq = p[P_SW_FOUR_QUADRANT] != 0.0
    cog = p[P_SW_COGGING] != 0.0
    lg = p[P_L_G]
    m = p[P_ROD_MASS]
    rod_separate = p[P_SW_ROD_MASS] != 0.0 and m > 0.0
    # motor-side inertia: rotor + screw, plus the rod reflected through L_g^2 when it is lumped
    # (the J_a of Eq. 16); as a body of its own the rod sits on the nut side of the screw
    jm = p[P_J_R] + p[P_J_SCREW] + (0.0 if rod_separate else m * lg * lg)
    l_m = p[P_L_M]
    kt = p[P_K_T]
    psi = kt / p[P_POLE_PAIRS]  # Eq. 7: k_t = n_p Psi (power-invariant dq); see docs/plant.md
    ks = p[P_K_S]
    cs = p[P_C_S]
    if fourq:
        c_d = 1.0 / p[P_ETA_DIRECT] - 1.0  # loss per unit of ideal power, driving
        c_b = 1.0 - p[P_ETA_BACK]  # loss per unit of ideal power, back-driven
        cbar = lg * 0.5 * (c_d + c_b)
        dcl = lg * 0.5 * (c_d - c_b)
    else:  # Eq. 2: C_load = L_g F / eta_direct in every quadrant
        cbar = 0.0
        dcl = lg * (1.0 / p[P_ETA_DIRECT] - 1.0)
    ratio = p[P_CONTACT_RATIO]
    compliant = p[P_SW_BACKLASH] != 0.0 and p[P_BACKLASH] > 0.0 and rod_separate
    jg = p[P_J_E] + p[P_M_E] * p[P_L_E] ** 2  # Eq. 15 with the parallel-axis term M_e L_e^2
    mrod = m if rod_separate else 0.0
    c[C_R] = p[P_R_M]
    c[C_INVL] = 1.0 / l_m
    c[C_KT] = kt
    c[C_NP] = p[P_POLE_PAIRS]
    c[C_PSIB] = psi if p[P_SW_BACK_EMF] != 0.0 else 0.0
    c[C_LX] = l_m if p[P_SW_CROSS_COUPLING] != 0.0 else 0.0
    c[C_JM] = jm
    c[C_INVJM] = 1.0 / jm
    c[C_BV] = p[P_B_A] + (lg * lg * p[P_VISCOUS_FRICTION] if fric else 0.0)
    c[C_LG] = lg
    c[C_KS] = ks
    c[C_CS] = cs
    c[C_LA] = p[P_L_A]
    c[C_INVJG] = 1.0 / jg
    c[C_JG] = jg
    c[C_KE] = p[P_K_E]
    c[C_BE] = p[P_B_E]
    c[C_TF0] = (p[P_MOTOR_COULOMB] + lg * p[P_COULOMB_FORCE]) if fric else 0.0
    c[C_TS] = lg * p[P_STRIBECK_FORCE] if fric else 0.0
    c[C_INVVS] = 1.0 / p[P_STRIBECK_VELOCITY]
    c[C_TH] = p[P_HYSTERESIS_TORQUE] if hyst else 0.0
    c[C_MU] = lg * p[P_LOAD_FRICTION] if fric else 0.0
    c[C_CBAR] = cbar
    c[C_DCL] = dcl
    c[C_FOURQ] = 1.0 if fourq else 0.0
    c[C_TCOG] = p[P_COGGING_TORQUE] if cog else 0.0
    c[C_NCOG] = p[P_COGGING_PERIODS]
    c[C_MROD] = mrod
    c[C_RROD] = mrod * lg / jm
    c[C_COMPLIANT] = 1.0 if compliant else 0.0
    c[C_GAP] = 0.5 * p[P_BACKLASH]
    c[C_KC] = ratio * ks
    c[C_CC] = ratio * cs
    c[C_KR] = ks * ratio / (ratio - 1.0)
    c[C_CR] = cs * ratio / (ratio - 1.0)
    c[C_INVM] = 1.0 / m if m > 0.0 else 0.0
    c[C_LOADM] = 1.0 if p[P_LOAD_AT] == 0.0 else 0.0
    c[C_LOADN] = 0.0 if p[P_LOAD_AT] == 0.0 else 1.0
    c[C_SMOOTH] = p[P_SW_SMOOTH]
    c[C_INVVR] = 1.0 / p[P_SMOOTH_VELOCITY]
    c[C_EPS] = p[P_SMOOTH_FORCE]
    c[C_SETVAL] = 1.0 if (fric or hyst or fourq) else 0.0
    c[C_VLIM] = p[P_DC_BUS] * DQ_VOLTAGE_LIMIT_FACTOR if p[P_SW_INVERTER_LIMIT] != 0.0 else -1.0
    c[C_L] = l_m


@njit(cache=True)
def prepare(p):
    """The derived constants of ``p`` (a new array), for :func:`step_prepared`: compute them
    once per run, after any perturbation of ``p``."""
    c = np.empty(N_DERIVED)
    prepare_into(p, c)
    return c


@njit(cache=True)
def _limit(v_d, v_q, radius):
    if radius < 0.0:  # the limit is switched off
        return v_d, v_q
    magnitude = math.sqrt(v_d * v_d + v_q * v_q)
    # a vector within 1e-12 of the circle passes as it is: a scaled vector can land one
    # rounding outside, and the limit must be idempotent
    if magnitude > radius * (1.0 + LIMIT_SLACK):
        scale = radius / magnitude
        return v_d * scale, v_q * scale
    return v_d, v_q


@njit(cache=True)
def inverter_limit(v_d, v_q, v_dc):
    """The voltage vector the inverter can apply: SVPWM in its linear range.

    The phase-voltage amplitude is at most ``v_dc / sqrt(3)``; in the power-invariant dq
    scaling of this project that is ``|(v_d, v_q)| <= v_dc / sqrt(2)``. A longer vector is
    scaled back along its own direction (one within 1e-12 relative of the circle passes
    unchanged, so that the limit is idempotent).
    """
    return _limit(v_d, v_q, v_dc * DQ_VOLTAGE_LIMIT_FACTOR)


@njit(cache=True, inline="always")
def _rhs_inline(x, mode, freeze, vd, vq, load, c, track):
    """Right-hand side on the 8 continuous states.

    ``freeze``: the shaft is stuck (theta_m, omega_m held). Otherwise ``mode`` (+1 / -1) is the
    sliding direction of the set-valued terms (Karnopp mode), ignored by the smooth variant.
    Returns ``(dx, powers, hold, band, f_nut, t_screw)``: ``hold`` and ``band`` only when
    frozen (the torque friction must supply to keep the shaft stuck, and the most it can).
    """
    beta, beta_dot, theta, omega, i_d, i_q, x_nut, v_nut = x
    lg = c[C_LG]
    la = c[C_LA]
    # PMSM in the dq frame (Eqs. 3-6, sign of Eq. 8 corrected): cross-coupling w_e L i and
    # back-EMF w_e Psi, power-invariant scaling
    w_e = c[C_NP] * omega
    did = (vd - c[C_R] * i_d + c[C_LX] * w_e * i_q) * c[C_INVL]
    diq = (vq - c[C_R] * i_q - c[C_LX] * w_e * i_d - c[C_PSIB] * w_e) * c[C_INVL]
    t_cog = 0.0
    if c[C_TCOG] != 0.0:
        t_cog = -c[C_TCOG] * sin_reduced(c[C_NCOG] * theta)   # inlined: no libm call
    # Eq. 7: C_em = n_p Psi i_q = k_t i_q; d at the motor as in Eq. 16
    t_drive = c[C_KT] * i_q + t_cog + c[C_LOADM] * load
    compliant = c[C_COMPLIANT] != 0.0
    f_con = 0.0
    p_damp = 0.0
    if compliant:
        # backlash: a dead zone of total width 2 gap between screw and nut, with a contact
        # spring-damper that can only push (never pull)
        d_con = lg * theta - x_nut
        dd_con = lg * omega - v_nut
        pen = 0.0
        if d_con > c[C_GAP]:
            pen = d_con - c[C_GAP]
            f_con = max(c[C_KC] * pen + c[C_CC] * dd_con, 0.0)
        elif d_con < -c[C_GAP]:
            pen = d_con + c[C_GAP]
            f_con = min(c[C_KC] * pen + c[C_CC] * dd_con, 0.0)
        d_rod = x_nut - la * beta
        dd_rod = v_nut - la * beta_dot
        f_e = c[C_KR] * d_rod + c[C_CR] * dd_rod
        if track:
            p_damp = c[C_CR] * dd_rod * dd_rod + (f_con - c[C_KC] * pen) * dd_con
    else:
        # Eqs. 9, 12, 13 with the compliance damping c_s
        d_s = lg * theta - la * beta
        dd_s = lg * omega - la * beta_dot
        f_e = c[C_KS] * d_s + c[C_CS] * dd_s
        if track:
            p_damp = c[C_CS] * dd_s * dd_s
    # Eq. 14 (alpha of Eq. 15 corrected), d about the gimbal when packed so
    dbeta_dot = (la * f_e - c[C_KE] * beta - c[C_BE] * beta_dot + c[C_LOADN] * load) * c[C_INVJG]

    hold = 0.0
    band = 0.0
    p_fric = 0.0
    p_hyst = 0.0
    p_trans = 0.0
    if freeze:
        f = f_con if compliant else f_e
        hold = t_drive - (lg + c[C_DCL]) * f
        band = c[C_TF0] + c[C_TS] + c[C_TH] + (c[C_CBAR] + c[C_MU]) * abs(f)
        t_screw = (lg + c[C_DCL]) * f
        dtheta = 0.0
        domega = 0.0
    elif c[C_SMOOTH] != 0.0:
        # regularised variant: sgn(omega) -> tanh(v / v_r), |F| -> sqrt(F^2 + eps^2)
        s = math.tanh(lg * omega * c[C_INVVR])
        t_str = 0.0
        if c[C_TS] != 0.0:
            v = lg * omega * c[C_INVVS]
            if v * v < STRIBECK_CUTOFF:
                t_str = c[C_TS] * exp_stribeck(-v * v)
        base = c[C_TF0] + t_str
        a0 = t_drive - s * (base + c[C_TH]) - c[C_BV] * omega
        s2 = s * s if c[C_FOURQ] != 0.0 else 1.0
        eps2 = c[C_EPS] * c[C_EPS]
        f = f_con if compliant else f_e
        if not compliant and c[C_RROD] != 0.0:
            # rod through the screw: F = F_e + m L_g omega_dot, solved by Newton
            for _ in range(4):
                u = f * s
                su = math.sqrt(u * u + eps2)
                sf = math.sqrt(f * f + eps2)
                jw = a0 - lg * f - s * c[C_CBAR] * su - c[C_DCL] * f * s2 - s * c[C_MU] * sf
                g = f - f_e - c[C_RROD] * jw
                dg = 1.0 + c[C_RROD] * (lg + s * s * c[C_CBAR] * u / su + c[C_DCL] * s2
                                         + s * c[C_MU] * f / sf)
                f -= g / dg
        u = f * s
        t_loss = s * c[C_CBAR] * math.sqrt(u * u + eps2) + c[C_DCL] * f * s2
        t_mu = s * c[C_MU] * math.sqrt(f * f + eps2)
        t_screw = lg * f + t_loss
        domega = (a0 - t_screw - t_mu) * c[C_INVJM]
        dtheta = omega
        if track:
            p_fric = (s * base + t_mu) * omega + c[C_BV] * omega * omega
            p_hyst = s * c[C_TH] * omega
            p_trans = t_loss * omega
    else:
        # sliding in direction d (Karnopp): Coulomb + Stribeck + viscous at the nut and the
        # motor bearing, load-dependent Coulomb, hysteresis, four-quadrant screw efficiency
        d = 1.0 if mode >= 0.0 else -1.0
        t_str = 0.0
        if c[C_TS] != 0.0:
            v = lg * max(d * omega, 0.0) * c[C_INVVS]
            if v * v < STRIBECK_CUTOFF:
                t_str = c[C_TS] * exp_stribeck(-v * v)
        base = c[C_TF0] + t_str
        a0 = t_drive - d * (base + c[C_TH]) - c[C_BV] * omega
        a1 = lg + c[C_DCL]
        b1 = d * (c[C_CBAR] + c[C_MU])
        if compliant:
            f = f_con
        else:
            # rigid nut: F = F_e + m L_g omega_dot with omega_dot depending on |F|; piecewise
            # linear and increasing in F, so the root's sign is that of its value at F = 0
            q = f_e + c[C_RROD] * a0
            sig = 1.0 if q >= 0.0 else -1.0
            f = q / (1.0 + c[C_RROD] * (a1 + b1 * sig))
        t_loss = d * c[C_CBAR] * abs(f) + c[C_DCL] * f
        t_screw = lg * f + t_loss
        domega = (a0 - t_screw - d * c[C_MU] * abs(f)) * c[C_INVJM]
        dtheta = omega
        if track:
            p_fric = d * (base + c[C_MU] * abs(f)) * omega + c[C_BV] * omega * omega
            p_hyst = d * c[C_TH] * omega
            p_trans = t_loss * omega
    if compliant:
        dx_nut = v_nut
        dv_nut = (f_con - f_e) * c[C_INVM]
    else:
        dx_nut = lg * dtheta
        dv_nut = lg * domega
    if track:
        p_el = vd * i_d + vq * i_q
        p_load = load * (c[C_LOADM] * omega + c[C_LOADN] * beta_dot)
        p_cu = c[C_R] * (i_d * i_d + i_q * i_q)
        p_gim = c[C_BE] * beta_dot * beta_dot
        p_noz = la * f_e * beta_dot
    else:
        p_el = p_load = p_cu = p_gim = p_noz = 0.0
    dx = (beta_dot, dbeta_dot, dtheta, domega, did, diq, dx_nut, dv_nut)
    pw = (p_el, p_load, p_cu, p_fric, p_hyst, p_trans, p_damp, p_gim, p_noz)
    f_out = f_con if compliant else (f_e if freeze else f)
    return dx, pw, hold, band, f_out, t_screw


@njit(cache=True)
def _rhs(x, mode, freeze, vd, vq, load, c, track):
    """:func:`_rhs_inline` as an ordinary call (for the callers off the hot path)."""
    return _rhs_inline(x, mode, freeze, vd, vq, load, c, track)


@njit(cache=True)
def _axpy(x, a, k):
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7])


@njit(cache=True)
def _combine8(x, h6, k1, k2, k3, k4):
    return (x[0] + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            x[1] + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            x[2] + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            x[3] + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
            x[4] + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
            x[5] + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
            x[6] + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
            x[7] + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]))


@njit(cache=True)
def _combine9(h6, q1, q2, q3, q4):
    return (h6 * (q1[0] + 2.0 * (q2[0] + q3[0]) + q4[0]),
            h6 * (q1[1] + 2.0 * (q2[1] + q3[1]) + q4[1]),
            h6 * (q1[2] + 2.0 * (q2[2] + q3[2]) + q4[2]),
            h6 * (q1[3] + 2.0 * (q2[3] + q3[3]) + q4[3]),
            h6 * (q1[4] + 2.0 * (q2[4] + q3[4]) + q4[4]),
            h6 * (q1[5] + 2.0 * (q2[5] + q3[5]) + q4[5]),
            h6 * (q1[6] + 2.0 * (q2[6] + q3[6]) + q4[6]),
            h6 * (q1[7] + 2.0 * (q2[7] + q3[7]) + q4[7]),
            h6 * (q1[8] + 2.0 * (q2[8] + q3[8]) + q4[8]))


@njit(cache=True)
def _add9(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5],
            a[6] + b[6], a[7] + b[7], a[8] + b[8])


@njit(cache=True)
def _zero9():
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True)
def _rk4(x, mode, freeze, vd, vq, load, c, h, track):
    """One classical RK4 step of size h from ``x``. Returns the new state, the energy of each
    flow over the step (RK4 quadrature of the stage powers) and the shaft speed of stages 2, 3
    and 4. The right-hand side is called, not inlined: four inlined copies made this (one
    compilation per combination of the literal flags) the costliest function to compile."""
    k1, q1, _, _, _, _ = _rhs(x, mode, freeze, vd, vq, load, c, track)
    y2 = _axpy(x, 0.5 * h, k1)
    k2, q2, _, _, _, _ = _rhs(y2, mode, freeze, vd, vq, load, c, track)
    y3 = _axpy(x, 0.5 * h, k2)
    k3, q3, _, _, _, _ = _rhs(y3, mode, freeze, vd, vq, load, c, track)
    y4 = _axpy(x, h, k3)
    k4, q4, _, _, _, _ = _rhs(y4, mode, freeze, vd, vq, load, c, track)
    h6 = h / 6.0
    xn = _combine8(x, h6, k1, k2, k3, k4)
    e = _combine9(h6, q1, q2, q3, q4) if track else _zero9()
    return xn, e, y2[3], y3[3], y4[3]


@njit(cache=True)
def _shaft_kinetic(x, c):
    ke = 0.5 * c[C_JM] * x[3] * x[3]
    if c[C_COMPLIANT] == 0.0:  # a rigid nut moves with the shaft
        ke += 0.5 * c[C_MROD] * x[7] * x[7]
    return ke


@njit(cache=True)
def _stop_shaft(x, c):
    """The shaft sticks: omega_m = 0 (and a rigid nut with it). Returns the new state and the
    kinetic energy taken (a friction loss)."""
    before = _shaft_kinetic(x, c)
    if c[C_COMPLIANT] == 0.0:
        xs = (x[0], x[1], x[2], 0.0, x[4], x[5], c[C_LG] * x[2], 0.0)
    else:
        xs = (x[0], x[1], x[2], 0.0, x[4], x[5], x[6], x[7])
    return xs, before - _shaft_kinetic(xs, c)


@njit(cache=True)
def _add_friction(e, value):
    return (e[0], e[1], e[2], e[3] + value, e[4], e[5], e[6], e[7], e[8])


@njit(cache=True)
def _stages_ok(d, w2, w3, w4):
    return d * w2 >= 0.0 and d * w3 >= 0.0 and d * w4 >= 0.0


@njit(cache=True)
def _stop_time(x, d, vd, vq, load, c, r, w_end, track):
    """The shaft slides in direction d from ``x`` and its speed reaches zero within ``r``
    (``d * w_end <= 0`` at the end of the step). Locate the stop by regula falsi (Illinois) on
    the RK4 solution over part of the step. Returns ``(tau, state, energies, found)``: the
    largest tried time with the speed still in direction d and no stage past zero."""
    w0 = d * x[3]
    lo, g_lo = 0.0, w0
    hi, g_hi = r, d * w_end
    x_lo = x
    e_lo = _zero9()
    found = False
    side = 0
    for _ in range(MAX_REFINE):
        tau = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        xt, et, a2, a3, a4 = _rk4(x, d, False, vd, vq, load, c, tau, track)
        g = d * xt[3]
        if g > 0.0:
            ok = _stages_ok(d, a2, a3, a4)
            if ok:
                lo, g_lo, x_lo, e_lo, found = tau, g, xt, et, True
            else:  # a stage past zero: this time is too long for a dissipative step
                hi, g_hi = tau, -g
            if side == 1:
                g_hi *= 0.5
            side = 1
            if ok and g <= EVENT_SPEED_TOL * w0:
                break
        else:
            hi, g_hi = tau, g
            if side == -1:
                g_lo *= 0.5
            side = -1
        if hi - lo <= EVENT_TIME_TOL * r:
            break
    return lo, x_lo, e_lo, found


@njit(cache=True)
def _breakaway_time(x, vd, vq, load, c, r, x_end, e_end, f_end, track):
    """The shaft is stuck at ``x`` and no longer at ``x_end`` (after r): locate the breakaway
    by regula falsi (Illinois) on ``|hold| - band`` along the stuck solution. Returns the
    first time found with the shaft breaking away, its state and energies."""
    _, _, hold, band, _, _ = _rhs(x, 0.0, True, vd, vq, load, c, False)
    lo, f_lo = 0.0, abs(hold) - band
    hi, f_hi, x_hi, e_hi = r, f_end, x_end, e_end
    side = 0
    for _ in range(MAX_REFINE):
        if hi - lo <= EVENT_TIME_TOL * r:
            break
        tau = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        xt, et, _, _, _ = _rk4(x, 0.0, True, vd, vq, load, c, tau, track)
        _, _, hold, band, _, _ = _rhs(xt, 0.0, True, vd, vq, load, c, False)
        f = abs(hold) - band
        if f > 0.0:
            hi, f_hi, x_hi, e_hi = tau, f, xt, et
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            lo, f_lo = tau, f
            if side == -1:
                f_hi *= 0.5
            side = -1
    return hi, x_hi, e_hi


@njit(cache=True)
def _substep(x, mode, vd, vq, load, c, h, track):
    """One step of size h: RK4, with the stick-slip events of the motor shaft (docs/plant.md,
    "Stick-slip at fixed step"). Returns the new state, the friction mode and the energies."""
    if c[C_SETVAL] == 0.0 or c[C_SMOOTH] != 0.0:
        # no set-valued term, or the regularised variant: a smooth ODE
        xn, e, _, _, _ = _rk4(x, 1.0, False, vd, vq, load, c, h, track)
        return xn, mode, e
    w = x[3]
    if w != 0.0:
        # sliding: the plain RK4 step in the direction of motion, kept when no stage and not
        # the end crosses zero (the common case; _events redoes nothing of it otherwise)
        d = 1.0 if w > 0.0 else -1.0
        xn, e, w2, w3, w4 = _rk4(x, d, False, vd, vq, load, c, h, track)
        if _stages_ok(d, w2, w3, w4) and d * xn[3] > 0.0:
            return xn, d, _add9(_zero9(), e)
        return _events(x, vd, vq, load, c, h, track, True, xn, e, w2, w3, w4)
    return _events(x, vd, vq, load, c, h, track, False, x, _zero9(), 0.0, 0.0, 0.0)


@njit(cache=True)
def _events(x, vd, vq, load, c, h, track, tried, xn0, e0, w20, w30, w40):
    """The stick-slip events of one step of size h (set-valued friction). ``tried``: the
    shaft slides at ``x`` and the plain RK4 step in its direction, ``(xn0, e0, w20, w30,
    w40)``, was computed and crossed zero somewhere (:func:`_substep`)."""
    e_acc = _zero9()
    r = h
    for it in range(MAX_EVENTS):
        w = x[3]
        from_rest = w == 0.0
        if from_rest:
            _, _, hold, band, _, _ = _rhs(x, 0.0, True, vd, vq, load, c, False)
            if abs(hold) <= band:  # static friction holds the shaft: stuck
                xn, e, _, _, _ = _rk4(x, 0.0, True, vd, vq, load, c, r, track)
                _, _, hold, band, _, _ = _rhs(xn, 0.0, True, vd, vq, load, c, False)
                if abs(hold) <= band:
                    return xn, 0.0, _add9(e_acc, e)
                # it breaks away inside the step: stuck until then, sliding after
                tau, x, e = _breakaway_time(x, vd, vq, load, c, r, xn, e, abs(hold) - band,
                                            track)
                e_acc = _add9(e_acc, e)
                r -= tau
                if r <= 0.0:
                    return x, 0.0, e_acc
                continue
            d = 1.0 if hold > 0.0 else -1.0  # breakaway in the direction of the excess
        else:
            d = 1.0 if w > 0.0 else -1.0
        if it == 0 and tried:
            xn, e, w2, w3, w4 = xn0, e0, w20, w30, w40
        else:
            xn, e, w2, w3, w4 = _rk4(x, d, False, vd, vq, load, c, r, track)
        if _stages_ok(d, w2, w3, w4) and d * xn[3] > 0.0:
            return xn, d, _add9(e_acc, e)
        if from_rest:
            break  # the breakaway does not hold over the step: the rest of it stuck
        found = False
        if d * xn[3] <= 0.0:  # the shaft stops within the step: locate the stop
            tau, xt, et, found = _stop_time(x, d, vd, vq, load, c, r, xn[3], track)
        if not found:
            # a stage dipped past zero (or the stop could not be bracketed): the first sample
            # past zero, interpolated, then shortened until no stage has crossed
            w0 = d * w
            if d * w2 < 0.0:
                t_b, w_b = 0.5 * r, d * w2
            elif d * w3 < 0.0:
                t_b, w_b = 0.5 * r, d * w3
            elif d * w4 < 0.0:
                t_b, w_b = r, d * w4
            else:
                t_b, w_b = r, d * xn[3]
            tau = t_b * w0 / (w0 - w_b)
            for _ in range(MAX_HALVINGS):
                xt, et, a2, a3, a4 = _rk4(x, d, False, vd, vq, load, c, tau, track)
                if _stages_ok(d, a2, a3, a4) and d * xt[3] >= 0.0:
                    found = True
                    break
                tau *= 0.5
        if found:
            x = xt
            e_acc = _add9(e_acc, et)
            r -= tau
        # the shaft stops; friction takes the kinetic energy that is left
        x, ke = _stop_shaft(x, c)
        e_acc = _add_friction(e_acc, ke)
        if r <= 0.0:
            return x, 0.0, e_acc
    # the rest of the step with the shaft stuck
    x, ke = _stop_shaft(x, c)
    e_acc = _add_friction(e_acc, ke)
    xn, e, _, _, _ = _rk4(x, 0.0, True, vd, vq, load, c, r, track)
    return xn, 0.0, _add9(e_acc, e)


@njit(cache=True)
def _advance(x, v_d, v_q, load, c, h, n_sub, e, track):
    vd, vq = _limit(v_d, v_q, c[C_VLIM])
    xs = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7])
    mode = x[SLIP]
    acc = _zero9()
    for _ in range(n_sub):
        xs, mode, de = _substep(xs, mode, vd, vq, load, c, h, track)
        if track:
            acc = _add9(acc, de)
    for i in range(8):
        x[i] = xs[i]
    x[SLIP] = mode
    if track:
        for i in range(9):
            e[i] += acc[i]


@njit(cache=True)
def step(x, v_d, v_q, load, p, h, n_sub):
    """Advance ``x`` in place by ``n_sub`` RK4 steps of size ``h`` (``n_sub * h`` in all), the
    voltages (after :func:`inverter_limit` when that switch is on) and the load held.

    It derives the constants of ``p`` on every call (about 0.1 us); a loop over many ticks
    with the same ``p`` should call :func:`prepare` once and :func:`step_prepared`.
    """
    _advance(x, v_d, v_q, load, prepare(p), h, n_sub, x, False)


@njit(cache=True)
def step_prepared(x, v_d, v_q, load, c, h, n_sub):
    """:func:`step` with the constants ``c = prepare(p)`` computed beforehand."""
    _advance(x, v_d, v_q, load, c, h, n_sub, x, False)


# columns of the scratch W of step_batch_vector (one row per run): the limited voltages, the
# sliding direction and the path the step takes (vector stages, or the scalar step)
BW_VD, BW_VQ, BW_D, BW_PATH = 0, 1, 2, 3
#: width of the scratch of :func:`step_batch_vector` (one row per run)
BATCH_WORK = 4
PATH_SCALAR, PATH_VECTOR = 0.0, 3.0


@njit(cache=True, inline="always")
def _row8(a, b, o):
    return (a[b, o], a[b, o + 1], a[b, o + 2], a[b, o + 3], a[b, o + 4], a[b, o + 5],
            a[b, o + 6], a[b, o + 7])


@njit(cache=True, inline="always")
def _put8(a, b, o, v):
    for i in range(8):
        a[b, o + i] = v[i]


@njit(cache=True, inline="always")  # in the batch loop's hot path
def _substep_row(X, b, W, LOAD, C, h):
    """Run ``b`` of a batched step by the scalar :func:`_substep` (stuck, events, smooth
    friction, backlash, a cogging argument beyond the vector sine)."""
    xn, mode, _ = _substep(_row8(X, b, 0), X[b, SLIP], W[b, BW_VD], W[b, BW_VQ], LOAD[b], C[b],
                           h, False)
    _put8(X, b, 0, xn)
    X[b, SLIP] = mode


@njit(cache=True, inline="always")  # in the batch loop's hot path
def _end_slide_row(X, b, W, LOAD, C, h, d, xs, xn, w2, w3, w4):
    """Run ``b`` of a batched step after its sliding RK4 step ``xs -> xn`` (stage speeds
    ``w2..w4``): kept when no stage and not the end crosses zero, else the events from ``xs``
    (as :func:`_substep` decides for one run)."""
    if _stages_ok(d, w2, w3, w4) and d * xn[3] > 0.0:
        _put8(X, b, 0, xn)
        X[b, SLIP] = d
    else:
        xe, mode, _ = _events(xs, W[b, BW_VD], W[b, BW_VQ], LOAD[b], C[b], h, False, True, xn,
                              _zero9(), w2, w3, w4)
        _put8(X, b, 0, xe)
        X[b, SLIP] = mode


# --- the vectorised batch step ----------------------------------------------------------------
# step_batch_vector keeps the runs in tiles of LANES: a flat scratch VF whose entry (tile t, row
# r, lane l) is VF[(t VROWS + r) LANES + l], and the constants CTF likewise (N_DERIVED rows).
# The rows of a tile lie a constant distance apart, so LLVM proves the stage loops' reads and
# writes independent and vectorises them over the lanes (with the runs' rows a run-time
# distance apart it needs more overlap checks at run time than it allows, and gives up).
# Rows: the state at the step's start, each stage's slopes and the next stage's state, the
# fourth slopes, the end state, then the direction, the limited voltages, the load, and the
# verdict on the step (R_OK: 2 kept, 1 a stick-slip event, 0 a cogging argument out of range).
LANES = 16
R_X0, R_S1, R_S2, R_S3, R_S4, R_XN, R_U, R_OK = 0, 8, 24, 40, 56, 64, 72, 76
VU_D, VU_VD, VU_VQ, VU_LOAD = range(4)
VROWS = 77


def vector_tiles(n):
    """The number of tiles of ``n`` runs (sizes: ``VF`` has ``tiles * VROWS * LANES`` entries,
    ``CTF`` ``tiles * N_DERIVED * LANES``)."""
    return -(-n // LANES)


@njit(cache=True, inline="always")
def _stage_rigid(VF, CTF, n_tiles, yrow, orow, a):
    """One RK4 stage of every run on the rigid-nut sliding path (Karnopp sliding in the
    direction of row ``R_U + VU_D``, no backlash, set-valued friction): the slopes at the state
    in rows ``yrow .. yrow + 7`` into rows ``orow .. orow + 7``, and ``x0 + a k`` into the 8
    rows after them. The arithmetic of :func:`_rhs_inline` on that path, operation for
    operation (the same bits), without branches (both sides computed, one selected; the
    cogging sine and the Stribeck exponential the inlined polynomials above), so that the loop
    over the lanes vectorises. A cogging argument beyond ``SIN_REDUCTION_LIMIT`` gives a wrong
    sine here: the caller redoes such a run with the scalar code (the verdict ``R_OK``).
    Inlined with constant rows (that is what lets LLVM see the rows' distances)."""
    for t in range(n_tiles):
        for lane in range(LANES):
            v0 = t * (VROWS * LANES) + lane
            c0 = t * (N_DERIVED * LANES) + lane
            beta = VF[v0 + (yrow + 0) * LANES]
            beta_dot = VF[v0 + (yrow + 1) * LANES]
            theta = VF[v0 + (yrow + 2) * LANES]
            omega = VF[v0 + (yrow + 3) * LANES]
            i_d = VF[v0 + (yrow + 4) * LANES]
            i_q = VF[v0 + (yrow + 5) * LANES]
            vd = VF[v0 + (R_U + VU_VD) * LANES]
            vq = VF[v0 + (R_U + VU_VQ) * LANES]
            load = VF[v0 + (R_U + VU_LOAD) * LANES]
            mode = VF[v0 + (R_U + VU_D) * LANES]
            lg = CTF[c0 + C_LG * LANES]
            la = CTF[c0 + C_LA * LANES]
            w_e = CTF[c0 + C_NP * LANES] * omega
            r_m = CTF[c0 + C_R * LANES]
            l_x = CTF[c0 + C_LX * LANES]
            inv_l = CTF[c0 + C_INVL * LANES]
            did = (vd - r_m * i_d + l_x * w_e * i_q) * inv_l
            diq = (vq - r_m * i_q - l_x * w_e * i_d - CTF[c0 + C_PSIB * LANES] * w_e) * inv_l
            tcog = CTF[c0 + C_TCOG * LANES]
            sine, _ = _sin_cos_in_range(CTF[c0 + C_NCOG * LANES] * theta)
            t_cog = -tcog * sine if tcog != 0.0 else 0.0
            t_drive = CTF[c0 + C_KT * LANES] * i_q + t_cog + CTF[c0 + C_LOADM * LANES] * load
            d_s = lg * theta - la * beta
            dd_s = lg * omega - la * beta_dot
            f_e = CTF[c0 + C_KS * LANES] * d_s + CTF[c0 + C_CS * LANES] * dd_s
            k_e = CTF[c0 + C_KE * LANES]
            b_e = CTF[c0 + C_BE * LANES]
            dbeta_dot = (la * f_e - k_e * beta - b_e * beta_dot
                         + CTF[c0 + C_LOADN * LANES] * load) * CTF[c0 + C_INVJG * LANES]
            d = 1.0 if mode >= 0.0 else -1.0
            ts = CTF[c0 + C_TS * LANES]
            sv = lg * max(d * omega, 0.0) * CTF[c0 + C_INVVS * LANES]
            vv = sv * sv
            e = exp_stribeck(max(-sv * sv, -STRIBECK_CUTOFF))
            t_str = ts * e if (ts != 0.0 and vv < STRIBECK_CUTOFF) else 0.0
            base = CTF[c0 + C_TF0 * LANES] + t_str
            a0 = t_drive - d * (base + CTF[c0 + C_TH * LANES]) - CTF[c0 + C_BV * LANES] * omega
            a1 = lg + CTF[c0 + C_DCL * LANES]
            b1 = d * (CTF[c0 + C_CBAR * LANES] + CTF[c0 + C_MU * LANES])
            rrod = CTF[c0 + C_RROD * LANES]
            q = f_e + rrod * a0
            sig = 1.0 if q >= 0.0 else -1.0
            f = q / (1.0 + rrod * (a1 + b1 * sig))
            t_loss = d * CTF[c0 + C_CBAR * LANES] * abs(f) + CTF[c0 + C_DCL * LANES] * f
            t_screw = lg * f + t_loss
            mu = CTF[c0 + C_MU * LANES]
            domega = (a0 - t_screw - d * mu * abs(f)) * CTF[c0 + C_INVJM * LANES]
            VF[v0 + (orow + 0) * LANES] = beta_dot
            VF[v0 + (orow + 1) * LANES] = dbeta_dot
            VF[v0 + (orow + 2) * LANES] = omega
            VF[v0 + (orow + 3) * LANES] = domega
            VF[v0 + (orow + 4) * LANES] = did
            VF[v0 + (orow + 5) * LANES] = diq
            VF[v0 + (orow + 6) * LANES] = lg * omega
            VF[v0 + (orow + 7) * LANES] = lg * domega
            VF[v0 + (orow + 8) * LANES] = VF[v0 + (R_X0 + 0) * LANES] + a * beta_dot
            VF[v0 + (orow + 9) * LANES] = VF[v0 + (R_X0 + 1) * LANES] + a * dbeta_dot
            VF[v0 + (orow + 10) * LANES] = VF[v0 + (R_X0 + 2) * LANES] + a * omega
            VF[v0 + (orow + 11) * LANES] = VF[v0 + (R_X0 + 3) * LANES] + a * domega
            VF[v0 + (orow + 12) * LANES] = VF[v0 + (R_X0 + 4) * LANES] + a * did
            VF[v0 + (orow + 13) * LANES] = VF[v0 + (R_X0 + 5) * LANES] + a * diq
            VF[v0 + (orow + 14) * LANES] = VF[v0 + (R_X0 + 6) * LANES] + a * (lg * omega)
            VF[v0 + (orow + 15) * LANES] = VF[v0 + (R_X0 + 7) * LANES] + a * (lg * domega)


@njit(cache=True, inline="always")
def _tile_col8(VF, b, row):
    v0 = (b // LANES) * (VROWS * LANES) + b % LANES + row * LANES
    return (VF[v0], VF[v0 + LANES], VF[v0 + 2 * LANES], VF[v0 + 3 * LANES],
            VF[v0 + 4 * LANES], VF[v0 + 5 * LANES], VF[v0 + 6 * LANES], VF[v0 + 7 * LANES])


@njit(cache=True)
def transpose_constants(C, CTF):
    """``CTF``: the constants ``C (n, N_DERIVED)`` in tiles of LANES runs (for
    :func:`step_batch_vector`; the lanes past the last run zero)."""
    CTF[:] = 0.0
    for b in range(C.shape[0]):
        c0 = (b // LANES) * (N_DERIVED * LANES) + b % LANES
        for j in range(N_DERIVED):
            CTF[c0 + j * LANES] = C[b, j]


@njit(cache=True, error_model="numpy")
def step_batch_vector(X, V_D, V_Q, LOAD, C, CTF, h, n_sub, W, VF):
    """:func:`step_prepared` for every run of a batch, the same bits run by run.

    ``X (n, N_STATES)`` in place, the voltages ``V_D``, ``V_Q`` and ``LOAD`` ``(n,)``, the
    constants ``C (n, N_DERIVED)`` and their tiles ``CTF`` (:func:`transpose_constants`), the
    scratch ``W (n, BATCH_WORK)`` and ``VF`` (``vector_tiles(n) * VROWS * LANES``).

    The runs sliding with a rigid nut and set-valued friction (the default plant, nearly every
    tick) are integrated by vectorised RK4 stages over the tiles (:func:`_stage_rigid`); a run
    whose step then has a stick-slip event is finished by the scalar event code from the
    stages already computed, and every other run (stuck, smooth friction, backlash, a cogging
    argument beyond the vector sine) takes the scalar step :func:`_substep` itself. The same
    bits as :func:`step_prepared` wherever that raises no ZeroDivisionError: this is compiled
    with numpy's error model, which the vectorised division needs.
    """
    n = X.shape[0]
    n_tiles = -(-n // LANES)
    h2 = 0.5 * h
    h6 = h / 6.0
    for b in range(n):
        vd, vq = _limit(V_D[b], V_Q[b], C[b, C_VLIM])
        W[b, BW_VD] = vd
        W[b, BW_VQ] = vq
        v0 = (b // LANES) * (VROWS * LANES) + b % LANES
        VF[v0 + (R_U + VU_VD) * LANES] = vd
        VF[v0 + (R_U + VU_VQ) * LANES] = vq
        VF[v0 + (R_U + VU_LOAD) * LANES] = LOAD[b]
    for _ in range(n_sub):
        any_vector = False
        for b in range(n):
            # rigid nut, set-valued friction, sliding: the vector stages; else the scalar step
            vector = (C[b, C_SETVAL] != 0.0 and C[b, C_SMOOTH] == 0.0
                      and C[b, C_COMPLIANT] == 0.0 and X[b, 3] != 0.0)
            W[b, BW_PATH] = PATH_VECTOR if vector else PATH_SCALAR
            W[b, BW_D] = 1.0 if X[b, 3] >= 0.0 else -1.0
            any_vector = any_vector or vector
            v0 = (b // LANES) * (VROWS * LANES) + b % LANES
            VF[v0 + (R_U + VU_D) * LANES] = W[b, BW_D]
            for i in range(8):
                VF[v0 + (R_X0 + i) * LANES] = X[b, i]
        if any_vector:
            _stage_rigid(VF, CTF, n_tiles, R_X0, R_S1, h2)
            _stage_rigid(VF, CTF, n_tiles, R_S1 + 8, R_S2, h2)
            _stage_rigid(VF, CTF, n_tiles, R_S2 + 8, R_S3, h)
            _stage_rigid(VF, CTF, n_tiles, R_S3 + 8, R_S4, 0.0)   # rows R_S4 + 8..: R_XN
            for t in range(n_tiles):
                for i in range(8):
                    for lane in range(LANES):
                        v0 = t * (VROWS * LANES) + lane
                        VF[v0 + (R_XN + i) * LANES] = VF[v0 + (R_X0 + i) * LANES] + h6 * (
                            VF[v0 + (R_S1 + i) * LANES] + 2.0 * (
                                VF[v0 + (R_S2 + i) * LANES] + VF[v0 + (R_S3 + i) * LANES])
                            + VF[v0 + (R_S4 + i) * LANES])
            # the verdict, without branches: kept (no stage and not the end past zero speed),
            # a stick-slip event, or a cogging argument beyond the sine's reduction
            for t in range(n_tiles):
                for lane in range(LANES):
                    v0 = t * (VROWS * LANES) + lane
                    c0 = t * (N_DERIVED * LANES) + lane
                    d = VF[v0 + (R_U + VU_D) * LANES]
                    nc = CTF[c0 + C_NCOG * LANES]
                    in_range = ((CTF[c0 + C_TCOG * LANES] == 0.0)
                                | ((abs(nc * VF[v0 + (R_X0 + 2) * LANES]) <= SIN_REDUCTION_LIMIT)
                                   & (abs(nc * VF[v0 + (R_S1 + 10) * LANES])
                                      <= SIN_REDUCTION_LIMIT)
                                   & (abs(nc * VF[v0 + (R_S2 + 10) * LANES])
                                      <= SIN_REDUCTION_LIMIT)
                                   & (abs(nc * VF[v0 + (R_S3 + 10) * LANES])
                                      <= SIN_REDUCTION_LIMIT)))
                    kept = ((d * VF[v0 + (R_S1 + 11) * LANES] >= 0.0)
                            & (d * VF[v0 + (R_S2 + 11) * LANES] >= 0.0)
                            & (d * VF[v0 + (R_S3 + 11) * LANES] >= 0.0)
                            & (d * VF[v0 + (R_XN + 3) * LANES] > 0.0))
                    VF[v0 + R_OK * LANES] = (2.0 if kept else 1.0) if in_range else 0.0
        for b in range(n):  # the step's end: kept, the events, or the scalar step
            v0 = (b // LANES) * (VROWS * LANES) + b % LANES
            verdict = VF[v0 + R_OK * LANES] if W[b, BW_PATH] == PATH_VECTOR else 0.0
            if verdict == 2.0:
                for i in range(8):
                    X[b, i] = VF[v0 + (R_XN + i) * LANES]
                X[b, SLIP] = W[b, BW_D]
            elif verdict == 1.0:
                _end_slide_row(X, b, W, LOAD, C, h, W[b, BW_D], _tile_col8(VF, b, R_X0),
                               _tile_col8(VF, b, R_XN), VF[v0 + (R_S1 + 11) * LANES],
                               VF[v0 + (R_S2 + 11) * LANES], VF[v0 + (R_S3 + 11) * LANES])
            else:
                _substep_row(X, b, W, LOAD, C, h)


@njit(cache=True)
def step_tracked(x, v_d, v_q, load, p, h, n_sub, e):
    """:func:`step`, adding the energy of each flow over the interval to ``e`` [J]."""
    _advance(x, v_d, v_q, load, prepare(p), h, n_sub, e, True)


@njit(cache=True)
def step_tracked_prepared(x, v_d, v_q, load, c, h, n_sub, e):
    """:func:`step_tracked` with the constants ``c = prepare(p)`` computed beforehand."""
    _advance(x, v_d, v_q, load, c, h, n_sub, e, True)


@njit(cache=True)
def _frozen(x, c):
    return x[SLIP] == 0.0 and c[C_SETVAL] != 0.0 and c[C_SMOOTH] == 0.0


@njit(cache=True)
def _evaluate(x, v_d, v_q, load, p):
    c = prepare(p)
    vd, vq = _limit(v_d, v_q, c[C_VLIM])
    xs = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7])
    return _rhs(xs, x[SLIP], _frozen(x, c), vd, vq, load, c, True)


@njit(cache=True)
def derivatives(x, v_d, v_q, load, p, dx):
    """The right-hand side at ``x`` into ``dx`` (``N_STATES``; ``dx[SLIP] = 0``).

    The sliding direction of the set-valued friction terms is ``x[SLIP]``; with
    ``x[SLIP] == 0`` the shaft is frozen (if any set-valued term is on). The smooth variant
    ignores ``x[SLIP]``.
    """
    d, _, _, _, _, _ = _evaluate(x, v_d, v_q, load, p)
    for i in range(8):
        dx[i] = d[i]
    dx[SLIP] = 0.0


@njit(cache=True)
def power_terms(x, v_d, v_q, load, p, out):
    """Every energy flow's power at ``x`` [W] into ``out`` (order of ``ENERGY_NAMES``)."""
    _, pw, _, _, _, _ = _evaluate(x, v_d, v_q, load, p)
    for i in range(9):
        out[i] = pw[i]


@njit(cache=True)
def electrical_power(x, v_d, v_q, p):
    """Electrical input v_d i_d + v_q i_q [W] (power-invariant dq), applied voltages."""
    c = prepare(p)
    vd, vq = _limit(v_d, v_q, c[C_VLIM])
    return vd * x[4] + vq * x[5]


@njit(cache=True)
def load_power(x, load, p):
    """Power of the vehicle-induced load into the system [W]."""
    if p[P_LOAD_AT] == 0.0:
        return load * x[3]
    return load * x[1]


@njit(cache=True)
def copper_loss_power(x, p):
    """R_m (i_d^2 + i_q^2) [W]."""
    return p[P_R_M] * (x[4] * x[4] + x[5] * x[5])


@njit(cache=True)
def friction_loss_power(x, v_d, v_q, load, p):
    """Friction loss [W]: viscous, Coulomb, Stribeck, load-dependent, motor bearing."""
    _, pw, _, _, _, _ = _evaluate(x, v_d, v_q, load, p)
    return pw[3]


@njit(cache=True)
def hysteresis_loss_power(x, v_d, v_q, load, p):
    """Magnetic hysteresis loss [W]."""
    _, pw, _, _, _, _ = _evaluate(x, v_d, v_q, load, p)
    return pw[4]


@njit(cache=True)
def transmission_loss_power(x, v_d, v_q, load, p):
    """Screw-nut efficiency loss [W] (negative only with Eq. 2's constant efficiency when
    back-driven)."""
    _, pw, _, _, _, _ = _evaluate(x, v_d, v_q, load, p)
    return pw[5]


@njit(cache=True)
def damping_loss_power(x, p):
    """Structural damping loss [W]: compliance c_s, or rod compliance and backlash contact."""
    _, pw, _, _, _, _ = _evaluate(x, 0.0, 0.0, 0.0, p)
    return pw[6]


@njit(cache=True)
def gimbal_damping_power(x, p):
    """Gimbal damping loss b_e beta_dot^2 [W]."""
    return p[P_B_E] * x[1] * x[1]


@njit(cache=True)
def nozzle_power(x, p):
    """Mechanical power delivered to the nozzle, L_a F_e beta_dot [W]."""
    return p[P_L_A] * compliance_force(x, p) * x[1]


@njit(cache=True)
def compliance_force(x, p):
    """F_e [N]: the force between the actuator and the nozzle (Eq. 12; what a load cell
    measures, Eq. 29)."""
    return compliance_force_prepared(x, prepare(p))


@njit(cache=True)
def compliance_force_prepared(x, c):
    """:func:`compliance_force` with ``c = prepare(p)`` (no allocation: the runner's loop)."""
    if c[C_COMPLIANT] != 0.0:
        return c[C_KR] * (x[6] - c[C_LA] * x[0]) + c[C_CR] * (x[7] - c[C_LA] * x[1])
    return (c[C_KS] * (c[C_LG] * x[2] - c[C_LA] * x[0])
            + c[C_CS] * (c[C_LG] * x[3] - c[C_LA] * x[1]))


@njit(cache=True, inline="always")
def compliance_force_row(X, C, b):
    """:func:`compliance_force_prepared` of run ``b``: ``X (n, N_STATES)``, ``C (n,
    N_DERIVED)`` (no view: the batched loop)."""
    # both forces computed and one selected: no branch, so the caller's loop over the runs
    # vectorises (and numba releases the arrays once, not on two paths)
    f_rod = (C[b, C_KR] * (X[b, 6] - C[b, C_LA] * X[b, 0])
             + C[b, C_CR] * (X[b, 7] - C[b, C_LA] * X[b, 1]))
    f_screw = (C[b, C_KS] * (C[b, C_LG] * X[b, 2] - C[b, C_LA] * X[b, 0])
               + C[b, C_CS] * (C[b, C_LG] * X[b, 3] - C[b, C_LA] * X[b, 1]))
    return f_rod if C[b, C_COMPLIANT] != 0.0 else f_screw


@njit(cache=True)
def stroke(x, p):
    """The stroke the LVDT measures [m]: the nut and rod position (L_g theta_m without
    backlash)."""
    return x[6]


@njit(cache=True)
def motor_torque(x, p):
    """Electromagnetic torque [N m]: 1.5 n_p psi_a i_q,a = n_p Psi i_q = k_t i_q (Eq. 7)."""
    return p[P_K_T] * x[5]


@njit(cache=True)
def transmission(x, v_d, v_q, load, p):
    """``(t_screw, f_nut)``: the torque the screw takes from the motor shaft [N m] and the
    force the screw exerts on the nut [N] (for a stuck shaft, the centre of the friction band).
    """
    _, _, _, _, f, t = _evaluate(x, v_d, v_q, load, p)
    return t, f


@njit(cache=True)
def holding_torque(x, v_d, v_q, load, p):
    """``(hold, band)`` with the shaft at rest: the torque friction must supply to keep it
    stuck, and the most static friction and the screw's efficiency loss can supply. The shaft
    stays stuck while ``|hold| <= band``."""
    c = prepare(p)
    vd, vq = _limit(v_d, v_q, c[C_VLIM])
    xs = (x[0], x[1], x[2], 0.0, x[4], x[5], x[6], x[7])
    _, _, hold, band, _, _ = _rhs(xs, 0.0, True, vd, vq, load, c, False)
    return hold, band


@njit(cache=True)
def stored_energy(x, p):
    """Energy stored in the whole plant [J]: magnetic, kinetic (shaft, rod, nozzle), elastic
    (compliance or rod spring and backlash contact, gimbal) and the cogging potential."""
    c = prepare(p)
    e = 0.5 * c[C_L] * (x[4] * x[4] + x[5] * x[5])
    e += 0.5 * c[C_JM] * x[3] * x[3] + 0.5 * c[C_MROD] * x[7] * x[7]
    e += 0.5 * c[C_JG] * x[1] * x[1] + 0.5 * c[C_KE] * x[0] * x[0]
    if c[C_COMPLIANT] != 0.0:
        d_con = c[C_LG] * x[2] - x[6]
        pen = 0.0
        if d_con > c[C_GAP]:
            pen = d_con - c[C_GAP]
        elif d_con < -c[C_GAP]:
            pen = d_con + c[C_GAP]
        d_rod = x[6] - c[C_LA] * x[0]
        e += 0.5 * c[C_KC] * pen * pen + 0.5 * c[C_KR] * d_rod * d_rod
    else:
        d_s = c[C_LG] * x[2] - c[C_LA] * x[0]
        e += 0.5 * c[C_KS] * d_s * d_s
    if c[C_TCOG] != 0.0:
        e += c[C_TCOG] / c[C_NCOG] * (1.0 - math.cos(c[C_NCOG] * x[2]))
    return e


@njit(cache=True)
def nozzle_energy(x, p):
    """Energy of the nozzle [J]: kinetic about the gimbal and the gimbal spring."""
    jg = p[P_J_E] + p[P_M_E] * p[P_L_E] ** 2
    return 0.5 * jg * x[1] * x[1] + 0.5 * p[P_K_E] * x[0] * x[0]


@njit(cache=True)
def vehicle_load(beta, a_x, a_z, pitch_accel, offset_torque, p):
    """Vehicle-induced torque about the gimbal [N m] (docs/plant.md, "Vehicle-induced load"):
    ``-J_G theta_ddot - M_e L_e (a_z cos beta + a_x sin beta) + offset_torque``.

    ``a_x``, ``a_z``: specific force at the gimbal in body axes [m/s^2] (a_x about T/m);
    ``pitch_accel``: the vehicle's angular acceleration [rad/s^2]; ``offset_torque``: thrust
    offset and other torques (T e + M_other). Pass it with ``load_at="nozzle"``.
    """
    return _vehicle_load(beta, a_x, a_z, pitch_accel, offset_torque, p[P_J_E], p[P_M_E],
                         p[P_L_E])


@njit(cache=True, inline="always")
def _vehicle_load_sc(sin_beta, cos_beta, a_x, a_z, pitch_accel, offset_torque, j_e, m_e, l_e):
    """The nozzle equation's load from the deflection's sine and cosine (one formula for
    :func:`vehicle_load` and :func:`vehicle_load_rows`)."""
    jg = j_e + m_e * l_e ** 2
    return -jg * pitch_accel - m_e * l_e * (a_z * cos_beta + a_x * sin_beta) + offset_torque


@njit(cache=True, inline="always")
def _vehicle_load(beta, a_x, a_z, pitch_accel, offset_torque, j_e, m_e, l_e):
    return _vehicle_load_sc(sin_reduced(beta), cos_reduced(beta), a_x, a_z, pitch_accel,
                            offset_torque, j_e, m_e, l_e)


@njit(cache=True)
def vehicle_load_rows(X, a_x, a_z, pitch_accel, offset_torque, P, out):
    """:func:`vehicle_load` of every run of a batch at its deflection ``X[b, BETA]`` (``X (n,
    N_STATES)``, ``P (n, N_PLANT_PARAMS)``) into ``out (n,)``, the same bits: one vectorised
    loop, then libm's sine and cosine for any deflection beyond ``SIN_REDUCTION_LIMIT``
    (none that is physical)."""
    n = X.shape[0]
    for b in range(n):
        s, c = _sin_cos_in_range(X[b, layout.BETA])
        out[b] = _vehicle_load_sc(s, c, a_x, a_z, pitch_accel, offset_torque, P[b, P_J_E],
                                  P[b, P_M_E], P[b, P_L_E])
    for b in range(n):
        if not abs(X[b, layout.BETA]) <= SIN_REDUCTION_LIMIT:
            out[b] = _vehicle_load(X[b, layout.BETA], a_x, a_z, pitch_accel, offset_torque,
                                   P[b, P_J_E], P[b, P_M_E], P[b, P_L_E])

