"""DeepMind Control explore variants (App. 3.D): reset distributions, rewards,
seeding, Gymnasium ids, make_env ids and the observation bounds of DEEP's counts."""

import math

import gymnasium
import numpy as np
import pytest
from dm_control import suite
from gymnasium.utils.env_checker import check_env

import frugalrl  # noqa: F401  (registers the frugalrl/ ids)
from frugalrl.core.errors import InputError
from frugalrl.envs import dmc_explore as de
from frugalrl.envs import make_env

RESETS = 12
Q = math.pi / 4


def _resets(domain, task, n=RESETS, seed=0):
    env = de.load_explore(domain, task, seed=seed)
    for _ in range(n):
        env.reset()
        yield env.physics


def test_ball_in_cup_starts_below_the_cup():
    xs, zs = [], []
    for ph in _resets("ball_in_cup", "catch_explore"):
        xs.append(float(ph.named.data.qpos["ball_x"][0]))
        zs.append(float(ph.named.data.qpos["ball_z"][0]))
        assert ph.data.ncon == 0
    xs, zs = np.asarray(xs), np.asarray(zs)
    assert np.all((-0.1 <= xs) & (xs <= 0.1)) and np.all((0.2 <= zs) & (zs <= 0.3))
    assert np.ptp(xs) > 0.05 and np.ptp(zs) > 0.03  # actually random
    # the original reaches outside the explore region
    orig = suite.load("ball_in_cup", "catch", task_kwargs={"random": 0})
    oz = []
    for _ in range(RESETS):
        orig.reset()
        oz.append(float(orig.physics.named.data.qpos["ball_z"][0]))
    assert max(oz) > 0.3


def test_reacher_arm_right_target_left():
    for ph in _resets("reacher", "hard_explore"):
        q = ph.named.data.qpos
        assert abs(q["shoulder"][0]) <= Q and abs(q["wrist"][0]) <= Q
        x, y = ph.named.model.geom_pos["target", ["x", "y"]]
        angle = math.atan2(x, y) % (2 * math.pi)  # dm_control: x = r sin, y = r cos
        assert 1.25 * math.pi <= angle <= 1.75 * math.pi
        assert 0.05 <= math.hypot(x, y) <= 0.20
        assert x < 0  # on the left
        assert ph.named.model.geom_size["target", 0] == pytest.approx(0.015)  # hard


def test_finger_reset_quadrants_and_sparse_reward():
    env = de.load_explore("finger", "turn_hard_explore", seed=1)
    for _ in range(RESETS):
        env.reset()
        ph = env.physics
        q = ph.named.data.qpos
        assert abs(q["proximal"][0] - math.pi) <= Q
        assert abs(q["distal"][0]) <= Q
        assert abs(q["hinge"][0] - math.pi) <= Q
        assert ph.data.ncon == 0
        hx, hz = ph.named.data.xanchor["hinge", ["x", "z"]]
        tx, tz = ph.named.model.site_pos["target", ["x", "z"]]
        assert abs(math.atan2(tx - hx, tz - hz)) <= Q + 1e-9  # upward quadrant
        assert env.task.get_reward(ph) == float(ph.dist_to_target() <= 0) == 0.0
    # put the spinner's tip on the target: reward 1
    with ph.reset_context():
        hx, hz = ph.named.data.xanchor["hinge", ["x", "z"]]
        tx, tz = ph.named.model.site_pos["target", ["x", "z"]]
        # the hinge turns about -y: the tip (0, .13) goes to (-.13 sin q, .13 cos q)
        ph.named.data.qpos["hinge"] = -math.atan2(tx - hx, tz - hz)
    assert ph.dist_to_target() <= 0
    assert env.task.get_reward(ph) == 1.0


def test_walker_falls_then_sparse_speed_reward():
    env = de.load_explore("walker", "walk_explore", seed=0)
    heights = []
    for _ in range(8):
        env.reset()
        ph = env.physics
        assert ph.time() == pytest.approx(de.WALKER_FALL_STEPS * ph.timestep())
        heights.append(float(ph.torso_height()))
    assert np.mean(heights) < 0.6  # lying down (the original resets at 1.3)
    from dm_control.suite.walker import PlanarWalker

    dense = PlanarWalker(move_speed=1.0)
    for vx in (0.8, 1.5):
        with ph.reset_context():
            ph.data.qvel[:] = 0.0
            ph.named.data.qvel["rootx"] = vx
        assert ph.horizontal_velocity() == pytest.approx(vx)
        sparse_r, dense_r = env.task.get_reward(ph), dense.get_reward(ph)
        if vx < 1:  # the dense original pays part of the move reward; explore pays none
            assert dense_r > sparse_r > 0.0
        else:  # at or above the target speed both pay the full move reward
            assert sparse_r == pytest.approx(dense_r)


