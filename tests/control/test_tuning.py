"""Ziegler-Nichols tuning (pure): the oscillation detector, the bisection, the rules."""

import math

import numpy as np
import pytest

from follower.control.pid import ziegler_nichols
from follower.control.tuning import (
    DECAYING,
    GROWING,
    LOST,
    SETTLED,
    SUSTAINED,
    CriticalGainNotFound,
    analyze_oscillation,
    find_critical_gain,
    swing_extrema,
    thesis_table_4_3,
    ziegler_nichols_classic,
)

T = 0.1  # sample period of the closed-form plants [s]


def integrator_with_delay(n: int, *, steps: int = 400, e0: float = 1.0):
    """The closed-form loop: a discrete integrator behind an ``n``-step delay under P control.

    ``e[k+1] = e[k] - K T e[k-n]`` (the error integrates the command ``-K e`` of ``n`` steps
    ago). Its characteristic polynomial is ``z^(n+1) - z^n + K T``, i.e.
    ``z^n (z - 1) = -K T``. The loop is at the edge of stability when a root lies on the unit
    circle, ``z = exp(i w)``: the moduli give ``|z - 1| = 2 sin(w / 2) = K T`` and the
    arguments, since ``arg(exp(i w) - 1) = (pi + w) / 2``, give ``n w + (pi + w) / 2 = pi``,
    so ``w = pi / (2 n + 1)``. Hence::

        K_pc = 2 sin(pi / (2 (2 n + 1))) / T        P_c = 2 (2 n + 1) T

    (n = 0: K_pc T = 2, period 2 steps; n = 1: K_pc T = 1, period 6 steps.)
    """

    def experiment(kp: float):
        e = np.zeros(steps)
        e[: n + 1] = e0
        for k in range(n, steps - 1):
            e[k + 1] = e[k] - kp * T * e[k - n]
        return np.arange(steps) * T, e

    critical_gain = 2.0 * math.sin(math.pi / (2 * (2 * n + 1))) / T
    critical_period_s = 2 * (2 * n + 1) * T
    return experiment, critical_gain, critical_period_s


@pytest.mark.parametrize("n", [0, 1, 2, 3, 5])
def test_the_search_finds_the_critical_gain_and_period_of_a_closed_form_loop(n):
    experiment, k_pc, p_c = integrator_with_delay(n)
    # The closed form itself: at K_pc a root is on the unit circle, below it all are inside.
    def largest_root(kp):  # of z^(n+1) - z^n + K T
        coefficients = np.zeros(n + 2)
        coefficients[0] += 1.0
        coefficients[1] -= 1.0
        coefficients[-1] += kp * T
        return np.max(np.abs(np.roots(coefficients)))

    np.testing.assert_allclose(largest_root(k_pc), 1.0, atol=1e-9)
    assert largest_root(0.97 * k_pc) < 1.0 < largest_root(1.03 * k_pc)
    found = find_critical_gain(experiment, kp_start=1.0, delta=1e-3)
    assert abs(found.critical_gain / k_pc - 1.0) < 0.05
    assert abs(found.critical_period_s / p_c - 1.0) < 0.05
    low, high = found.bracket
    assert low < high == found.critical_gain and (high - low) / high <= 0.05
    # The bracket is honest: decaying below, sustained above, on the trials themselves.
    by_kp = {trial.kp: trial.oscillation for trial in found.trials}
    assert not by_kp[low].sustained and by_kp[high].sustained


def test_a_finer_search_is_closer():
    experiment, k_pc, p_c = integrator_with_delay(2)
    found = find_critical_gain(experiment, kp_start=0.5, delta=1e-3, rel_tol=0.005,
                               tolerance=0.01)
    assert abs(found.critical_gain / k_pc - 1.0) < 0.01
    assert abs(found.critical_period_s / p_c - 1.0) < 0.01


def test_the_search_starts_above_the_critical_gain_too():
    experiment, k_pc, _ = integrator_with_delay(1)
    found = find_critical_gain(experiment, kp_start=40.0, delta=1e-3)
    assert abs(found.critical_gain / k_pc - 1.0) < 0.05
    assert found.trials[0].kp == 40.0 and found.trials[0].oscillation.sustained


