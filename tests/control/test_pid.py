"""Discrete PID of SPEC §4.2: dead band, one step, integral, anti-windup, tuning helpers."""

import math

import numpy as np
import pytest

from follower.control.pid import PidGains, dead_band, empirical_kp, pid_step, ziegler_nichols

DT = 0.05


# ---------------------------------------------------------------------------------------
# Dead band (eq. 4.12, sign corrected)


@pytest.mark.parametrize("e, e0, expected", [
    (0.5, 0.1, 0.4),
    (-0.5, 0.1, -0.4),  # the thesis's unsigned e - e0 would give -0.6
    (0.1, 0.1, 0.0),  # on the edge: inside
    (-0.1, 0.1, 0.0),
    (0.05, 0.1, 0.0),
    (-0.0999, 0.1, 0.0),
    (0.3, 0.0, 0.3),  # no band: E = e
    (-0.3, 0.0, -0.3),
])
def test_dead_band_subtracts_e0_with_the_sign_of_e(e, e0, expected):
    assert dead_band(e, e0) == pytest.approx(expected, abs=1e-15)


def test_dead_band_is_odd_continuous_and_never_crosses_zero():
    e0 = 0.2
    errors = np.linspace(-2.0, 2.0, 4001)
    E = np.array([dead_band(e, e0) for e in errors])
    np.testing.assert_allclose(E, -np.array([dead_band(-e, e0) for e in errors]), atol=1e-15)
    # |E| = max(0, |e| - e0) and E never has the opposite sign of e.
    np.testing.assert_allclose(np.abs(E), np.maximum(0.0, np.abs(errors) - e0), atol=1e-12)
    assert np.all(E * errors >= 0.0)
    # Continuous: the steps of E are never larger than the steps of e.
    assert np.max(np.abs(np.diff(E))) <= np.max(np.diff(errors)) + 1e-12


# ---------------------------------------------------------------------------------------
# One step (eqs. 4.11, 4.13, 4.14)


def test_one_step_matches_the_closed_form():
    g = PidGains(kp=1.5, ki=0.4, kd=0.2, dead_band=0.05, output_limit=10.0)
    e, integral, previous_E = 0.7, 0.3, 0.5
    V, new_integral, E = pid_step(e, integral, previous_E, DT, g)
    E_expected = 0.7 - 0.05
    D = (E_expected - previous_E) / DT
    np.testing.assert_allclose(E, E_expected)
    np.testing.assert_allclose(V, 1.5 * E_expected + 0.4 * integral + 0.2 * D)
    # The output uses I_t; the returned integral is I_{t+1} = I_t + E dt.
    np.testing.assert_allclose(new_integral, integral + E_expected * DT)


def test_negative_error_one_step():
    g = PidGains(kp=2.0, ki=1.0, kd=0.1, dead_band=0.1, output_limit=10.0)
    V, new_integral, E = pid_step(-0.6, -0.2, -0.3, DT, g)
    np.testing.assert_allclose(E, -0.5)
    np.testing.assert_allclose(V, 2.0 * -0.5 + 1.0 * -0.2 + 0.1 * (-0.5 + 0.3) / DT)
    np.testing.assert_allclose(new_integral, -0.2 - 0.5 * DT)


def test_integral_accumulates_E_dt():
    g = PidGains(kp=0.1, ki=0.1, kd=0.0, dead_band=0.02, output_limit=100.0)
    rng = np.random.default_rng(3)
    errors = rng.uniform(-1.0, 1.0, 200)
    integral, previous_E = 0.0, 0.0
    for e in errors:
        _, integral, previous_E = pid_step(float(e), integral, previous_E, DT, g)
    expected = sum(dead_band(float(e), 0.02) for e in errors) * DT
    np.testing.assert_allclose(integral, expected, rtol=1e-12)


def test_derivative_is_of_the_dead_banded_error():
    g = PidGains(kp=0.0, ki=0.0, kd=1.0, dead_band=0.2, output_limit=100.0)
    # Raw error goes 0.3 -> 0.5: E goes 0.1 -> 0.3, D = 0.2 / dt (not of the raw error).
    _, _, E1 = pid_step(0.3, 0.0, 0.0, DT, g)
    V, _, E2 = pid_step(0.5, 0.0, E1, DT, g)
    np.testing.assert_allclose([E1, E2], [0.1, 0.3])
    np.testing.assert_allclose(V, (0.3 - 0.1) / DT)
    # Inside the band on both steps: no derivative even though e changed.
    V_in, _, _ = pid_step(-0.15, 0.0, dead_band(0.19, 0.2), DT, g)
    assert V_in == 0.0


# ---------------------------------------------------------------------------------------
# Saturation and anti-windup (eq. 4.15)


@pytest.mark.parametrize("e, limit", [(5.0, 1.0), (-5.0, 1.0), (100.0, 2.5), (-3.0, 0.5)])
def test_output_saturates_at_plus_minus_output_limit(e, limit):
    g = PidGains(kp=1.0, ki=0.0, kd=0.0, output_limit=limit)
    V, _, _ = pid_step(e, 0.0, dead_band(e, 0.0), DT, g)
    assert V == math.copysign(limit, e)


