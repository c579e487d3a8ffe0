"""Striker and Thrower built with MjSpec on the installed Pusher model (App. 5.A)."""

from __future__ import annotations

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import frugalrl  # noqa: F401  (registers the frugalrl/ ids)
from frugalrl.core.errors import InputError
from frugalrl.envs.seven_dof import (
    STRIKER_BALL,
    StrikerEnv,
    ThrowerEnv,
    pusher_xml_path,
    striker_spec,
    thrower_spec,
)


@pytest.mark.parametrize("cls", [StrikerEnv, ThrowerEnv])
def test_check_env(cls):
    check_env(cls(), skip_render_check=True)


@pytest.mark.parametrize("name", ["Striker", "Thrower"])
def test_registered_with_time_limit(name):
    env = gymnasium.make(f"frugalrl/{name}-v0")
    env.reset(seed=0)
    for _ in range(99):
        *_, trunc, _ = env.step(np.zeros(7, np.float32))
        assert not trunc
    *_, trunc, _ = env.step(np.zeros(7, np.float32))
    assert trunc


def test_same_arm_as_pusher():
    pusher = mujoco.MjModel.from_xml_path(str(pusher_xml_path()))
    for spec in (striker_spec(), thrower_spec()):
        m = spec.compile()
        for j in range(7):  # joints, damping, armature, ranges, actuators unchanged
            name = pusher.joint(j).name
            assert m.joint(name).id == j
            np.testing.assert_allclose(m.dof_damping[j], pusher.dof_damping[j])
            np.testing.assert_allclose(m.dof_armature[j], pusher.dof_armature[j])
            np.testing.assert_allclose(m.jnt_range[j], pusher.jnt_range[j])
        np.testing.assert_allclose(m.actuator_ctrlrange, pusher.actuator_ctrlrange)
        assert "object" not in [m.body(i).name for i in range(m.nbody)]


def test_striker_reset_and_reward():
    env = StrikerEnv()
    _, info = env.reset(seed=1)
    np.testing.assert_allclose(info["ball"][:2], STRIKER_BALL)
    assert np.linalg.norm(info["goal"][:2] - STRIKER_BALL) > 0.17
    goals = np.array([env.reset(seed=s)[1]["goal"][:2] for s in range(20)])
    assert np.all((goals[:, 0] >= 0.15) & (goals[:, 0] <= 0.7))
    assert np.all((goals[:, 1] >= 0.1) & (goals[:, 1] <= 1.0))
    env.reset(seed=1)
    a = np.full(7, 0.5)
    _, r, _, _, info = env.step(a)
    assert not info["striked"]  # the tip starts far from the ball
    d_goal = np.linalg.norm(info["ball"] - info["goal"])
    want = -3 * d_goal - 0.5 * np.linalg.norm(info["ball"] - info["tip"]) - 0.1 * 7 * 0.25
    assert r == pytest.approx(want, rel=1e-9)


def test_striker_paddle_pushes_the_ball():
    env = StrikerEnv()
    env.reset(seed=0)
    env.data.qvel[:] = 0.0
    mujoco.mj_forward(env.model, env.data)
    tip = env.body_pos("tips_arm")  # the centre of the paddle's face, normal +x at rest
    env.model.body_pos[env.model.body("ball").id][2] = tip[2]  # ball's plane at the paddle
    env.data.qpos[7:9] = [tip[0] + 0.04, tip[1]]  # 1 cm overlap with the face
    mujoco.mj_forward(env.model, env.data)
    before = env.body_pos("ball")
    _, _, _, _, info = env.step(np.zeros(7))
    assert info["ball"][0] > before[0] + 0.005
    assert info["striked"]


def test_thrower_ball_rests_in_scoop_then_lands():
    env = ThrowerEnv()
    _, info = env.reset(seed=0)
    goals = np.array([env.reset(seed=s)[1]["goal"][:2] for s in range(20)])
    assert np.all(np.abs(goals - [0.45, -0.05]) <= 0.3)
    _, info = env.reset(seed=0)
    for _ in range(10):
        _, r, _, _, info = env.step(np.zeros(7))
    scoop = env.data.site("scoop").xpos
    assert np.linalg.norm(info["ball"] - scoop) < 0.02 and not info["landed"]
    assert r == pytest.approx(-np.linalg.norm(info["ball"][:2] - info["goal"][:2]), rel=1e-9)
    # drop the ball next to the goal: the landing point is kept even if it rolls on
    env.data.qpos[7:10] = [info["goal"][0] + 0.1, info["goal"][1], -0.2]
    env.data.qvel[7:13] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(env.model, env.data)
    landed_r = None
    for _ in range(20):
        _, r, _, _, info = env.step(np.zeros(7))
        if info["landed"]:
            landed_r = r if landed_r is None else landed_r
            assert r == pytest.approx(landed_r, abs=1e-12)
    assert landed_r is not None and -0.3 < landed_r < -0.1


def test_bad_input():
    with pytest.raises(InputError, match="frame_skip"):
        StrikerEnv(frame_skip=0)
    env = ThrowerEnv()
    env.reset(seed=0)
    with pytest.raises(InputError, match="action"):
        env.step(np.zeros(2))
    with pytest.raises(InputError, match="action"):
        env.step(np.full(7, np.nan))
