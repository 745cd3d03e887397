"""Batched resets, pushes as arrays, noise drawn ahead and shared references: the same
numbers as one robot at a time, in bounded memory."""

import dataclasses
import math

import numpy as np
import pytest

from annav_gym.envs import TrackingConfig
from annav_gym.envs.core import TrackingCore
from annav_gym.envs.episodes import EpisodeSource
from annav_gym.envs.events import PerturbationRuntime
from annav_gym.envs.reference import FIRST_CHUNK_ROWS, ReferenceTable
from annav_gym.envs.window import REFILL_ROWS, ReferenceWindow
from annav_gym.perturbations import Perturbations, Push, SensorNoise
from annav_gym.trajectories import RANDOM_FAMILIES, Line, as_array
from annav_gym.vector import TrackingVectorEnv

DT = 0.02


def _core(n, noise_block=1):
    cfg = TrackingConfig(randomize=True)
    core = TrackingCore(n, cfg.nominal, cfg.task, cfg.control_dt, cfg.physics_dt,
                        noise_block=noise_block)  # fmt: skip
    return core, EpisodeSource(cfg)


def _state(core, observe=True):
    return [core.world.chassis().copy(), core.world.wheel, core.world.prm, core.world.push,
            core.world.diag, core.task.table, core.task.const, core.task.step_index,
            core.events.noise_std, core.events.push_window, core.events.push_force,
            core.u_prev, core.u_applied, core.clipped_total,
            *([core.observe()] if observe else [])]  # fmt: skip