def test_a_lost_measurement_above_the_critical_gain_takes_the_period_from_the_nearest_trial():
    experiment, k_pc, p_c = integrator_with_delay(2)

    def losing(kp):  # near and above K_pc the "marker" leaves the view after 20 s
        t, e = experiment(kp)
        return t, np.where((kp > 0.97 * k_pc) & (t > 20.0), np.nan, e)

    found = find_critical_gain(losing, kp_start=1.0, delta=1e-3)
    by_kp = {trial.kp: trial.oscillation for trial in found.trials}
    assert by_kp[found.critical_gain].verdict == LOST
    assert abs(found.critical_gain / k_pc - 1.0) < 0.05
    assert found.period_kp == found.bracket[0]  # the decaying trial just below
    assert abs(found.critical_period_s / p_c - 1.0) < 0.05


def test_no_oscillation_up_to_kp_max_is_an_error():
    experiment, _, _ = integrator_with_delay(2)  # K_pc = 6.18
    with pytest.raises(CriticalGainNotFound, match="up to Kp = 4"):
        find_critical_gain(experiment, kp_start=1.0, kp_max=5.0, delta=1e-3)
    with pytest.raises(CriticalGainNotFound, match="within 3 trials"):
        find_critical_gain(experiment, kp_start=0.1, delta=1e-3, max_trials=3)
    with pytest.raises(ValueError):
        find_critical_gain(experiment, kp_start=0.0, delta=1e-3)


def sine(t, *, amplitude=1.0, period=2.0, rate=0.0, offset=0.0, drift=0.0):
    """amplitude exp(rate t) sin(2 pi t / period) + offset + drift t."""
    return (amplitude * np.exp(rate * t) * np.sin(2 * np.pi * t / period)
            + offset + drift * t)


def test_the_detector_tells_decaying_sustained_and_growing_apart_and_measures_the_period():
    t = np.arange(0.0, 20.0, 0.05)
    rng = np.random.default_rng(0)
    noise = 0.01 * rng.standard_normal(t.size)
    period = 1.7
    cases = {DECAYING: -0.08, SUSTAINED: 0.0, GROWING: 0.08}  # rho = exp(rate period)
    for verdict, rate in cases.items():
        e = sine(t, period=period, rate=rate, offset=0.4, drift=0.01) + noise
        osc = analyze_oscillation(t, e, delta=0.05)
        assert osc.verdict == verdict, (verdict, osc)
        np.testing.assert_allclose(osc.ratio_per_cycle, math.exp(rate * period), atol=0.03)
        np.testing.assert_allclose(osc.period_s, period, rtol=0.01)
        assert osc.cycles == 3
    # A clean sustained oscillation: amplitude and period exactly.
    osc = analyze_oscillation(t, sine(t, amplitude=0.3, period=period), delta=0.05)
    np.testing.assert_allclose(osc.amplitude, 0.3, rtol=0.01)  # sampled at 0.05 s
    np.testing.assert_allclose(osc.ratio_per_cycle, 1.0, atol=1e-3)


def test_an_oscillation_grown_past_the_excitation_onto_a_limit_cycle_is_sustained():
    t = np.arange(0.0, 11.0, 0.05)
    period = 1.7
    # A small first swing (0.05), then a large oscillation shrinking towards a 0.2 cycle:
    # the window's amplitude falls > 5 % a cycle, but it is 4 x the excitation.
    envelope = np.where(t < 2.0, 0.05, 0.2 + 1.0 * np.exp(-0.5 * (t - 2.0)))
    e = envelope * np.sin(2 * np.pi * t / period)
    osc = analyze_oscillation(t, e, delta=0.02)
    assert osc.ratio_per_cycle < 0.95 and osc.verdict == SUSTAINED and osc.sustained
    # The same window without the growth before it (the record starts large) is decaying.
    e = (0.2 + 1.0 * np.exp(-0.5 * t)) * np.sin(2 * np.pi * t / period)
    osc = analyze_oscillation(t, e, delta=0.02)
    assert osc.ratio_per_cycle < 0.95 and osc.verdict == DECAYING