def test_walker_reward_formula_matches_stand_times_step():
    from dm_control.utils import rewards

    env = de.load_explore("walker", "walk_explore", seed=3)
    env.reset()
    ph = env.physics
    for vx in (0.0, 0.9, 1.1):
        with ph.reset_context():
            ph.data.qvel[:] = 0.0
            ph.named.data.qvel["rootx"] = vx
        standing = rewards.tolerance(ph.torso_height(), bounds=(1.2, float("inf")), margin=0.6)
        stand = (3 * standing + (1 + ph.torso_upright()) / 2) / 4
        move = float(ph.horizontal_velocity() >= 1.0)
        assert env.task.get_reward(ph) == pytest.approx(stand * (5 * move + 1) / 6)


@pytest.mark.parametrize("domain,task", de.EXPLORE_TASKS)
def test_seeding_is_reproducible(domain, task):
    a = de.load_explore(domain, task, seed=7, episode_steps=3)
    b = de.load_explore(domain, task, seed=7, episode_steps=3)
    c = de.load_explore(domain, task, seed=8, episode_steps=3)
    oa, ob, oc = (
        np.concatenate([np.ravel(v) for v in e.reset().observation.values()]) for e in (a, b, c)
    )
    np.testing.assert_array_equal(oa, ob)
    assert not np.allclose(oa, oc)
    steps = 0
    ts = a.reset()
    while not ts.last():
        ts = a.step(np.zeros(a.action_spec().shape))
        steps += 1
    assert steps == 3


def test_gymnasium_id_check_env_and_reset_seed():
    env = gymnasium.make("frugalrl/ReacherHardExplore-v0", episode_steps=5)
    check_env(env.unwrapped, skip_render_check=True)
    o1, _ = env.reset(seed=3)
    o2, _ = env.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    assert o1.shape == (6,)
    n, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        n, done = n + 1, term or trunc
    assert n == 5 and not term
    env.close()


def test_make_env_ids_and_layout_match_the_original():
    assert all(gid in gymnasium.registry for gid in de.GYM_IDS.values())
    env = make_env("dmc:ball_in_cup-catch_explore", seed=0)
    orig = make_env("dmc:ball_in_cup-catch", seed=0)
    assert env.observation_space.shape == orig.observation_space.shape == (8,)
    assert env.observation_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    obs, _ = env.reset(seed=0)
    # layout [position(ball_x, ball_z, cup...), velocity]: the sorted-key flattening
    ph = env.unwrapped.physics
    np.testing.assert_allclose(obs[:4], ph.position(), atol=1e-6)
    with pytest.raises(InputError, match="env:"):
        make_env("dmc:ball_in_cup-catch_explor")


def test_obs_bounds_cover_both_variants_and_reproduce():
    for (domain, task), (_, base_task) in de.ORIGINAL_OF.items():
        lo_e, hi_e = de.obs_bounds(f"dmc:{domain}-{task}")
        lo_o, hi_o = de.obs_bounds(f"dmc:{domain}-{base_task}")
        np.testing.assert_array_equal(lo_e, lo_o)
        assert np.all(hi_e > lo_e)
        n = make_env(f"dmc:{domain}-{task}").observation_space.shape[0]
        assert lo_e.shape == (n,)
    np.testing.assert_array_equal(
        de.obs_bounds("frugalrl/ReacherHardExplore-v0")[0], de.obs_bounds("dmc:reacher-hard")[0]
    )
    # the stored reacher table is what the documented procedure gives (rounded outwards)
    lo, hi = de.estimate_obs_bounds("reacher", "hard", episodes=5, seed=0, margin=0.1)
    t_lo, t_hi = de.obs_bounds("dmc:reacher-hard")
    assert np.all(t_lo <= lo + 1e-12) and np.all(t_hi >= hi - 1e-12)
    np.testing.assert_allclose(t_lo, lo, atol=2e-3)
    np.testing.assert_allclose(t_hi, hi, atol=2e-3)
    with pytest.raises(InputError, match="env:"):
        de.obs_bounds("dmc:cheetah-run")


def test_bad_input():
    with pytest.raises(InputError, match="^task:"):
        de.load_explore("reacher", "easy_explore")
    with pytest.raises(InputError, match="^episode_steps:"):
        de.load_explore("reacher", "hard_explore", episode_steps=0)
    with pytest.raises(InputError, match="^seed:"):
        de.load_explore("reacher", "hard_explore", seed=1.5)
    with pytest.raises(InputError, match="^episodes:"):
        de.estimate_obs_bounds("reacher", "hard", episodes=0)