def test_batched_reset_equals_resetting_one_robot_at_a_time_bitwise():
    n, rows = 12, [0, 3, 4, 7, 11]
    one, episodes = _core(n)
    batch, _ = _core(n)
    for core in (one, batch):  # the same first episodes, then steps
        rngs = [np.random.default_rng(i) for i in range(n)]
        core.reset_robots(list(range(n)), [episodes.draw(r, None) for r in rngs], rngs)
        for k in range(30):
            core.step(np.full((n, 2), 3.0 + 0.1 * k))
            core.observe()
    draws_one = [np.random.default_rng(100 + i) for i in rows]
    draws_batch = [np.random.default_rng(100 + i) for i in rows]
    for i, rng in zip(rows, draws_one, strict=True):
        one.reset_robot(i, *episodes.draw(rng, None), rng)
    batch.reset_robots(rows, [episodes.draw(r, None) for r in draws_batch], draws_batch)
    for a, b in zip(_state(one), _state(batch), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(draws_one, draws_batch, strict=True):  # generators left alike
        assert a.bit_generator.state == b.bit_generator.state


def test_a_bad_trajectory_in_a_batch_changes_no_robot():
    core, episodes = _core(3)
    rngs = [np.random.default_rng(i) for i in range(3)]
    core.reset_robots([0, 1, 2], [episodes.draw(r, None) for r in rngs], rngs)
    before = [a.copy() for a in _state(core, observe=False)]

    class Backwards:
        def sample(self, t):
            ref = Line().sample(t)
            return dataclasses.replace(ref, v=-ref.v)

    good = episodes.draw(np.random.default_rng(5), None)
    with pytest.raises(ValueError, match="non-positive"):
        core.reset_robots([0, 2], [good, (Backwards(), good[1], good[2])], rngs[:2])
    for a, b in zip(before, _state(core, observe=False), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("block", [2, 7, 16])
def test_noise_drawn_ahead_is_the_noise_drawn_each_step_and_settles_the_generator(block):
    n = 4
    ahead = PerturbationRuntime(n, TrackingConfig().nominal, DT, noise_block=block)
    each = PerturbationRuntime(n, TrackingConfig().nominal, DT)
    noisy = Perturbations(noise=SensorNoise(0.01, 0.02, 0.3))
    quiet = Perturbations()
    gens = {id(rt): [np.random.default_rng(i) for i in range(n)] for rt in (ahead, each)}
    for rt in (ahead, each):
        for i in range(n):
            rt.reset(i, noisy if i != 2 else quiet, gens[id(rt)][i])
    for k in range(3 * block + 1):
        redraw = None if k % 5 else [1, 2]  # after a partial reset only those robots
        np.testing.assert_array_equal(ahead.draw_noise(redraw), each.draw_noise(redraw))
        if k == block + 1:  # robot 0 starts anew mid-block: settle, then draw from it
            ahead.settle([0])
            for rt in (ahead, each):
                rng = gens[id(rt)][0]
                rng.uniform()
                rt.reset(0, noisy, rng)
    ahead.settle(range(n))
    for a, b in zip(gens[id(ahead)], gens[id(each)], strict=True):
        assert a.bit_generator.state == b.bit_generator.state
        assert a.normal() == b.normal()


def test_noise_blocks_follow_robots_that_turn_noisy_and_quiet():
    """Blocks live in slots held by the noisy robots only; slots are reused, never mixed up."""
    n, block = 12, 5
    ahead = PerturbationRuntime(n, TrackingConfig().nominal, DT, noise_block=block)
    each = PerturbationRuntime(n, TrackingConfig().nominal, DT)
    levels = [Perturbations(), Perturbations(noise=SensorNoise(0.01, 0.02, 0.3))]
    gens = {id(rt): [np.random.default_rng(i) for i in range(n)] for rt in (ahead, each)}
    plan = np.random.default_rng(99)
    for rt in (ahead, each):
        for i in range(n):
            rt.reset(i, levels[i % 2], gens[id(rt)][i])
    for _ in range(200):
        np.testing.assert_array_equal(ahead.draw_noise(), each.draw_noise())
        ending = np.flatnonzero(plan.uniform(size=n) < 0.1)
        ahead.settle(ending)
        for i, level in zip(ending, plan.integers(2, size=len(ending)), strict=True):
            for rt in (ahead, each):
                rt.reset(int(i), levels[level], gens[id(rt)][i])
        held = ahead._slot[ahead._slot >= 0]
        assert len(set(held.tolist())) == len(held) == len(ahead.noisy)  # one slot each
    assert ahead._ahead.shape[0] <= 2 * max(8, n)  # slots are reused, not grown per reset


def test_reset_refuses_an_unsettled_generator():
    rt = PerturbationRuntime(1, TrackingConfig().nominal, DT, noise_block=4)
    rng = np.random.default_rng(0)
    rt.reset(0, Perturbations(noise=SensorNoise(0.01)), rng)
    rt.draw_noise()
    with pytest.raises(RuntimeError, match="settle"):
        rt.reset(0, Perturbations(), rng)
    with pytest.raises(ValueError, match="noise_block"):
        PerturbationRuntime(1, TrackingConfig().nominal, DT, noise_block=0)


def test_pushes_act_in_their_windows_and_add_up_in_order():
    rt = PerturbationRuntime(3, TrackingConfig().nominal, DT)
    a = Push(time_s=0.1, duration_s=0.1, force_n=10.0, direction_rad=0.0)
    b = Push(time_s=0.15, duration_s=0.2, force_n=5.0, direction_rad=math.pi / 2, torque_nm=1.0)
    rng = np.random.default_rng(0)
    rt.reset(0, Perturbations(pushes=(a, b)), rng)
    rt.reset(1, Perturbations(), rng)
    rt.reset(2, Perturbations(pushes=(b,)), rng)
    push = np.zeros((3, 3))
    for k in range(25):
        t = k * DT
        rt.apply_due(np.array([k, k, k]), lambda i, p: None, push)
        on_a, on_b = 0.1 <= t + 1e-9 < 0.2, 0.15 <= t + 1e-9 < 0.35
        fa = np.array([10.0, 0.0, 0.0]) * on_a
        fb = np.array([5.0 * math.cos(math.pi / 2), 5.0, 1.0]) * on_b
        np.testing.assert_allclose(push[0], fa + fb, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(push[1], 0.0)
        np.testing.assert_allclose(push[2], fb, rtol=0, atol=1e-12)
    assert [len(p) for p in rt.pushes] == [2, 0, 1]


@pytest.mark.parametrize("family", list(RANDOM_FAMILIES))
def test_chunked_reference_rows_are_the_rows_sampled_at_once_bitwise(family):
    trajectory = RANDOM_FAMILIES[family].random(np.random.default_rng(3), 0.45, 0.7)
    full = as_array(trajectory.sample(np.arange(3000) * DT))
    table = ReferenceTable(trajectory, DT, chunk=1024, keep=2, first=FIRST_CHUNK_ROWS)
    for start, stop in ((0, 112), (200, 312), (250, 1300), (1270, 1390), (2800, 3000)):
        np.testing.assert_array_equal(table.rows(start, stop), full[start:stop])


def test_references_are_shared_per_trajectory_and_memory_stays_bounded():
    n, span = 64, 50
    step = np.zeros(n, dtype=np.int64)
    window = ReferenceWindow(step, DT, span)
    rng = np.random.default_rng(0)
    families = list(RANDOM_FAMILIES.values())
    shared = families[0].random(rng, 0.4, 0.0)
    trajectories = [shared if i % 2 else families[i % len(families)].random(rng, 0.4, 0.1 * i)
                    for i in range(n)]  # fmt: skip
    window.set_trajectories(range(n), trajectories)
    peak = 0
    for k in range(3000):
        done = np.flatnonzero(rng.uniform(size=n) < 0.01)  # episodes end at random
        if len(done):
            fresh = [shared if i % 2 else families[(i + k) % len(families)].random(rng, 0.4, 0.0)
                     for i in done]  # fmt: skip
            window.set_trajectories(done.tolist(), fresh)
        window.ensure()
        for i in (0, 1, n - 1):  # the window holds the rows the kernel reads
            ref = window.references[i]
            np.testing.assert_array_equal(
                window.ahead(i), ref.rows(int(step[i]), int(step[i]) + span + 1)
            )
        step += 1
        window.advance()
        peak = max(peak, window.nbytes)
    assert window.table.shape == (n, span + 1 + REFILL_ROWS, 7)
    distinct = {id(r) for r in window.references}
    assert len(window._shared) == len(distinct) <= n // 2 + 1  # one table per trajectory
    # each table holds at most two 1024-row chunks, whatever the episode lengths
    assert peak <= window.table.nbytes + len(distinct) * 2 * 1024 * 7 * 8


def test_vector_env_reset_many_robots_at_once_matches_robot_by_robot():
    a, b = TrackingVectorEnv(6, randomize=True), TrackingVectorEnv(6, randomize=True)
    a.reset(seed=1)
    b.reset(seed=1)
    volts = np.random.default_rng(0).uniform(-12, 12, (200, 6, 2))
    for k in range(200):
        oa, ra, ta, ua, _ = a.step(volts[k])
        ob, rb, tb, ub, _ = b.step(volts[k])
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
    mask = np.array([True, False, True, True, False, False])
    oa, _ = a.reset(options={"reset_mask": mask})
    for i in np.flatnonzero(mask):  # the same robots, one reset call each
        ob, _ = b.reset(options={"reset_mask": np.arange(6) == i})
    np.testing.assert_array_equal(oa[mask], ob[mask])


def _rollout_fixed(n, steps, switch_at):
    env = TrackingVectorEnv(n, max_episode_steps=300)
    obs, _ = env.reset(seed=2)
    out, modes = [obs], []
    volts = np.random.default_rng(4).uniform(-12, 12, (steps, n, 2))
    for k in range(steps):
        if k == switch_at:  # one robot on another trajectory: windows per robot again
            obs, _ = env.reset(options={"reset_mask": np.arange(n) == 3, "trajectory": "circle"})
            out.append(obs)
        if k == 2 * switch_at:  # everyone back on the shared one
            out.append(env.reset(seed=7)[0])
        out.append(env.step(volts[k])[0])
        modes.append(env.core.task.window.shared)
    return np.array(out), modes, env.core.task.window


def test_one_table_for_all_robots_reads_the_rows_of_per_robot_windows(monkeypatch):
    shared_obs, modes, window = _rollout_fixed(64, 700, 250)
    assert modes[0] and not modes[300] and modes[-1]  # shared, per robot, shared again
    assert window.nbytes < 64 * window.width * 7 * 8  # smaller than the windows it replaces
    monkeypatch.setattr(ReferenceWindow, "_share", lambda self: None)
    own_obs, modes, _ = _rollout_fixed(64, 700, 250)
    assert not any(modes)
    np.testing.assert_array_equal(shared_obs, own_obs)


@pytest.mark.parametrize("few_rows", [0, 1000])
def test_pushes_summed_in_floats_equal_the_array_sums_bitwise(monkeypatch, few_rows):
    """A few pushed robots are summed in Python floats, many as arrays: the same bits."""
    from annav_gym.envs import events

    def pushes_of(rt_rows):
        rt = PerturbationRuntime(rt_rows, TrackingConfig().nominal, DT)
        rng = np.random.default_rng(3)
        for i in range(rt_rows):
            kicks = tuple(
                Push(
                    time_s=float(rng.uniform(0, 0.4)),
                    duration_s=float(rng.uniform(0.01, 0.3)),
                    force_n=float(rng.uniform(0, 40)),
                    direction_rad=float(rng.uniform(-3, 3)),
                    torque_nm=float(rng.uniform(-2, 2)),
                )
                for _ in range(i % 4)
            )
            rt.reset(i, Perturbations(pushes=kicks), rng)
        push, seen = np.zeros((rt_rows, 3)), []
        for k in range(40):
            rt.apply_due(np.full(rt_rows, k), lambda i, p: None, push)
            seen.append(push.copy())
        return np.array(seen)

    reference = pushes_of(6)  # 4 of 6 robots pushed: floats at the default threshold
    monkeypatch.setattr(events, "_FEW_ROWS", few_rows)
    np.testing.assert_array_equal(pushes_of(6), reference)
    assert np.abs(reference).sum() > 0
