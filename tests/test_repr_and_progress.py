"""Datasets print one line; long work from Python shows progress by default, only where watched."""

import importlib
import inspect

import numpy as np
import pytest

import frugalrl.core.progress as core_progress
import frugalrl.loop.outputs as outputs
import frugalrl.represent.curves as curves
from frugalrl.bandits import make_dataset as make_bandit_dataset
from frugalrl.offline import OfflineAgent
from frugalrl.offline import make_dataset as make_offline_dataset
from frugalrl.represent import evaluate_representations, prepare_probe_data
from frugalrl.represent.probes import ProbeConfig

# the package exports the function train, which hides the module of the same name
loop_train = importlib.import_module("frugalrl.loop.train")
MARK = 123.456  # a value that would show if the arrays were printed


def _offline(n=40):
    obs = np.full((n, 3), MARK, np.float32)
    act = np.zeros((n, 2), np.float32)
    ends = np.zeros(n, bool)
    ends[n // 2 - 1] = True  # two episodes: one terminal, one cut at the end
    return make_offline_dataset(
        obs, act, np.zeros(n, np.float32), ends, np.zeros(n, bool), metadata={"env_id": "Toy-v0"}
    )


def test_offline_dataset_repr_is_one_line_of_sizes():
    text = repr(_offline())
    assert text == (
        "OfflineDataset(N=40 transitions, obs (3,) float32, action (2,) float32, "
        "2 episodes, env_id='Toy-v0')"
    )
    assert str(MARK) not in text and "\n" not in text


def test_bandit_dataset_repr_is_one_line_of_sizes():
    x = np.full((50, 4), MARK)
    full = np.zeros((50, 3))
    ds = make_bandit_dataset(x, np.zeros(50, int), np.full(50, 1 / 3), full_rewards=full)
    text = repr(ds)
    assert text.startswith("BanditDataset(N=50 rounds, contexts (4,) float")
    assert "K=3 actions" in text and "with full_rewards" in text
    assert str(MARK) not in text and "\n" not in text and len(text) < 120


@pytest.mark.parametrize(
    "fn",
    [
        loop_train.train,
        loop_train.train_seeds,
        curves.loss_data_curve,
        curves.refine_esc,
        evaluate_representations,
        OfflineAgent.fit,
    ],
)
def test_long_python_entry_points_default_to_progress(fn):
    assert inspect.signature(fn).parameters["progress"].default is True


class _Bar:
    """Stands in for the training bar; records whether it was enabled."""

    enabled: list[bool] = []

    def __init__(self, total, done, *, enabled, title="train"):
        _Bar.enabled.append(enabled)

    def advance(self, step):
        pass

    def set_eval(self, value):
        pass

    def close(self):
        pass


@pytest.mark.parametrize("watched", [True, False])
def test_train_draws_its_bar_only_where_watched(monkeypatch, watched):
    monkeypatch.setattr(outputs, "ProgressBar", _Bar)
    monkeypatch.setattr(loop_train, "interactive", lambda: watched)
    _Bar.enabled = []
    loop_train.train("ddqn", env_id="CartPole-v1", steps=32, eval_every=32, eval_episodes=1)
    loop_train.train(
        "ddqn", env_id="CartPole-v1", steps=32, eval_every=32, eval_episodes=1, progress=False
    )
    assert _Bar.enabled == [watched, False]


@pytest.mark.parametrize("watched", [True, False])
def test_loss_data_curve_bar_goes_to_stderr_only_where_watched(monkeypatch, capsys, watched):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(80, 2))
    data = prepare_probe_data(x, (x[:, 0] > 0).astype(int), seed=0)
    cfg = ProbeConfig(hidden=(4,), steps=5, batch_size=8, max_parallel=2, eval_batch_size=64)
    monkeypatch.setattr(curves, "interactive", lambda: watched)
    curves.loss_data_curve(data, name="toy", sizes=[8, 16], seeds=1, config=cfg)
    out, err = capsys.readouterr()
    assert out == ""  # stdout is the caller's
    assert ("toy: probes" in err) is watched


@pytest.mark.parametrize("progress, asked", [(True, None), (False, False)])
def test_fit_default_shows_bars_only_where_watched(monkeypatch, progress, asked):
    seen, original = [], core_progress.phase_progress

    def recorder(enabled=True):
        seen.append(enabled)
        return original(False)  # draw nothing in tests

    monkeypatch.setattr(core_progress, "interactive", lambda: "watched")
    monkeypatch.setattr(core_progress, "phase_progress", recorder)
    agent = OfflineAgent("bc", hidden=(8, 8), bc_steps=10, batch_size=8, log_every=5)
    agent.fit(_offline(), progress=progress)
    # True is the automatic mode: bars exactly when interactive() says a person watches
    assert seen == (["watched"] if asked is None else [False])
