"""Episode metrics (annav_gym.metrics) against hand-computed series.

Conventions under test (see docs/metrics.md): row 0 is the reset info, rows 1..N the
steps, sample k is at t = k dt; integrals are sum_{k=1..N} x_k dt; RMS/max of the pose
errors and the settling time count row 0 as well, everything else only rows 1..N.
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import annav_gym  # noqa: F401
from annav_gym.metrics import (
    FB_RECOVERY_BAND,
    METRIC_INFO,
    NAVIGATION_ONLY,
    RECOVERY_HOLD_S,
    SETTLING_BAND_M,
    EpisodeRecorder,
    MetricInfo,
    recovery_time,
    settling_time,
)

DT = 0.02
V_MAX = 12.0
OPTIONAL = {"fb_share", "fb_share_last_half", "rms_eta_c_err", "recovery_time_s",
            "fb_recovery_time_s"}  # fmt: skip
FROM_ROLLOUT = {"episode_return", "solver_failures", "fallback_steps"}  # given by the rollout
approx = pytest.approx


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def make_info(
    pose=(0.0, 0.0, 0.0),
    ref=(0.0, 0.0, 0.0),
    eta=(0.0, 0.0),
    eta_r=(0.0, 0.0),
    u=(0.0, 0.0),
    slip=(0.0, 0.0, 0.0),
    energy=0.0,
    lost=False,
    collided=False,
):
    """An info dict like TrackingEnv._info; e_p in the robot frame, as the task kernel."""
    x, y, th = pose
    dx, dy = ref[0] - x, ref[1] - y
    c, s = math.cos(th), math.sin(th)
    e_p = [c * dx + s * dy, -s * dx + c * dy, wrap(ref[2] - th)]
    return {
        "pose": np.array(pose, float),
        "reference_pose": np.array(ref, float),
        "e_p": np.array(e_p),
        "eta": np.array(eta, float),
        "eta_r": np.array(eta_r, float),
        "applied_voltage_v": np.array(u, float),
        "wheel_slip_mps": np.array(slip, float),
        "electrical_energy_j": energy,
        "lost": lost,
        "collided": collided,
    }


def err_info(err, **kw):
    """Position error ``err`` [m]: robot at the origin, reference at (err, 0)."""
    return make_info(ref=(err, 0.0, 0.0), **kw)


def run(infos, dt=DT, change_times_s=(), agent=()):
    rec = EpisodeRecorder(dt, V_MAX, change_times_s)
    for info in infos:
        rec.add(info)
    for kw in agent:
        rec.add_agent(**kw)
    return rec.metrics()


def from_errors(errs, **kw):
    return run([err_info(e) for e in errs], **kw)


# ------------------------------------------------------------------ pose errors
def test_constant_error():
    # N = 100 steps, T = 100 * 0.02 = 2 s; every row (0..100): robot at the origin with
    # heading 0, reference at (0.06, 0.08) heading 0.2 -> e_p = (0.06, 0.08, 0.2),
    # |e| = sqrt(0.0036 + 0.0064) = 0.1 m
    n = 100
    m = run([make_info(ref=(0.06, 0.08, 0.2)) for _ in range(n + 1)])
    assert m["rms_pos_err_m"] == approx(0.1)
    assert m["iae_pos_err_m_s"] == approx(0.1 * 2.0)  # 0.1 m * T
    assert m["max_pos_err_m"] == approx(0.1)
    assert m["final_pos_err_m"] == approx(0.1)
    assert m["rms_heading_err_rad"] == approx(0.2)
    assert m["iae_heading_err_rad_s"] == approx(0.2 * 2.0)
    assert m["max_heading_err_rad"] == approx(0.2)
    # along^2 + cross^2 = |d|^2 row by row (a rotation), so the RMS add in quadrature
    assert m["rms_along_track_err_m"] ** 2 + m["rms_cross_track_err_m"] ** 2 == approx(0.01)
    # d = (-0.06, -0.08) in the reference frame rotated by 0.2 rad
    c, s = math.cos(0.2), math.sin(0.2)
    assert m["rms_along_track_err_m"] == approx(abs(-0.06 * c - 0.08 * s))
    assert m["rms_cross_track_err_m"] == approx(abs(0.06 * s - 0.08 * c))
    # 0.1 > band at every sample: never settled -> episode length
    assert m["episode_length_s"] == approx(2.0)
    assert m["settling_time_s"] == approx(2.0)
    assert m["settled"] == 0.0


def test_iae_skips_the_reset_row_rms_and_max_include_it():
    # rows: 0.4 (reset), then 0.1, 0.1, 0.1 (N = 3)
    m = from_errors([0.4, 0.1, 0.1, 0.1])
    assert m["iae_pos_err_m_s"] == approx(3 * 0.1 * DT)  # rectangle over k = 1..3
    assert m["rms_pos_err_m"] == approx(math.sqrt((0.16 + 3 * 0.01) / 4))  # 4 samples
    assert m["max_pos_err_m"] == approx(0.4)
    assert m["final_pos_err_m"] == approx(0.1)
    assert m["episode_length_s"] == approx(3 * DT)


def test_heading_error_is_wrapped():
    # reference heading pi - 0.1, robot -pi + 0.1: wrapped error -0.2, not 2 pi - 0.2
    info = make_info(pose=(0, 0, -math.pi + 0.1), ref=(0, 0, math.pi - 0.1))
    m = run([info, info])
    assert m["max_heading_err_rad"] == approx(0.2)
    assert m["rms_heading_err_rad"] == approx(0.2)


R2 = math.sqrt(0.5)


@pytest.mark.parametrize(
    ("theta_r", "offset", "along", "cross"),
    [
        (0.0, (0.3, 0.0), 0.3, 0.0),  # ahead of the reference on its heading
        (0.0, (0.0, 0.3), 0.0, 0.3),  # purely normal (to the left)
        (0.0, (-0.3, 0.0), 0.3, 0.0),  # behind: RMS loses the sign
        (math.pi / 2, (0.0, 0.3), 0.3, 0.0),  # heading +y, displaced along +y
        (math.pi / 2, (0.3, 0.0), 0.0, 0.3),  # heading +y, displaced along +x: normal
        (math.pi / 4, (0.3, 0.0), 0.3 * R2, 0.3 * R2),  # 45 deg: half each
        (math.pi / 4, (0.3 * R2, 0.3 * R2), 0.3, 0.0),
    ],
)
def test_along_cross_decomposition(theta_r, offset, along, cross):
    ref = (1.0, 2.0, theta_r)
    # the robot's own heading must not matter for the decomposition
    pose = (1.0 + offset[0], 2.0 + offset[1], 0.7)
    m = run([make_info(pose=pose, ref=ref)] * 3)
    assert m["rms_along_track_err_m"] == approx(along, abs=1e-12)
    assert m["rms_cross_track_err_m"] == approx(cross, abs=1e-12)
    assert m["rms_pos_err_m"] == approx(0.3)


# ------------------------------------------------------------------ ramp / step
def test_ramp_error():
    # e_k = 0.02 (25 - k), k = 0..25: 0.5 m at reset down to 0 (N = 25)
    n = 25
    errs = [0.02 * (n - k) for k in range(n + 1)]
    m = from_errors(errs)
    # sum e_k^2 = 0.0004 * sum_{j=0..25} j^2 = 0.0004 * 25*26*51/6 = 2.21 over 26 samples
    # -> mean 0.085; in general a^2 (2N + 1) / (6N) = 0.25 * 51 / 150 = 0.085
    assert m["rms_pos_err_m"] == approx(math.sqrt(0.085))
    assert m["rms_pos_err_m"] == approx(0.5 * math.sqrt((2 * n + 1) / (6 * n)))
    # IAE = dt * sum_{k=1..25} 0.02 (25 - k) = dt * 0.02 * (0 + ... + 24) = dt * 6
    assert m["iae_pos_err_m_s"] == approx(6 * DT)
    assert m["max_pos_err_m"] == approx(0.5)
    assert m["final_pos_err_m"] == approx(0.0, abs=1e-15)
    # e_22 = 0.06 > 0.05, e_23 = 0.04 and all later ones inside -> t = 23 dt = 0.46 s
    assert m["settling_time_s"] == approx(23 * DT)
    assert settling_time(np.array(errs), DT) == approx(23 * DT)
    # only 25 - 23 = 2 samples in the band at the end: < 1 s, not "settled"
    assert m["settled"] == 0.0
    # the same ramp followed by 60 zero samples: 85 - 23 = 62 samples >= 50 (1 s) in band
    m = from_errors(errs + [0.0] * 60)
    assert m["settling_time_s"] == approx(23 * DT)
    assert m["settled"] == 1.0


def test_step_error_settling_convention():
    # 0.2 m at rows 0..249 (t < 5 s), 0.01 m at rows 250..500 (t = 5 .. 10 s)
    errs = [0.2] * 250 + [0.01] * 251
    m = from_errors(errs)
    assert m["episode_length_s"] == approx(10.0)
    # the settling time is the time of the FIRST in-band sample of the final in-band run
    # (last outside sample 249 at 4.98 s, + dt), here exactly 5 s
    assert m["settling_time_s"] == approx(5.0)
    assert settling_time(np.array(errs), DT) == approx(5.0)
    assert m["settled"] == 1.0


def test_settling_band_is_inclusive_and_never_is_the_series_length():
    assert settling_time(np.array([1.0, 0.25, 0.25]), 0.5, band=0.25) == 0.5
    assert settling_time(np.array([0.0, 0.0]), 0.5) == 0.0
    assert settling_time(np.array([0.0, 1.0, 0.0, 1.0]), 0.5) == 1.5  # len - 1 samples
    assert settling_time(np.array([0.0, 0.0, 0.0, 0.0]), 0.5) == 0.0
    above = SETTLING_BAND_M * (1 + 1e-9)
    assert settling_time(np.array([above, SETTLING_BAND_M]), 1.0) == 1.0


def test_never_settles():
    # growing error, always above the band: settling = episode length, not settled
    m = from_errors([0.06 + 0.001 * k for k in range(201)])
    assert m["settling_time_s"] == approx(m["episode_length_s"])
    assert m["settling_time_s"] == approx(200 * DT)
    assert m["settled"] == 0.0
    # in the band all along except the very last sample: same result
    m = from_errors([0.0] * 200 + [0.2])
    assert m["settling_time_s"] == approx(200 * DT)
    assert m["settled"] == 0.0


def test_settled_needs_one_second_in_band_without_round_off():
    # N = 60 steps, out of the band at rows 0..9, inside from row 10: settling 0.2 s,
    # 60 - 10 = 50 samples = exactly 1 s in band -> settled (0.2 <= 1.2 - 1.0 fails in floats)
    hold = round(RECOVERY_HOLD_S / DT)
    assert hold == 50
    m = from_errors([0.3] * 10 + [0.0] * 51)
    assert m["settling_time_s"] == approx(0.2)
    assert m["settled"] == 1.0
    # one sample less in the band -> not settled
    m = from_errors([0.3] * 11 + [0.0] * 50)
    assert m["settling_time_s"] == approx(0.22)
    assert m["settled"] == 0.0


def test_always_in_band():
    m = from_errors([0.01] * 101)
    assert m["settling_time_s"] == 0.0
    assert m["settled"] == 1.0


# ------------------------------------------------------------------ recovery time
def _recovery_series(n=1000, base=0.01):
    return np.full(n + 1, base)  # rows 0..1000, t = 0..20 s


def test_recovery_after_a_step_disturbance():
    # change at t = 10 s -> k0 = 500. Pre-window rows 400..499 all 0.01: RMS 0.01, band
    # max(0.05, 1.5 * 0.01) = 0.05. Error 0.3 on rows 500..599 (t in [10, 12)), 0.01
    # after: the first 50-sample (1 s) in-band run starts at row 600 -> (600 - 500) dt = 2 s
    err = _recovery_series()
    err[500:600] = 0.3
    assert recovery_time(err, DT, 10.0) == approx(2.0)
    m = from_errors(err, change_times_s=(10.0,))
    assert m["recovery_time_s"] == approx(2.0)
    # the earliest change is the one used
    m = from_errors(err, change_times_s=(15.0, 10.0))
    assert m["recovery_time_s"] == approx(2.0)
    # as in the env, the change acts from the step after t_change: rows 501..600 out.
    # Row 500 is inside but the run of 1 breaks at 501; the run starts at row 601 -> 2.02 s
    err = _recovery_series()
    err[501:601] = 0.3
    assert recovery_time(err, DT, 10.0) == approx(2.02)


def test_recovery_hold_must_be_contiguous():
    # out on rows 500..599, in on 600..624 (0.5 s < hold), out on 625..649, in from 650:
    # recovery = (650 - 500) dt = 3 s
    err = _recovery_series()
    err[500:600] = 0.3
    err[625:650] = 0.3
    assert recovery_time(err, DT, 10.0) == approx(3.0)
    # hold_s = 0.5 s (25 samples): the run at 600..624 is long enough -> 2 s
    assert recovery_time(err, DT, 10.0, hold_s=0.5) == approx(2.0)


def test_recovery_band_scales_with_the_error_before_the_change():
    # pre-window 0.1 m -> band max(0.05, 1.5 * 0.1) = 0.15; 0.2 m for 1 s then 0.12 m
    err = _recovery_series(base=0.1)
    err[500:] = 0.12
    err[500:550] = 0.2
    assert recovery_time(err, DT, 10.0) == approx(1.0)
    # with a fixed 0.05 band (pre-window of zeros) 0.12 never recovers
    err[:500] = 0.0
    assert recovery_time(err, DT, 10.0) == approx(10.0)


def test_recovery_never_and_change_after_the_end():
    # 0.3 from t = 10 s to the end (t = 20 s): never -> time left = 20 - 10 = 10 s
    err = _recovery_series()
    err[500:] = 0.3
    assert recovery_time(err, DT, 10.0) == approx(10.0)
    m = from_errors(err, change_times_s=(10.0,))
    assert m["recovery_time_s"] == approx(m["episode_length_s"] - 10.0)
    # a change scheduled after the episode's end
    assert recovery_time(err, DT, 30.0) == 0.0
    # a change at t = 0: no pre-window, fixed band
    err = _recovery_series()
    err[:50] = 0.3
    assert recovery_time(err, DT, 0.0) == approx(1.0)


# ------------------------------------------------------------------ actuation
def test_alternating_full_voltage():
    # reset row U = [0, 0]; steps k = 1..10: odd k -> [12, 12], even k -> [0, 0]
    n = 10
    infos = [make_info(energy=99.0)]  # stale energy of a previous episode: ignored
    infos += [make_info(u=(12.0, 12.0) if k % 2 else (0.0, 0.0), energy=1.5) for k in range(1, 11)]
    m = run(infos)
    # 5 steps at 12 V on both wheels: (144 + 144) * 5 * 0.02 = 28.8 V^2 s
    assert m["control_effort_v2s"] == approx(28.8)
    assert m["saturation_share"] == approx(0.5)  # 5 of 10 steps
    # |U_k - U_(k-1)| = 12 on both wheels for all 10 differences (0 -> 12 -> 0 ...)
    assert m["action_rate_v_per_s"] == approx(12.0 / DT)  # 600 V/s
    assert m["electrical_energy_j"] == approx(1.5 * n)  # steps only
    assert m["episode_length_s"] == approx(n * DT)


def test_action_rate_and_effort_on_an_irregular_sequence():
    # U rows: [0, 0] (reset), [1, 2], [4, 2], [4, -2]
    # |dU| = [1, 2], [3, 0], [0, 4] -> mean (1 + 2 + 3 + 0 + 0 + 4) / 6 = 10/6 V per step
    # effort = (1 + 4 + 16 + 4 + 16 + 4) dt = 45 dt
    us = [(0, 0), (1, 2), (4, 2), (4, -2)]
    m = run([make_info(u=u) for u in us])
    assert m["action_rate_v_per_s"] == approx(10 / 6 / DT)
    assert m["control_effort_v2s"] == approx(45 * DT)
    assert m["saturation_share"] == 0.0


def test_saturation_share_either_wheel_either_sign():
    # steps: [-12, 3] sat, [11.9, 11.9] not, [12, -12] sat, [0, 0] not -> 2 / 4
    us = [(12, 12), (-12, 3), (11.9, 11.9), (12, -12), (0, 0)]  # reset row not counted
    assert run([make_info(u=u) for u in us])["saturation_share"] == approx(0.5)
    assert run([make_info(u=(12, 12)), make_info()])["saturation_share"] == 0.0


def test_velocity_and_slip_errors_use_the_steps_only():
    reset = make_info(eta=(0, 0), eta_r=(5, 5), slip=(1, 1, 1))
    step = make_info(eta=(0.4, 0.5), eta_r=(0.5, 0.2), slip=(0.03, -0.04, 0.05))
    m = run([reset] + [step] * 5)
    assert m["rms_v_err_mps"] == approx(0.1)  # 0.5 - 0.4
    assert m["rms_w_err_radps"] == approx(0.3)  # |0.2 - 0.5|
    assert m["rms_eta_err"] == approx(math.sqrt(0.01 + 0.09))
    assert m["rms_slip_long_mps"] == approx(math.sqrt((0.03**2 + 0.04**2) / 2))  # 0.03536
    assert m["rms_slip_lat_mps"] == approx(0.05)


# ------------------------------------------------------------------ flags / agent
@pytest.mark.parametrize(
    ("flags", "success"),
    [
        ({}, 1.0),
        ({"lost": True}, 0.0),
        ({"collided": True}, 0.0),
        ({"lost": True, "collided": True}, 0.0),
    ],
)
def test_success_flag(flags, success):
    # the flag is set at one middle step only and cleared afterwards: still a failure
    infos = [make_info() for _ in range(5)] + [make_info(**flags)] + [make_info()] * 4
    assert run(infos)["success"] == success


def test_fb_share():
    # |u| = |[3, 4]| = 5; |u_fb| = 1, 2, 3, 4 -> shares 0.2, 0.4, 0.6, 0.8
    agent = [{"u_fb": np.array([0.0, j]), "u": np.array([3.0, 4.0])} for j in (1, 2, 3, 4)]
    m = run([make_info()] * 5, agent=agent)
    assert m["fb_share"] == approx(0.5)
    assert m["fb_share_last_half"] == approx(0.7)  # shares[2:]
    # odd count: 0.2, 0.4, 0.6 -> mean 0.4, last half = shares[1:] -> 0.5
    m = run([make_info()] * 4, agent=agent[:3])
    assert m["fb_share"] == approx(0.4)
    assert m["fb_share_last_half"] == approx(0.5)
    # zero command and zero feedback -> 0, not NaN
    m = run([make_info()] * 2, agent=[{"u_fb": np.zeros(2), "u": np.zeros(2)}])
    assert m["fb_share"] == 0.0
    # u_fb without u: nothing recorded
    assert "fb_share" not in run([make_info()] * 2, agent=[{"u_fb": np.ones(2)}])


def test_rms_eta_c_err_pairs_each_command_with_the_next_row():
    # eta at rows k = 1..4: (0.1 k, 0); eta_c issued before step j + 1 (j = 0..3):
    # (0.1 (j + 1) + 0.03, 0.04) -> ||eta_c - eta_(j+1)|| = 0.05 every step
    infos = [make_info(eta=(0.1 * k, 0.0)) for k in range(5)]
    agent = [{"eta_c": np.array([0.1 * (j + 1) + 0.03, 0.04])} for j in range(4)]
    m = run(infos, agent=agent)
    assert m["rms_eta_c_err"] == approx(0.05)
    # commands recorded beyond the last step are ignored, fewer than N use their rows
    assert run(infos, agent=agent + agent[:1])["rms_eta_c_err"] == approx(0.05)
    assert run(infos, agent=agent[:2])["rms_eta_c_err"] == approx(0.05)
    assert "fb_share" not in m


def test_recorder_copies_reused_buffers():
    buf = make_info(ref=(0.1, 0.0, 0.0))
    rec = EpisodeRecorder(DT, V_MAX)
    rec.add(buf)
    buf["e_p"][:] = (0.3, 0.0, 0.0)  # a wrapper reusing its arrays in place
    buf["reference_pose"][:] = (0.3, 0.0, 0.0)
    rec.add(buf)
    m = rec.metrics()
    assert m["max_pos_err_m"] == approx(0.3)
    assert m["rms_pos_err_m"] == approx(math.sqrt((0.01 + 0.09) / 2))


# ------------------------------------------------------------------ validation / keys
@pytest.mark.parametrize("dt", [0.0, -0.02, math.nan, math.inf])
def test_invalid_dt(dt):
    with pytest.raises(ValueError, match="control_dt"):
        EpisodeRecorder(dt, V_MAX)


@pytest.mark.parametrize("v_max", [0.0, -12.0, math.nan, math.inf])
def test_invalid_v_max(v_max):
    with pytest.raises(ValueError, match="v_max"):
        EpisodeRecorder(DT, v_max)


def test_metrics_needs_a_step():
    rec = EpisodeRecorder(DT, V_MAX)
    with pytest.raises(ValueError):
        rec.metrics()
    rec.add(make_info())
    with pytest.raises(ValueError, match="at least one step"):
        rec.metrics()
    rec.add(make_info())
    assert rec.metrics()["episode_length_s"] == approx(DT)


def test_keys_and_metric_info():
    m = run([make_info()] * 3)
    assert set(m) == set(METRIC_INFO) - OPTIONAL - FROM_ROLLOUT - set(NAVIGATION_ONLY)
    assert all(isinstance(v, float) for v in m.values())
    agent = [{"eta_c": np.zeros(2), "u_fb": 0.5 * np.ones(2), "u": np.ones(2)}] * 2
    full = run([make_info()] * 3, change_times_s=(0.02,), agent=agent)
    assert set(full) == set(METRIC_INFO) - FROM_ROLLOUT - set(NAVIGATION_ONLY)
    for name, info in METRIC_INFO.items():
        assert isinstance(info, MetricInfo) and info.unit and info.description, name
    higher = {k for k, v in METRIC_INFO.items() if not v.lower_is_better}
    assert higher == {"settled", "success", "episode_length_s", "episode_return", "spl",
                      "min_clearance_m"}  # fmt: skip


def test_rewards_sum_to_the_episode_return_and_agent_figures_join_the_metrics():
    rec = EpisodeRecorder(DT, V_MAX)
    rec.add(make_info())
    for r in (0.5, 0.25, 1.0):
        rec.add(make_info(), reward=r)
    rec.agent_metrics = {"solver_failures": 2.0}
    m = rec.metrics()
    assert m["episode_return"] == 1.75 and m["solver_failures"] == 2.0


# ------------------------------------------------------------------ end to end
def _episode(env, steps=200, agent=False, change_times_s=()):
    base = env.unwrapped
    rec = EpisodeRecorder(base.control_dt, base.v_max, change_times_s)
    _, info = env.reset(seed=0)
    rec.add(info)
    action = np.array([5.0, 6.0], dtype=np.float32)
    energy, n, terminated = 0.0, 0, False
    for _ in range(steps):
        if agent:
            rec.add_agent(eta_c=info["eta_r"], u_fb=0.1 * action, u=action)
        _, _, terminated, truncated, info = env.step(action)
        rec.add(info, terminated=terminated)
        energy += info["electrical_energy_j"]
        n += 1
        if terminated or truncated:
            break
    return rec.metrics(), energy, n, terminated


def test_end_to_end_smoke():
    env = gym.make("annav/Tracking-v0")
    try:
        dt = env.unwrapped.control_dt
        m, energy, n, terminated = _episode(env)
        assert set(m) == set(METRIC_INFO) - OPTIONAL - FROM_ROLLOUT - set(NAVIGATION_ONLY)
        assert all(math.isfinite(v) for v in m.values())
        t = n * dt
        assert m["episode_length_s"] == approx(t)
        assert 0 < n <= 200
        assert 0 <= m["rms_pos_err_m"] <= m["max_pos_err_m"] < 2.0
        assert 0 <= m["final_pos_err_m"] <= m["max_pos_err_m"]
        assert 0 <= m["iae_pos_err_m_s"] <= m["max_pos_err_m"] * t + 1e-12
        assert 0 <= m["rms_heading_err_rad"] <= m["max_heading_err_rad"] <= math.pi
        assert m["rms_along_track_err_m"] ** 2 + m["rms_cross_track_err_m"] ** 2 == approx(
            m["rms_pos_err_m"] ** 2
        )
        assert 0 <= m["settling_time_s"] <= t
        assert m["settled"] in (0.0, 1.0)
        assert m["success"] == float(not terminated)
        # constant [5, 6] V from a standing start: exact actuation metrics
        assert m["control_effort_v2s"] == approx((25 + 36) * t)
        assert m["saturation_share"] == 0.0
        assert m["action_rate_v_per_s"] == approx((5 + 6) / 2 / n / dt)  # only 0 -> U
        assert m["electrical_energy_j"] == approx(energy)
        assert 0 < m["electrical_energy_j"] < 12 * 50 * t  # < V_max * 50 A * t, loosely
        assert 0 <= m["rms_slip_long_mps"] < 1.0 and 0 <= m["rms_slip_lat_mps"] < 1.0
        assert 0 <= m["rms_eta_err"] < 5.0
        # second episode on the same env: the reset info's stale energy is not counted
        m2, energy2, _, _ = _episode(env)
        assert m2["electrical_energy_j"] == approx(energy2)
        assert m2 == approx(m)
        # optional metrics appear when provided
        m3, _, _, _ = _episode(env, agent=True, change_times_s=(1.0,))
        assert set(m3) == set(METRIC_INFO) - FROM_ROLLOUT - set(NAVIGATION_ONLY)
        assert m3["fb_share"] == approx(0.1)
        assert 0 <= m3["rms_eta_c_err"] < 5.0
        assert 0 <= m3["recovery_time_s"] <= max(0.0, t - 1.0) + 1e-9
    finally:
        env.close()


def test_feedback_share_recovery_after_a_change():
    # 1001 rows, 1000 agent steps; change at 10 s -> k0 = 500. Share 0.004 before (band
    # max(0.01, 1.5 * 0.004) = 0.01), 0.2 on steps 500..524 (0.5 s), 0.008 after: the
    # first 1 s run inside starts at step 525 -> 25 dt = 0.5 s. The position never moves.
    assert FB_RECOVERY_BAND == 0.01
    share = np.full(1000, 0.004)
    share[500:525] = 0.2
    share[525:] = 0.008
    agent = [{"u_fb": np.array([s_k, 0.0]), "u": np.array([1.0, 0.0])} for s_k in share]
    m = from_errors(np.full(1001, 0.01), change_times_s=(10.0,), agent=agent)
    assert m["recovery_time_s"] == 0.0
    assert m["fb_recovery_time_s"] == approx(0.5)
    # a PID-only agent (U_fb = u) has share 1 throughout: nothing adapts, no metric
    pid = [{"u_fb": np.array([1.0, 2.0]), "u": np.array([1.0, 2.0])}] * 1000
    m = from_errors(np.full(1001, 0.01), change_times_s=(10.0,), agent=pid)
    assert "fb_recovery_time_s" not in m and m["fb_share"] == 1.0
    # without a scheduled change, or with an episode that ended before it: no metric
    assert "fb_recovery_time_s" not in from_errors(np.full(1001, 0.01), agent=agent)
    short = from_errors(np.full(101, 0.01), change_times_s=(10.0,), agent=agent[:100])
    assert "fb_recovery_time_s" not in short and short["recovery_time_s"] == 0.0
    # ... also when it ended less than the 2 s pre-window before the change (step 450)
    lost = from_errors(np.full(451, 0.01), change_times_s=(10.0,), agent=agent[:450])
    assert "fb_recovery_time_s" not in lost
