"""The sensor models' statistics and the passive observer: convergence without noise, bounded error with it,
prediction through dropouts, and the settings' one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asvdock.model.geometry import wrap_angle
from asvdock.model.sensing import OBSERVER_BANDWIDTH, Navigation, Sensing, observer_gains, sensing_from
from asvdock.model.vessel import euler_step, load_vessel, thrust
from asvdock.util.config import ConfigError

VESSEL = load_vessel()
H = VESSEL.time_step


def sensors_only(sensing: Sensing, n: int, steps: int, seed: int = 0) -> dict[str, np.ndarray]:
    """The sensors of n vessels held at the origin, heading 0, over ``steps`` steps."""
    nav = Navigation(sensing, VESSEL, n)
    eta = np.zeros((n, 3))
    nav.reset(np.random.default_rng(seed), np.arange(n), eta, np.zeros((n, 3)))
    rows = {"measured": [], "bias": [], "dropout": []}
    for _ in range(steps):
        nav.step(np.tile(VESSEL.action_mean, (n, 1)), eta)
        rows["measured"].append(nav.measured.copy())
        rows["bias"].append(nav.gnss_bias.copy())
        rows["dropout"].append(nav.dropout.copy())
    return {key: np.array(value) for key, value in rows.items()}


def test_gnss_white_noise_has_zero_mean_and_its_sigma():
    rows = sensors_only(Sensing(gnss_sigma_m=0.8), n=400, steps=100)
    position = rows["measured"][..., :2]
    assert abs(position.mean()) < 0.01
    assert position.std() == pytest.approx(0.8, rel=0.01)
    assert np.all(rows["measured"][..., 2] == 0.0)  # no heading error asked for


def test_gnss_bias_is_gauss_markov_with_its_sigma_and_time_constant():
    rows = sensors_only(Sensing(gnss_bias_sigma_m=1.5, gnss_bias_time_constant_s=20.0), n=2000, steps=60)
    bias = rows["bias"][..., 0]  # (steps, n), stationary from the reset on
    assert bias.std() == pytest.approx(1.5, rel=0.03)
    assert abs(bias.mean()) < 0.05
    lag = 20  # steps of 1 s: one time constant
    correlation = np.mean(bias[lag:] * bias[:-lag]) / bias.var()
    assert correlation == pytest.approx(math.exp(-1.0), abs=0.03)
    assert np.array_equal(rows["measured"][..., 0], rows["bias"][..., 0])  # the fix is truth + bias


def test_dropouts_come_at_their_rate_last_their_mean_and_hold_the_last_fix():
    p, duration = 0.02, 8.0
    rows = sensors_only(
        Sensing(gnss_sigma_m=1.0, gnss_dropout_probability=p, gnss_dropout_duration_s=duration), 500, 400
    )
    dropout = rows["dropout"]
    q = H / duration
    assert dropout.mean() == pytest.approx(p / (p + q), rel=0.05)  # the chain's stationary share
    starts = (dropout[1:] & ~dropout[:-1]).sum()
    assert dropout[1:].sum() / starts == pytest.approx(duration, rel=0.06)  # mean length in steps of 1 s
    position = rows["measured"][..., :2]
    held = dropout[1:]
    assert np.array_equal(position[1:][held], position[:-1][held])  # a lost fix holds the last one
    assert not np.any(np.all(position[1:] == position[:-1], axis=-1)[~held])  # a fresh fix is new


def test_heading_noise_and_offset_are_in_degrees_per_episode():
    rows = sensors_only(Sensing(heading_sigma_deg=2.0), n=400, steps=100)
    assert np.degrees(rows["measured"][..., 2].std()) == pytest.approx(2.0, rel=0.01)
    offset = sensors_only(Sensing(heading_bias_sigma_deg=3.0), n=4000, steps=3)["measured"][..., 2]
    assert np.all(offset[0] == offset[-1])  # one offset per episode
    assert np.degrees(offset[0].std()) == pytest.approx(3.0, rel=0.04)


def test_a_partial_reset_draws_the_offsets_then_the_first_fix_and_starts_the_estimate_on_it():
    n, indices = 5, np.array([4, 1, 2])
    sensing = Sensing(gnss_sigma_m=0.5, gnss_bias_sigma_m=0.3, heading_sigma_deg=1.0, heading_bias_sigma_deg=2.0)
    nav = Navigation(sensing, VESSEL, n)
    nav.reset(np.random.default_rng(0), np.arange(n), np.zeros((n, 3)), np.zeros((n, 3)))
    nav.step(np.tile(VESSEL.action_mean, (n, 1)), np.ones((n, 3)))
    before = {name: getattr(nav, name).copy() for name in ("gnss_bias", "measured", "eta_hat", "nu_hat", "bias_hat")}
    rng = np.random.default_rng(1)
    eta = np.column_stack([rng.uniform(-5.0, 5.0, (3, 2)), [3.1, -3.1, 0.5]])
    nu = rng.normal(0.0, 1.0, (3, 3))
    nav.reset(np.random.default_rng(2), indices, eta, nu)
    draw = np.random.default_rng(2).standard_normal
    bias, offset = 0.3 * draw((3, 2)), math.radians(2.0) * draw(3)
    fix_noise, heading_noise = 0.5 * draw((3, 2)), math.radians(1.0) * draw(3)
    fix = np.column_stack([eta[:, :2] + (bias + fix_noise), wrap_angle(eta[:, 2] + offset + heading_noise)])
    np.testing.assert_array_equal(nav.gnss_bias[indices], bias)
    np.testing.assert_array_equal(nav.heading_bias[indices], offset)
    np.testing.assert_array_equal(nav.measured[indices], fix)
    np.testing.assert_array_equal(nav.eta_hat[indices], fix)
    np.testing.assert_array_equal(nav.nu_hat[indices], nu)
    assert not nav.bias_hat[indices].any() and not nav.dropout[indices].any()
    for name, value in before.items():  # the other vessels untouched
        np.testing.assert_array_equal(getattr(nav, name)[[0, 3]], value[[0, 3]], err_msg=name)


def test_the_estimate_error_is_taken_from_the_measured_truth_into_a_new_array_each_step():
    n = 64
    rng = np.random.default_rng(3)
    eta = np.column_stack([rng.uniform(-5.0, 5.0, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    nav = Navigation(Sensing(gnss_sigma_m=0.5, heading_sigma_deg=5.0), VESSEL, n)
    nav.reset(rng, np.arange(n), eta, np.zeros((n, 3)))
    action = np.tile(VESSEL.action_mean, (n, 1))
    nav.step(action, eta)
    first = nav.error
    nav.step(action, eta)
    assert nav.error is not first and not np.array_equal(nav.error, first)
    np.testing.assert_array_equal(nav.error[0], np.hypot(*(nav.eta_hat[:, :2] - eta[:, :2]).T))
    np.testing.assert_array_equal(nav.error[1], wrap_angle(nav.eta_hat[:, 2] - eta[:, 2]))


def test_the_gains_place_the_triple_pole():
    k1, k2, k3 = observer_gains(0.02, 0.1, 1000.0)
    a, c = 0.02, 1e-3
    system = np.array([[-k1, 1.0, 0.0], [-k3, -a, 1.0], [-k2, 0.0, -c]])
    assert np.allclose(np.linalg.eigvals(system), -0.1, atol=1e-3)


def observed_run(sensing: Sensing, steps: int, offset=(0.0,) * 6, n: int = 64, seed: int = 0) -> dict[str, np.ndarray]:
    """n vessels under piecewise-constant random thrust in open water with the observer started ``offset``
    ([x, y, psi, u, v, r]) off the truth; per step the position [m], heading [rad] and speed [m/s] errors."""
    rng = np.random.default_rng(seed)
    eta, nu = np.zeros((n, 3)), np.zeros((n, 3))
    nu[:, 0] = 1.0
    nav = Navigation(sensing, VESSEL, n)
    nav.reset(rng, np.arange(n), eta, nu)
    nav.eta_hat += offset[:3]
    nav.nu_hat += offset[3:]
    errors = {"position": [], "heading": [], "velocity": []}
    for step in range(steps):
        if step % 50 == 0:
            action = VESSEL.action_mean + VESSEL.action_scale * rng.uniform(-0.5, 0.5, (n, 5))
        eta, nu = euler_step(VESSEL, eta, nu, thrust(VESSEL, action))
        nav.step(action, eta)
        errors["position"].append(np.hypot(*(nav.eta_hat[:, :2] - eta[:, :2]).T))
        errors["heading"].append(np.abs(wrap_angle(nav.eta_hat[:, 2] - eta[:, 2])))
        errors["velocity"].append(np.hypot(*(nav.nu_hat[:, :2] - nu[:, :2]).T))
    return {key: np.array(value) for key, value in errors.items()}


def test_the_observer_converges_from_a_wrong_estimate_without_noise():
    errors = observed_run(Sensing(), 120, offset=(10.0, -8.0, 0.2, 0.5, -0.3, 0.01))
    assert errors["position"][0].max() > 5.0
    settle = int(9 / min(OBSERVER_BANDWIDTH))  # 90 s: nine time constants of the slowest pole
    assert errors["position"][settle:].max() < 0.02
    assert errors["velocity"][settle:].max() < 0.005
    assert errors["heading"][settle:].max() < 1e-4


def test_the_observer_error_stays_bounded_under_noise():
    """GNSS 0.5 m and heading 0.5 deg: after 100 s the mean position error stays under 0.4 m (below the
    fixes' own 0.63 m), its 99th percentile under 1 m, the speed error under 0.04 m/s and heading under 0.4 deg."""
    errors = observed_run(Sensing(gnss_sigma_m=0.5, heading_sigma_deg=0.5), 500)
    steady = {key: value[100:] for key, value in errors.items()}
    assert steady["position"].mean(axis=1).max() < 0.4
    assert np.percentile(steady["position"], 99) < 1.0
    assert steady["velocity"].mean(axis=1).max() < 0.04
    assert np.degrees(steady["heading"].mean(axis=1).max()) < 0.4


def test_the_observer_predicts_through_a_dropout():
    """Every fix lost from the first step on: the observer ignores the held fix and predicts; the model being
    exact, a right estimate stays right (and a wrong one is not corrected)."""
    lost = Sensing(gnss_dropout_probability=1.0, gnss_dropout_duration_s=1e6)
    assert observed_run(lost, 200)["position"].max() < 1e-9
    assert observed_run(lost, 200, offset=(5.0, 0.0, 0.0, 0.0, 0.0, 0.0))["position"][-1].min() > 4.0


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"gnss_sigma_m": -1.0}, "sensing: gnss_sigma_m: must be at least 0.0, got -1.0"),
        ({"gnss_sigma_m": float("nan")}, "sensing: gnss_sigma_m: must be a finite number"),
        ({"gnss_dropout_probability": 1.5}, "sensing: gnss_dropout_probability: must be at most 1.0, got 1.5"),
        ({"gnss_bias_time_constant_s": 0.0}, "sensing: gnss_bias_time_constant_s: must be more than 0.0"),
        ({"heading_sigma_deg": 90.0}, "sensing: heading_sigma_deg: must be at most 45.0, got 90.0"),
        ({"gnss_sigma": 1.0}, "sensing: gnss_sigma: unknown field; did you mean 'gnss_sigma_m'?"),
        ({"gnss_sigma_m": True}, "sensing: gnss_sigma_m: must be a number"),
    ],
)
def test_bad_settings_are_one_line_errors(table, message):
    with pytest.raises(ConfigError) as error:
        sensing_from(table)
    assert str(error.value).startswith(message) and "\n" not in str(error.value)


def test_settings_are_off_by_default():
    assert not Sensing().active and not Sensing(gnss_bias_time_constant_s=50.0).active
    assert Sensing(gnss_dropout_probability=0.1).active and sensing_from({"heading_sigma_deg": 1}).active
    assert sensing_from(None) is None
