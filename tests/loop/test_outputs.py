"""Run-directory outputs: CSV tables, TensorBoard rows, the report."""

import csv
import math

from frugalrl.loop import outputs


class _Writer:
    def __init__(self):
        self.scalars, self.flushed = [], 0

    def add_scalar(self, key, value, step):
        self.scalars.append((key, value, step))

    def flush(self):
        self.flushed += 1


ROWS = [
    {"step": 10, "eval_return": -5.0, "eval_return_std": 1.0, "train_return": math.nan},
    {"step": 20, "eval_return": -2.5, "eval_return_std": 0.5, "train_return": -3.0},
]
EPISODES = [{"episode": 0, "step": 15, "return": -3.0, "length": 15}]
RUN = {
    "agent": "sac",
    "preset": "default",
    "env": "Pendulum-v1",
    "seed": 0,
    "agent_config": {"gamma": 0.99},
}


def test_tables_round_trip_numbers(tmp_path):
    outputs.write_tables(tmp_path, ROWS, EPISODES)
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert [float(r["eval_return"]) for r in rows] == [-5.0, -2.5]
    assert math.isnan(float(rows[0]["train_return"]))
    assert next(csv.DictReader((tmp_path / "episodes.csv").open()))["length"] == "15"


def test_tensorboard_logs_every_number_at_its_step_under_grouped_tags():
    w = _Writer()
    outputs.log_tensorboard(w, {**ROWS[1], "updates": 7, "train/critic_loss": 0.5})
    assert ("eval/return", -2.5, 20) in w.scalars and w.flushed == 1
    assert ("eval/return_std", 0.5, 20) in w.scalars
    assert ("train/episode_return", -3.0, 20) in w.scalars
    assert ("train/critic_loss", 0.5, 20) in w.scalars and ("progress/updates", 7, 20) in w.scalars
    assert all(key != "step" for key, _, _ in w.scalars)
    outputs.log_tensorboard(w, ROWS[0])  # no training episode yet: its NaN is left out
    assert not any(tag == "train/episode_return" and step == 10 for tag, _, step in w.scalars)
    outputs.log_tensorboard_episode(w, EPISODES[0])
    assert w.scalars[-2:] == [("episode/return", -3.0, 15), ("episode/length", 15, 15)]


def _read_events(folder):
    """(tag, value, step) of every scalar in the TFRecord event files under ``folder``."""
    import struct

    from tensorboardX.proto import event_pb2

    out = []
    for path in sorted(folder.rglob("events.out.tfevents.*")):
        data = path.read_bytes()
        at = 0
        while at < len(data):
            (length,) = struct.unpack("<Q", data[at : at + 8])
            record = data[at + 12 : at + 12 + length]  # after the length and its CRC
            at += 12 + length + 4  # and the record's CRC
            event = event_pb2.Event.FromString(record)
            out += [(v.tag, v.simple_value, event.step) for v in event.summary.value]
    return out


def test_a_training_run_writes_tensorboard_events_that_read_back(tmp_path):
    import pytest

    pytest.importorskip("tensorboardX")
    from frugalrl.loop import train

    from .conftest import tiny_config

    out = tmp_path / "run"
    m = train("sac", tiny_config("sac"), "Pendulum-v1", steps=400, eval_every=200,
              eval_episodes=1, out=out)  # fmt: skip
    scalars = _read_events(out / "tb")
    evals = [(s, v) for tag, v, s in scalars if tag == "eval/return"]
    assert [s for s, _ in evals] == m["eval_step"] == [200, 400]
    assert [v for _, v in evals] == pytest.approx(m["eval_return"], rel=1e-6)
    episodes = [(s, v) for tag, v, s in scalars if tag == "episode/return"]
    assert [s for s, _ in episodes] == [200, 400]  # Pendulum's 200-step episodes
    assert any(tag == "train/critic_loss" for tag, _, _ in scalars)


def test_report_and_plot(tmp_path):
    metrics = {
        "steps": 20,
        "episodes": 1,
        "updates": 10,
        "final_eval_return": -2.5,
        "best_eval_return": -2.5,
        "final_train_return": -3.0,
        "wall_s": 1.0,
        "env_steps_per_s": 20.0,
    }
    outputs.write_report(tmp_path, RUN, ROWS, EPISODES, metrics)
    text = (tmp_path / "report.md").read_text()
    assert "| final evaluation return | -2.50 |" in text and "| 20 | -2.50 | 0.50 |" in text
    assert (tmp_path / "plots" / "learning_curve.png").read_bytes()[:4] == b"\x89PNG"
    bar = outputs.ProgressBar(10, 0, enabled=False)
    bar.advance(5), bar.set_eval(1.0), bar.close()  # disabled: no-ops