def test_unsaturated_output_is_not_clipped():
    g = PidGains(kp=1.0, output_limit=1.0)
    V, _, _ = pid_step(0.999, 0.0, 0.999, DT, g)
    np.testing.assert_allclose(V, 0.999)


def test_anti_windup_ka0_freezes_the_integral_while_saturated():
    g = PidGains(kp=1.0, ki=0.5, output_limit=1.0, anti_windup_ka=0.0)
    integral = 0.25
    for _ in range(20):
        V, integral, E = pid_step(3.0, integral, 3.0, DT, g)
        assert V == 1.0
    assert integral == 0.25
    # Out of saturation it integrates again.
    V, integral, _ = pid_step(0.4, integral, 0.4, DT, g)
    np.testing.assert_allclose(V, 0.4 + 0.5 * 0.25)
    np.testing.assert_allclose(integral, 0.25 + 0.4 * DT)


def test_anti_windup_ka1_integrates_anyway():
    g = PidGains(kp=1.0, ki=0.5, output_limit=1.0, anti_windup_ka=1.0)
    integral = 0.25
    for _ in range(20):
        V, integral, _ = pid_step(3.0, integral, 3.0, DT, g)
        assert V == 1.0
    np.testing.assert_allclose(integral, 0.25 + 20 * 3.0 * DT)


def test_anti_windup_partial_ka_scales_the_increment():
    g = PidGains(kp=1.0, ki=0.0, output_limit=1.0, anti_windup_ka=0.3)
    _, integral, _ = pid_step(-2.0, 0.1, -2.0, DT, g)
    np.testing.assert_allclose(integral, 0.1 + 0.3 * -2.0 * DT)


def test_saturation_test_uses_the_unclipped_output_including_the_integral():
    # Kp E = 0.6 alone is inside the limit; Ki I pushes V to 1.1 > 1: saturated, frozen.
    g = PidGains(kp=1.0, ki=1.0, output_limit=1.0, anti_windup_ka=0.0)
    V, integral, _ = pid_step(0.6, 0.5, 0.6, DT, g)
    assert V == 1.0 and integral == 0.5
    # |V| == V_max exactly is not "> V_max": it integrates.
    V, integral, _ = pid_step(0.5, 0.5, 0.5, DT, g)
    np.testing.assert_allclose([V, integral], [1.0, 0.5 + 0.5 * DT])


def test_windup_overshoot_is_smaller_with_anti_windup():
    """A saturated integrator plant: with Ka=1 the integral winds up and overshoots more."""

    def overshoot(ka):
        g = PidGains(kp=1.0, ki=2.0, output_limit=0.5, anti_windup_ka=ka)
        y, integral, previous_E, peak = 0.0, 0.0, 1.0, 0.0
        for _ in range(600):
            u, integral, previous_E = pid_step(1.0 - y, integral, previous_E, 0.01, g)
            y += u * 0.01  # plant: y' = u
            peak = max(peak, y)
        return peak - 1.0

    assert overshoot(0.0) < 0.5 * overshoot(1.0)
    assert overshoot(1.0) > 0.1


# ---------------------------------------------------------------------------------------
# Closed loop: first-order plant tau y' = -y + u


def simulate_first_order(gains: PidGains, *, reference=1.0, tau=0.5, dt=0.01, steps=3000):
    y, integral, previous_E = 0.0, 0.0, dead_band(reference, gains.dead_band)
    for _ in range(steps):
        u, integral, previous_E = pid_step(reference - y, integral, previous_E, dt, gains)
        y += dt * (-y + u) / tau
    return y


@pytest.mark.parametrize("kp", [1.0, 3.0])
def test_p_only_leaves_the_steady_state_error_of_the_closed_form(kp):
    y = simulate_first_order(PidGains(kp=kp, output_limit=100.0))
    # Static gain 1: y = Kp (r - y) -> r - y = r / (1 + Kp).
    np.testing.assert_allclose(1.0 - y, 1.0 / (1.0 + kp), rtol=1e-6)


def test_pi_removes_the_steady_state_error():
    y_p = simulate_first_order(PidGains(kp=3.0, output_limit=100.0))
    y_pi = simulate_first_order(PidGains(kp=3.0, ki=2.0, output_limit=100.0))
    assert abs(1.0 - y_p) > 0.2
    assert abs(1.0 - y_pi) < 1e-4


def test_dead_band_leaves_at_most_e0_of_steady_state_error_with_pi():
    e0 = 0.05
    y = simulate_first_order(PidGains(kp=3.0, ki=2.0, dead_band=e0, output_limit=100.0))
    assert abs(1.0 - y) <= e0 + 1e-6
    assert abs(1.0 - y) > 0.5 * e0  # it stops at the edge of the band, not at 0


