"""Plausibility and conditioning of a parameter set: the rules every loaded set must pass.

The field rules of :mod:`tvcfdi.tvc.params` accept any positive number, and the budgets of
:mod:`tvcfdi.tvc.consistency` are only reported. Neither stopped a set whose numbers are
physically absurd or so ill-conditioned that the analysis gives a wrong answer without noticing:
with ``L_m = 1e-15`` H Table 1 came out with every case "strong" and every least order 0, and
``k_s = 1e30`` N/m gave a wrong table too. :func:`plausibility_problems` checks the set as a
whole. :func:`tvcfdi.tvc.params.parse_params` (and so :func:`~tvcfdi.tvc.params.load_params` and
every command) refuses a set that breaks a rule. Each broken rule gives one
:class:`~tvcfdi.errors.Problem` that names the field, its value, the bounded quantity, the bound
and the reason.

* **Sample-rate hierarchy**: ``current_rate >= speed_rate >= position_rate``, each a whole
  multiple of the next (:func:`rate_problems`; issue 7, "a sample-rate hierarchy that is not an
  integer multiple"). The ACC's multi-rate scheduler runs the speed loop every n-th current-loop
  tick and the position loop every m-th speed-loop tick; a position loop faster than the speed
  loop, or 1.33 speed samples per position sample, has no such schedule.
* **Current-loop stability**: the phase margin of the current loop as tuned
  (:func:`current_loop_phase_margin`: ``w_c / s`` behind 1.5 samples of dead time and the
  current sensor's lag) must be positive, which needs ``current_rate`` above about 6 times
  ``current_bandwidth``. Below it the ACC oscillates (a set with a 2 kHz current loop of 1 kHz
  bandwidth ran at +-120 A against its 15 A limit, and the command went unfollowed).

The rules, in the order they are checked. docs/parameters.md §14 gives the measurements behind
them.

* **Nozzle inertia**: ``J_G = J_e + M_e L_e^2 > 0``. A nozzle with no inertia about its gimbal
  has no equation of motion (Eq. 14 divides by it).
* **Electrical time constant, lower bound**: ``tau_e = L_m / R_m >= 0.5 / current_rate``
  (:data:`TAU_E_MIN_SAMPLES`). The current loop samples ``i_q`` every ``T_c = 1/current_rate``,
  and the bank is discretised with Tustin at that rate by default. For ``T_c / tau_e > 2`` the
  Tustin image ``(1 - T_c/(2 tau_e)) / (1 + T_c/(2 tau_e))`` of the electrical pole is negative:
  the discrete model rings at the Nyquist frequency, which no RL circuit does. The current also
  settles within one sample (``exp(-2) = 0.14`` of a step is left after one), so the electrical
  dynamics that the current residual models are not in the samples.
* **Electrical time constant, upper bound**: ``tau_e <= 1 s`` (:data:`TAU_E_MAX`). This is a
  physical bound. The armature time constants of even the largest synchronous machines are a
  few tenths of a second; the shipped motors have 2 ms and 10 ms. A larger value is a slip of
  units (an inductance in mH written in H, a resistance in mohm written in ohm).
* **Gimbal stiffness**: ``k_e > 0``. With ``k_e = 0`` nozzle and motor drift together
  (``L_g theta_m = L_a beta``): the model has an eigenvalue at exactly ``s = 0``, the frequency
  at which strong detection is decided. On random free-gimbal sets that pass every other rule,
  Table 1 disagreed with the oracle of the tests in 32 of 259 cases. With ``k_e > 0`` it
  disagreed in 11 of 1221, all of them the known defect of docs/parameters.md §14. Every gimbal
  has some restoring stiffness (the flexseal, or the feed lines and hoses of a bearing gimbal);
  give it.
* **Stiffness ratio**: ``10 <= kappa = k_s L_a^2 / k_e <= 1e4`` (:data:`STIFFNESS_RATIO_RANGE`).
  *Upper bound*: ``F_e = k_s (L_g theta_m - L_a beta)`` subtracts two terms of size
  ``k_s L_a beta``. For the slow gimbal motion their difference is ``k_e beta / L_a``. The force
  the analysis relies on is then ``1/kappa`` of the terms, and its rounding error is
  ``eps kappa`` relative. The FDI library judges a transfer-function entry structurally zero
  below ``fd_tol = 1e-4`` of its scale, and a singular value zero below
  ``rtol = size 1e3 eps`` (:mod:`tvcfdi.lti.tolerance`, ``size`` about 10 here). Both put the
  limit at ``kappa = 1e4``: it is ``1/fd_tol``, and it is ``rtol / eps = 1e3 size``.
  *Lower bound*: statically only ``kappa / (1 + kappa)`` of the stroke deflects the nozzle; the
  rest compresses the actuator's own compliance. Below ``kappa = 10`` more than 9 % of the
  stroke is lost.
* **Compliance damping**: ``c_s = 0`` (the paper's undamped Eq. 12, exact), or both of these
  (:data:`COMPLIANCE_DAMPING_MIN`, :data:`COMPLIANCE_DAMPING_MAX`):

  - ``c_s w_c / k_s >= 1e-4``, where ``w_c`` is the frequency scale of the model, the geometric
    mean of its modes (:func:`frequency_scale`). This is the damper force relative to the spring
    force at the frequencies where the FDI library judges structure. Below it the damper's terms
    sink into the library's rank decisions: it treats the damper as absent and gives the least
    orders of ``c_s = 0`` (cases 3 and 5 drop from order 3 to order 2), which is wrong for a
    damped set. The bound is ``fd_tol = 1e-4``, the library's structural threshold. The
    measured break lies below it: for ``callisto_class`` the orders were wrong at a ratio of
    ``2.5e-7`` and right from ``7.8e-7``, and one random set was wrong at ``2.9e-6``. The
    bound is necessary, not sufficient: on a few sets the library misjudges the damper above
    it (the known defect of docs/parameters.md §14, seen at ``1.9e-4`` on one of 1221). As a
    damping ratio at the structural mode, the bound is ``zeta_s = 2.9e-4`` for
    ``callisto_class``, below the damping of any assembled structure: joints, bearings and the
    screw give ``1e-3`` to ``1e-1``, and the material loss of steel alone gives about ``5e-5``.
  - ``zeta_s = c_s w_s / (2 k_s) <= 1``, where ``w_s`` is the structural mode
    (:func:`structural_mode_frequency`). A compliance with ``zeta_s > 1`` is overdamped, a
    dashpot rather than a structure. It has no structural mode, which the mode-separation
    budget presumes, and its two real poles (``k_s / c_s`` and ``c_s`` over the masses) move
    apart like ``4 zeta_s^2``.

* **Spread of the modes**: ``max |lambda| / min |lambda| <= 1e4`` over the eigenvalues of the
  state matrix of Eq. 16 (:data:`MODE_SPREAD_MAX`). It is checked only on a set that passes the
  rules above, which name their cause more precisely. The FDI library judges structure at test
  points spanning four decades around the geometric mean of the modes (``10^-2 .. 10^2`` of it,
  :func:`tvcfdi.lti.ss.sample_points`). It also decides strong detection on a reference
  denominator tied to that mean. A mode outside that span is seen only through its asymptote.
  The message names the outlier mode (whichever of the fastest and the slowest is farther from
  the median mode) and the fields that pushed it out, compared with the shipped sets.

Every rule is checked on the model that ``analyze`` and ``synthesize`` use by default: no
back-EMF. The disturbance input does not change the state matrix.

Examples
--------
>>> from tvcfdi.tvc import load_params
>>> p = load_params()
>>> plausibility_problems(p)
[]
>>> bad = p.model_copy(update={"motor": p.motor.model_copy(update={"L_m": 1e-15})})
>>> [problem.field for problem in plausibility_problems(bad)]
['motor.L_m']
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

from tvcfdi.errors import Problem

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from tvcfdi.tvc.params import ParameterSet

#: ``tau_e * current_rate`` must be at least this, so that the Tustin image of the electrical
#: pole, ``(1 - x/2) / (1 + x/2)`` with ``x = T_c / tau_e``, is not negative.
TAU_E_MIN_SAMPLES = 0.5
#: Largest plausible electrical time constant ``L_m / R_m`` [s].
TAU_E_MAX = 1.0
#: ``(lower, upper)`` bounds of ``k_s L_a^2 / k_e``. The lower bound 10 keeps the stroke lost in
#: the compliance under 9 %. The upper bound ``1 / fd_tol = 1e4`` keeps the F_e cancellation
#: resolvable.
STIFFNESS_RATIO_RANGE = (10.0, 1.0e4)
#: Smallest damper-to-spring force ratio ``c_s w_c / k_s`` at the model's frequency scale when
#: ``c_s > 0``: ``fd_tol``, so that the damper is not judged structurally absent.
COMPLIANCE_DAMPING_MIN = 1.0e-4
#: Largest compliance damping ratio ``c_s w_s / (2 k_s)`` at the structural mode: an
#: underdamped structure.
COMPLIANCE_DAMPING_MAX = 1.0
#: Largest ratio of the fastest to the slowest mode of the linear model.
MODE_SPREAD_MAX = 1.0e4
#: The current loop's dead time in current-loop samples: the one-sample computation delay of
#: the ACC plus the half sample of the zero-order hold.
CURRENT_LOOP_DEAD_SAMPLES = 1.5

_EPS = 2.220446049250313e-16

# The parameters the state matrix depends on, for naming the ones a mode spread comes from
# (in this order where two matter equally).
_MODEL_FIELDS = (
    ("motor", "L_m"), ("motor", "R_m"), ("motor", "J_r"), ("motor", "b_a"), ("motor", "k_t"),
    ("transmission", "lead"), ("transmission", "gear_ratio"), ("transmission", "L_g"),
    ("transmission", "eta_direct"), ("transmission", "J_screw"),
    ("compliance", "k_s"), ("compliance", "c_s"),
    ("nozzle", "J_e"), ("nozzle", "M_e"), ("nozzle", "L_e"), ("nozzle", "k_e"), ("nozzle", "b_e"),
    ("nozzle", "L_a"),
    ("nonlinear", "rod_mass"),
)


def mechanical_matrix(params: ParameterSet) -> np.ndarray:
    """The mechanical block of the state matrix of Eq. 16 (states ``beta, beta_dot, theta_m,
    omega_m``).

    Without back-EMF the state matrix of :func:`tvcfdi.tvc.model.state_matrices` is block upper
    triangular: this block, and the electrical pole ``-R_m / L_m``. Its eigenvalues are
    therefore those of this block and that pole. The block is built here with numpy alone, so
    that loading a parameter set does not import python-control; a test checks it against
    ``state_matrices``. Entries that overflow come out as ``inf`` (never an exception).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> mechanical_matrix(load_params()).shape
    (4, 4)
    """
    import numpy as np

    n, c = params.nozzle, params.compliance
    L_g, L_a, J_a, J_G = params.L_g, n.L_a, params.J_a, n.J_G
    eta = params.transmission.eta_direct
    M = np.zeros((4, 4))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        M[0, 1] = 1.0
        M[1] = np.array([-(n.k_e + L_a * L_a * c.k_s), -(n.b_e + L_a * L_a * c.c_s),
                         c.k_s * L_g * L_a, c.c_s * L_g * L_a]) / J_G
        M[2, 3] = 1.0
        M[3] = np.array([L_g * L_a * c.k_s / eta, L_g * L_a * c.c_s / eta,
                         -(L_g * L_g) * c.k_s / eta,
                         -(params.motor.b_a + L_g * L_g * c.c_s / eta)]) / J_a
    return M


def modes(params: ParameterSet) -> np.ndarray:
    """Eigenvalues of the state matrix of Eq. 16 (no back-EMF), electrical pole last [1/s].

    ``nan`` everywhere if an entry of the matrix is not a finite number.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> float(modes(load_params())[-1].real)
    -500.0
    """
    import numpy as np

    M = mechanical_matrix(params)
    pole = -params.motor.R_m / params.motor.L_m
    if not (np.isfinite(M).all() and math.isfinite(pole)):
        return np.full(5, np.nan + 0j)
    return np.concatenate([np.linalg.eigvals(M), [pole + 0j]])


def mode_spread(params: ParameterSet) -> float:
    """``max |lambda| / min |lambda|`` over the modes of the linear model (``inf`` when a mode is
    zero or the matrix is not finite).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> round(mode_spread(load_params()))
    102
    """
    import numpy as np

    sizes = np.abs(modes(params))
    if not np.isfinite(sizes).all() or sizes.min() == 0:
        return math.inf
    return float(sizes.max() / sizes.min())


def frequency_scale(params: ParameterSet) -> float:
    """Geometric mean of the modes' ``|lambda|`` [rad/s], the frequency scale on which the FDI
    library places its test points (``nan`` if the state matrix is not finite).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> round(frequency_scale(load_params()), 1)
    73.9
    """
    import numpy as np

    sizes = np.abs(modes(params))
    if not np.isfinite(sizes).all() or sizes.min() == 0:
        return math.nan
    return float(np.exp(np.mean(np.log(sizes))))


def structural_mode_frequency(params: ParameterSet) -> float:
    """Undamped structural (two-mass) mode ``w_s`` [rad/s], as in
    :func:`tvcfdi.tvc.model.structural_mode`.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> round(structural_mode_frequency(load_params()) / (2 * math.pi), 1)
    67.9
    """
    n, L_g, J_a = params.nozzle, params.L_g, params.J_a
    eta, k_s = params.transmission.eta_direct, params.compliance.k_s
    a = (n.k_e + n.L_a * n.L_a * k_s) / n.J_G
    d = L_g * L_g * k_s / (eta * J_a)
    # b c of [[a, -b], [-c, d]], as a product of square roots so that it cannot overflow first
    root_bc = k_s * L_g * n.L_a / math.sqrt(n.J_G * eta * J_a)
    return math.sqrt((a + d) / 2 + math.hypot((a - d) / 2, root_bc))


def stiffness_ratio(params: ParameterSet) -> float:
    """``k_s L_a^2 / k_e`` (``inf`` for ``k_e = 0``).

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> stiffness_ratio(load_params())
    1875.0
    """
    n = params.nozzle
    if n.k_e == 0:
        return math.inf
    return params.compliance.k_s * n.L_a * n.L_a / n.k_e


def compliance_damping(params: ParameterSet) -> float:
    """Damping ratio of the compliance at the structural mode, ``c_s w_s / (2 k_s)``.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> round(compliance_damping(load_params()), 4)
    0.0285
    """
    c = params.compliance
    return c.c_s * structural_mode_frequency(params) / (2.0 * c.k_s)


def _with_value(params: ParameterSet, group: str, name: str, value: float) -> ParameterSet:
    sub = getattr(params, group).model_copy(update={name: value})
    return params.model_copy(update={group: sub})


def _value(params: ParameterSet, path: str) -> float:
    group, name = path.split(".")
    return getattr(getattr(params, group), name)


def outlier_mode(params: ParameterSet) -> tuple[float, str, list[tuple[str, float]]]:
    """The mode that sets the spread, and the fields it depends on.

    The outlier is whichever of the fastest and the slowest mode lies farther, in decades, from
    the median mode. Returns its ``|lambda|`` [1/s], what it is, and ``d ln|lambda| / d ln p``
    for every nonzero parameter ``p`` of the state matrix, largest magnitude first.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> p = load_params()
    >>> p = p.model_copy(update={"motor": p.motor.model_copy(update={"L_m": 1e-9})})
    >>> size, kind, sens = outlier_mode(p)
    >>> f"{size:.3g}", kind
    ('5e+08', 'the fastest mode, the electrical pole R_m / L_m')
    >>> [(name, round(s, 2)) for name, s in sens[:2]]
    [('motor.L_m', -1.0), ('motor.R_m', 1.0)]
    """
    import numpy as np

    lam = modes(params)
    sizes = np.sort(np.abs(lam))
    logs = np.log(sizes)
    median = float(np.median(logs))
    fastest = logs[-1] - median >= median - logs[0]
    target = float(sizes[-1] if fastest else sizes[0])
    k = int(np.argmin(np.abs(np.abs(lam) - target)))
    kind = "the fastest mode" if fastest else "the slowest mode"
    if k == lam.size - 1:
        kind += ", the electrical pole R_m / L_m"
    elif abs(lam[k].imag) > 0:
        kind += ", a mechanical oscillation"
    else:
        kind += ", a real (overdamped) mechanical mode"
    h = 1e-6
    out = []
    for group, name in _MODEL_FIELDS:
        value = getattr(getattr(params, group), name)
        if not value:  # None (an unused ratio field) or zero
            continue
        lam2 = modes(_with_value(params, group, name, value * (1 + h)))
        moved = float(abs(lam2[int(np.argmin(np.abs(lam2 - lam[k])))]))
        if moved > 0 and math.isfinite(moved):
            out.append((f"{group}.{name}", float(math.log(moved / target) / math.log1p(h))))
    out.sort(key=lambda item: -round(abs(item[1]), 6))  # stable: ties keep the list order
    return target, kind, out


@functools.cache
def _reference_values() -> dict[str, tuple[float, ...]]:
    """Each state-matrix field's values in the shipped sets: the reference for naming fields.

    Read from the shipped TOML files directly: loading them as parameter sets would run this
    check on them again (and import :mod:`tvcfdi.tvc.params` from here, a cycle).
    """
    import tomllib
    from importlib import resources

    refs: dict[str, list[float]] = {}
    for entry in sorted((resources.files("tvcfdi.tvc") / "data").iterdir(), key=str):
        if not entry.name.endswith(".toml"):
            continue
        data = tomllib.loads(entry.read_text(encoding="utf-8"))
        for group, field in _MODEL_FIELDS:
            value = data.get(group, {}).get(field, {}).get("value")
            if value:
                refs.setdefault(f"{group}.{field}", []).append(float(value))
        tr = {k: v["value"] for k, v in data["transmission"].items()}
        L_g = tr.get("L_g") or tr["lead"] / (2 * math.pi * tr.get("gear_ratio", 1.0))
        refs.setdefault("transmission.L_g", []).append(float(L_g))
    return {key: tuple(values) for key, values in refs.items()}


def _departures(params: ParameterSet, sens: list[tuple[str, float]], *, fastest: bool
                ) -> list[tuple[str, float]]:
    """The fields whose departure from the nearest shipped value pushed the outlier mode out.

    Each comes with that push, in decades of ``|lambda|``, to first order: the sensitivity
    times the distance in decades. The list is sorted largest push first. When no departure
    pushed the mode out, the most sensitive fields are returned instead.
    """
    refs = _reference_values()
    pushes = []
    for name, s in sens:
        value = _value(params, name)
        options = refs.get(name)
        if not options or not value:
            continue
        distance = min((math.log10(value / ref) for ref in options), key=abs)
        push = s * distance if fastest else -s * distance
        if push > 0.05:
            pushes.append((name, push))
    pushes.sort(key=lambda item: -item[1])
    return pushes[:3] if pushes else [(name, 0.0) for name, _ in sens[:2]]


def _largest_departure(params: ParameterSet) -> str:
    """The state-matrix field farthest, in decades, from its nearest shipped value."""
    refs = _reference_values()
    best, far = "motor.L_m", -1.0
    for group, name in _MODEL_FIELDS:
        path = f"{group}.{name}"
        value = getattr(getattr(params, group), name)
        if value and refs.get(path):
            distance = min(abs(math.log10(value / ref)) for ref in refs[path])
            if distance > far:
                best, far = path, distance
    return best


def rate_problems(params: ParameterSet) -> list[Problem]:
    """The broken rules of the sample-rate hierarchy: ``current_rate >= speed_rate >=
    position_rate``, each a whole multiple of the next.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> p = load_params()
    >>> odd = p.model_copy(update={"controller": p.controller.model_copy(update={
    ...     "current_rate": 6000.0, "speed_rate": 2000.0, "position_rate": 1500.0})})
    >>> problem = rate_problems(odd)[0]
    >>> problem.field, problem.value, problem.rule[:55]
    ('controller.position_rate', 1500.0, 'controller.speed_rate / controller.position_rate = 2000')
    """
    c = params.controller
    problems = []
    for fast, slow in (("current_rate", "speed_rate"), ("speed_rate", "position_rate")):
        f, s = getattr(c, fast), getattr(c, slow)
        ratio = f / s
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            problems.append(Problem(f"controller.{slow}", s, (
                f"controller.{fast} / controller.{slow} = {f:g} / {s:g} = {ratio:.6g}; the "
                "sample rates must nest, current_rate >= speed_rate >= position_rate, each a "
                "whole multiple of the next (the multi-rate scheduler runs each loop every "
                "n-th sample of the loop inside it)")))
    return problems


def current_loop_phase_margin(params: ParameterSet) -> float:
    """The current loop's phase margin [deg] as :func:`tvcfdi.acc.tune_cascade` tunes it.

    The PI's zero cancels the electrical pole (``k_i / k_p = R_m / L_m``), so the open loop is
    ``w_c / s`` with ``w_c = 2 pi controller.current_bandwidth``, behind a dead time of
    :data:`CURRENT_LOOP_DEAD_SAMPLES` current-loop samples and the current sensor's first-order
    lag: ``90 - 360 f_c 1.5 / f_s - atan(f_c / f_sensor)`` degrees at the crossover near
    ``f_c``, the one the sample rate limits. It neglects the back-EMF (which adds a second,
    low-frequency crossover near the gimbal mode, docs/acc.md); the python-control analysis of
    the linearised cascade without it gives 52.2 deg for callisto_class and 52.5 for
    vega_p80_class at that crossover, this 51.7 for both.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> round(current_loop_phase_margin(load_params()), 1)
    51.7
    """
    c = params.controller
    f_c = c.current_bandwidth
    dead = 360.0 * f_c * CURRENT_LOOP_DEAD_SAMPLES / c.current_rate
    return 90.0 - dead - math.degrees(math.atan(f_c / params.sensors.i_q.bandwidth))


def plausibility_problems(params: ParameterSet) -> list[Problem]:
    """Every broken plausibility or conditioning rule of ``params`` (see the module docstring).

    Returns
    -------
    list of Problem
        Empty when the set passes. Each problem names the field, its value and the rule. The
        rule states the bounded quantity, its value, the bound and the reason.

    Examples
    --------
    >>> from tvcfdi.tvc import load_params
    >>> p = load_params()
    >>> stiff = p.model_copy(update={"compliance": p.compliance.model_copy(update={"k_s": 1e30})})
    >>> print(plausibility_problems(stiff)[0].sentence()[:92])
    field 'compliance.k_s' = 1e+30: the stiffness ratio k_s L_a^2 / k_e = 6.25e+25 (nozzle.L_a =
    """
    problems: list[Problem] = []
    m, n, c = params.motor, params.nozzle, params.compliance
    rate = params.controller.current_rate

    if not n.J_G > 0:
        problems.append(Problem("nozzle.J_e", n.J_e, (
            f"the nozzle's inertia about the gimbal J_G = J_e + M_e L_e^2 = {n.J_G:g} kg m^2 "
            f"(nozzle.M_e = {n.M_e:g} kg, nozzle.L_e = {n.L_e:g} m) must be positive: the nozzle "
            "equation (Eq. 14) divides by it")))

    tau_e = m.L_m / m.R_m
    if tau_e * rate < TAU_E_MIN_SAMPLES:
        problems.append(Problem("motor.L_m", m.L_m, (
            f"the electrical time constant L_m / R_m = {tau_e:.3g} s (motor.R_m = {m.R_m:g} ohm) "
            f"is below {TAU_E_MIN_SAMPLES:g} current-loop sample period "
            f"({TAU_E_MIN_SAMPLES / rate:.3g} s at controller.current_rate = {rate:g} Hz): the "
            "current would settle within one sample, and the Tustin image of the electrical "
            "pole, with which the bank is discretised at that rate, turns negative (it rings at "
            "Nyquist), so the dynamics the current residual models are not in the samples; "
            "check the units (H, ohm, Hz)")))
    elif tau_e > TAU_E_MAX:
        problems.append(Problem("motor.L_m", m.L_m, (
            f"the electrical time constant L_m / R_m = {tau_e:.3g} s (motor.R_m = {m.R_m:g} ohm) "
            f"exceeds {TAU_E_MAX:g} s, longer than in any copper-wound machine (even the "
            "largest synchronous machines have armature time constants of a few tenths of a "
            "second); an inductance in mH written as H, or a resistance in mohm written as "
            "ohm?")))

    lo, hi = STIFFNESS_RATIO_RANGE
    if n.k_e == 0:
        problems.append(Problem("nozzle.k_e", n.k_e, (
            "a gimbal without stiffness lets nozzle and motor drift together, an eigenvalue at "
            "exactly s = 0, where strong (DC) detection is decided; on such sets the analysis "
            "is not reliable (Table 1 was wrong on 32 of 259 random ones); "
            "give the gimbal's restoring stiffness (flexseal, or the feed lines of a bearing "
            f"gimbal), between k_s L_a^2 / {hi:g} = {c.k_s * n.L_a * n.L_a / hi:.3g} and "
            f"k_s L_a^2 / {lo:g} = {c.k_s * n.L_a * n.L_a / lo:.3g} N m/rad")))
    else:
        kappa = stiffness_ratio(params)
        where = (f"the stiffness ratio k_s L_a^2 / k_e = {kappa:.3g} (nozzle.L_a = {n.L_a:g} m, "
                 f"nozzle.k_e = {n.k_e:g} N m/rad)")
        if not kappa <= hi:
            problems.append(Problem("compliance.k_s", c.k_s, (
                f"{where} exceeds {hi:g}: F_e = k_s (L_g theta_m - L_a beta) then subtracts "
                f"terms {kappa:.3g} times larger than the gimbal spring's share of it, whose "
                f"rounding error eps * kappa = {_EPS * kappa:.2g} relative leaves that share "
                "below what the FDI analysis can tell from zero (structural threshold fd_tol = "
                "1e-4 = 1/1e4; rank tolerance 1e3 eps per dimension)")))
        elif kappa < lo:
            problems.append(Problem("compliance.k_s", c.k_s, (
                f"{where} is below {lo:g}: the actuator's compliance would be about as soft as "
                f"the gimbal spring, and only kappa / (1 + kappa) = {kappa / (1 + kappa):.0%} of "
                "the stroke would deflect the nozzle (the rest compresses the actuator); a "
                "stiffness in N/mm written as N/m?")))

    if c.c_s > 0 and not problems:  # both depend on k_s and the masses: judged once they pass
        w_c = frequency_scale(params)
        force_ratio = c.c_s * w_c / c.k_s
        zeta = compliance_damping(params)
        if force_ratio < COMPLIANCE_DAMPING_MIN:
            problems.append(Problem("compliance.c_s", c.c_s, (
                f"the damper-to-spring force ratio c_s w_c / k_s = {force_ratio:.3g} at the "
                f"model's frequency scale w_c = {w_c:.4g} rad/s (the geometric mean of its modes, "
                f"where the FDI analysis judges structure; compliance.k_s = {c.k_s:g} N/m) is "
                f"below {COMPLIANCE_DAMPING_MIN:g}, the library's structural threshold fd_tol: "
                "the analysis would treat the damper as absent and report the least orders of "
                "an undamped compliance (measured: wrong at 2.9e-6 and below); write c_s = 0 "
                "for the paper's undamped Eq. 12")))
        elif zeta > COMPLIANCE_DAMPING_MAX:
            problems.append(Problem("compliance.c_s", c.c_s, (
                f"the compliance damping ratio c_s w_s / (2 k_s) = {zeta:.3g} (w_s = "
                f"{structural_mode_frequency(params):.4g} rad/s, the structural mode; "
                f"compliance.k_s = {c.k_s:g} N/m) exceeds {COMPLIANCE_DAMPING_MAX:g}: an "
                "overdamped compliance is a dashpot, not a structure; it has no structural mode "
                "(which the mode-separation budget presumes), and its two real poles move apart "
                "like 4 zeta_s^2")))

    problems.extend(rate_problems(params))
    margin = current_loop_phase_margin(params)
    if not margin > 0.0:
        ctl = params.controller
        problems.append(Problem("controller.current_bandwidth", ctl.current_bandwidth, (
            f"the current loop tuned for it would be unstable: its phase margin 90 - 360 "
            f"f_c {CURRENT_LOOP_DEAD_SAMPLES:g} / f_s - atan(f_c / f_sensor) = {margin:.3g} deg "
            f"(controller.current_rate f_s = {ctl.current_rate:g} Hz, sensors.i_q.bandwidth "
            f"= {params.sensors.i_q.bandwidth:g} Hz; the ACC's one-sample computation delay "
            "and the hold are 1.5 samples of dead time) is not positive; the current loop "
            f"needs a rate well above {6 * ctl.current_bandwidth:g} Hz (6 f_c), typically "
            "10-20 times its bandwidth")))
    if problems:  # the rules above name the cause more precisely than the spread would
        return problems
    spread = mode_spread(params)
    if not spread <= 1.0 / _EPS:  # not even the eigenvalues resolve such a spread
        primary = _largest_departure(params)
        problems.append(Problem(primary, _value(params, primary), (
            f"the state matrix of Eq. 16 is beyond double precision (its modes span {spread:.3g}, "
            "more than 1/eps, or an entry overflows or a mode underflows to zero); of its "
            "parameters this one is the farthest from the shipped sets")))
    elif spread > MODE_SPREAD_MAX:
        import numpy as np

        sizes = np.sort(np.abs(modes(params)))
        size, kind, sens = outlier_mode(params)
        blamed = (_departures(params, sens, fastest=kind.startswith("the fastest"))
                  or [(_largest_departure(params), 0.0)])
        primary = blamed[0][0]
        problems.append(Problem(primary, _value(params, primary), (
            f"the modes of the linear model (Eq. 16) span {spread:.3g} (|lambda| from "
            f"{sizes[0]:.3g} to {sizes[-1]:.3g} 1/s), above {MODE_SPREAD_MAX:g}: the FDI "
            "analysis judges structure at test points two decades either side of the modes' "
            "geometric mean, and a mode outside them is seen only through its asymptote; the "
            f"outlier is {kind}, |lambda| = {size:.3g} 1/s, pushed out, against the shipped "
            "sets, by " + ", ".join(f"{name} = {_value(params, name):g} ({x:.2g} decades of it)"
                                    for name, x in blamed))))
    return problems