def test_noise_below_the_hysteresis_and_a_settled_response_are_settled():
    t = np.arange(0.0, 20.0, 0.05)
    rng = np.random.default_rng(1)
    assert analyze_oscillation(t, 0.01 * rng.standard_normal(t.size),
                               delta=0.05).verdict == SETTLED
    # A step response that rings three times and then stays flat for many periods.
    e = sine(t, period=1.0, rate=-1.0) + 0.5
    osc = analyze_oscillation(t, e, delta=0.02)
    assert osc.verdict == SETTLED and not osc.sustained


def test_a_lost_measurement_counts_as_not_decaying():
    t = np.arange(0.0, 10.0, 0.05)
    e = sine(t, rate=-0.5)
    e[150:] = np.nan
    osc = analyze_oscillation(t, e, delta=0.01)
    assert osc.verdict == LOST and osc.sustained


def test_swing_extrema_alternate_and_ignore_small_wiggles():
    t = np.arange(0.0, 4.0, 0.01)
    e = np.sin(2 * np.pi * t / 2.0) + 0.05 * np.sin(2 * np.pi * t / 0.1)
    times, values = swing_extrema(t, e, delta=0.3)
    # The start (the signal leaves it upwards by more than delta), then peaks near 0.5 and
    # 2.5 s and troughs near 1.5 and 3.5 s; the 0.1 s wiggles make none.
    np.testing.assert_allclose(times, [0.0, 0.5, 1.5, 2.5, 3.5], atol=0.06)
    assert np.all(np.diff(np.sign(values[1:])) != 0)


def test_ziegler_nichols_classic_rule():
    K, P = 10.0, 2.0
    zn = ziegler_nichols_classic(K, P)
    expected = {  # (Kp, Ki = Kp / Ti, Kd = Kp Td), worked by hand
        "P": (5.0, 0.0, 0.0),
        "PI": (4.5, 4.5 / (2.0 / 1.2), 0.0),  # 2.7
        "PD": (8.0, 0.0, 8.0 * 2.0 / 8),  # 2.0
        "PID": (6.0, 6.0 / 1.0, 6.0 * 0.25),  # 6.0, 1.5
    }
    assert set(zn) == set(expected)
    for kind, (kp, ki, kd) in expected.items():
        np.testing.assert_allclose([zn[kind].kp, zn[kind].ki, zn[kind].kd], [kp, ki, kd],
                                   rtol=1e-12, err_msg=kind)
    np.testing.assert_allclose(zn["PI"].ki, 2.7)
    np.testing.assert_allclose([zn["PI"].ti_s, zn["PID"].ti_s, zn["PID"].td_s],
                               [2.0 / 1.2, 1.0, 0.25])
    assert math.isinf(zn["P"].ti_s) and zn["P"].td_s == 0.0
    assert zn["P"].to_dict()["ti_s"] is None
    with pytest.raises(ValueError):
        ziegler_nichols_classic(0.0, 1.0)
    with pytest.raises(ValueError):
        ziegler_nichols_classic(1.0, math.nan)


def test_the_thesis_table_uses_the_critical_gain_where_the_classic_rule_uses_kp():
    K, P, dt = 10.0, 2.0, 0.1
    classic = ziegler_nichols_classic(K, P)
    thesis = thesis_table_4_3(K, P, dt)
    for kind in ("P", "PI", "PD", "PID"):
        assert thesis[kind].kp == classic[kind].kp
    # Thesis: PI Ki = 1.2 K dt / P (discrete, per sample) = 1.2 K / P per second = K / Ti.
    np.testing.assert_allclose(thesis["PI"].ki, 1.2 * K / P)
    np.testing.assert_allclose(thesis["PI"].ki, classic["PI"].ki / 0.45)
    np.testing.assert_allclose(thesis["PD"].kd, K * P / 8)
    np.testing.assert_allclose(thesis["PD"].kd, classic["PD"].kd / 0.8)
    np.testing.assert_allclose(thesis["PID"].ki, classic["PID"].ki / 0.6)
    np.testing.assert_allclose(thesis["PID"].kd, classic["PID"].kd / 0.6)
    # ... and it is what follower.control.pid.ziegler_nichols returns.
    np.testing.assert_allclose([thesis["PID"].kp, thesis["PID"].ki, thesis["PID"].kd],
                               ziegler_nichols("PID", K, P, dt))