# ---------------------------------------------------------------------------------------
# Tuning: Ziegler-Nichols (table 4.3) and Kp = V_max / E_max (4.16)

K_PC, P_C = 4.0, 1.6

# Table 4.3 as printed in the thesis (discrete gains: I = sum E, D = E_t - E_{t-1}).
TABLE_4_3 = {
    "P": (0.5 * K_PC, 0.0, 0.0),
    "PI": (0.45 * K_PC, 1.2 * K_PC * DT / P_C, 0.0),
    "PD": (0.8 * K_PC, 0.0, K_PC * P_C / (8 * DT)),
    "PID": (0.6 * K_PC, 2 * K_PC * DT / P_C, K_PC * P_C / (8 * DT)),
}


@pytest.mark.parametrize("kind", sorted(TABLE_4_3))
def test_ziegler_nichols_table_4_3_numbers(kind):
    kp, ki, kd = ziegler_nichols(kind, K_PC, P_C, DT)
    kp_t, ki_t, kd_t = TABLE_4_3[kind]
    # Returned as the continuous gains of pid_step (I = sum E dt, D = dE/dt).
    np.testing.assert_allclose([kp, ki, kd], [kp_t, ki_t / DT, kd_t * DT], rtol=1e-12)


def test_ziegler_nichols_spot_values():
    np.testing.assert_allclose(ziegler_nichols("P", 4.0, 1.6, DT), [2.0, 0.0, 0.0])
    np.testing.assert_allclose(ziegler_nichols("PI", 4.0, 1.6, DT), [1.8, 3.0, 0.0])
    np.testing.assert_allclose(ziegler_nichols("PD", 4.0, 1.6, DT), [3.2, 0.0, 0.8])
    np.testing.assert_allclose(ziegler_nichols("PID", 4.0, 1.6, DT), [2.4, 5.0, 0.8])


@pytest.mark.parametrize("kind", ["PI", "PD", "PID"])
def test_ziegler_nichols_gains_give_the_thesis_discrete_controller(kind):
    """pid_step with the returned gains == the thesis's sum/difference PID with table gains."""
    kp, ki, kd = ziegler_nichols(kind, K_PC, P_C, DT)
    _, ki_t, kd_t = TABLE_4_3[kind]
    g = PidGains(kp=kp, ki=ki, kd=kd, output_limit=1e9)
    rng = np.random.default_rng(7)
    errors = rng.normal(0.0, 1.0, 50)
    integral, previous_E = 0.0, 0.0
    total, previous = 0.0, 0.0
    for e in errors:
        V, integral, previous_E = pid_step(float(e), integral, previous_E, DT, g)
        V_thesis = kp * e + ki_t * total + kd_t * (e - previous)
        np.testing.assert_allclose(V, V_thesis, rtol=1e-9, atol=1e-9)
        total += e
        previous = e


def test_ziegler_nichols_unknown_kind_names_it():
    with pytest.raises(ValueError, match="kind"):
        ziegler_nichols("PIDD", 1.0, 1.0, DT)


@pytest.mark.parametrize("v_max, e_max", [(2.5, 2.5), (2.5, 0.5), (1.2, math.pi / 2)])
def test_empirical_kp_is_vmax_over_emax(v_max, e_max):
    kp = empirical_kp(v_max, e_max)
    np.testing.assert_allclose(kp, v_max / e_max)
    # Full output exactly at the largest expected error, proportional below it.
    g = PidGains(kp=kp, output_limit=v_max)
    np.testing.assert_allclose(pid_step(e_max, 0.0, e_max, DT, g)[0], v_max)
    np.testing.assert_allclose(pid_step(0.5 * e_max, 0.0, 0.5 * e_max, DT, g)[0], 0.5 * v_max)


@pytest.mark.parametrize("e_max", [0.0, -1.0])
def test_empirical_kp_rejects_a_non_positive_max_error(e_max):
    with pytest.raises(ValueError, match="max_error"):
        empirical_kp(2.5, e_max)


@pytest.mark.parametrize("args, name", [
    ((1.0, 0.0, DT), "critical_period_s"),
    ((1.0, 1.0, 0.0), "dt"),
    ((-1.0, 1.0, DT), "critical_gain"),
])
def test_ziegler_nichols_rejects_bad_inputs_naming_them(args, name):
    with pytest.raises(ValueError, match=name):
        ziegler_nichols("PID", *args)


# ---------------------------------------------------------------------------------------
# Parameter validation


@pytest.mark.parametrize("field, value", [
    ("kp", -1.0), ("ki", -0.1), ("kd", math.nan), ("dead_band", -0.01),
    ("output_limit", 0.0), ("output_limit", math.inf), ("anti_windup_ka", 1.5),
    ("anti_windup_ka", -0.1),
])
def test_gains_validation_names_the_field(field, value):
    gains = PidGains(**{field: value})
    with pytest.raises(ValueError, match=rf"my_pid\.{field}"):
        gains.validate("my_pid")


def test_default_gains_are_valid():
    PidGains().validate()
