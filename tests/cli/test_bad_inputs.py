"""Bad input of every kind, as a hostile user would give it, through the real parser.

Every case must end with exit status 2 and one line on stderr that names the option (or
``DIR``) at fault: never a traceback, never silent acceptance. Kinds: output locations
(a file, ``/proc``, ``/dev/null/x``, a 300-byte component), odd values (huge seeds and
counts, non-UTF-8 text), files we wrote ourselves damaged (checkpoints, configs, cell
metrics, saved offline agents) and hostile data files (HDF5 groups where arrays belong,
external links, virtual datasets, complex or string dtypes, NaN, wrong lengths).
Each case fails before any training starts, so the whole suite takes seconds.
"""

from __future__ import annotations

import json
import os
import shutil

import h5py
import jax
import numpy as np
import pytest

from frugalrl.cli.main import main
from frugalrl.loop import checkpoint as ckpt
from frugalrl.loop.train import CONFIG_FILE, resolve_agent, run_config

LONG = "a" * 300
BAD_UTF8 = os.fsdecode(b"Cart\xffPole-v1")  # how Python passes a non-UTF-8 argument
TRAIN = ["train", "ddqn", "--env", "CartPole-v1", "--steps", "200", "--eval-every", "200",
         "--eval-episodes", "1", "--checkpoint-every", "100", "--no-progress"]  # fmt: skip
N = 40


def _d4rl(path, **replace):
    rng = np.random.default_rng(0)
    arrays = {
        "observations": rng.normal(size=(N, 3)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (N, 1)).astype(np.float32),
        "rewards": rng.normal(size=N).astype(np.float32),
        "terminals": np.zeros(N, bool),
        "timeouts": np.arange(N) % 20 == 19,
    }
    arrays.update(replace)
    with h5py.File(path, "w") as f:
        for key, value in arrays.items():
            if value is not None:
                f[key] = value
    return path


def _minari(path, rewards):
    with h5py.File(path, "w") as f:
        g = f.create_group("episode_0")
        g["observations"] = np.zeros((11, 3))
        g["actions"] = np.zeros((10, 1))
        if rewards is None:
            g.create_group("rewards")
        else:
            g["rewards"] = rewards
        g["terminations"] = np.zeros(10, bool)
        g["truncations"] = np.zeros(10, bool)
    return path


def _train_run(root, name, checkpoint=None, config=None):
    """A run folder whose config.json matches TRAIN, with a given checkpoint.npz."""
    out = root / name
    out.mkdir()
    agent = resolve_agent("ddqn")
    run = run_config(agent, agent.presets["default"], "default", "CartPole-v1", 200, 0, 200, 1)
    text = json.dumps({"kind": "train", "version": "test", "run": run})
    (out / CONFIG_FILE).write_bytes(config if config is not None else text.encode())
    if checkpoint is not None:
        (out / ckpt.CHECKPOINT_FILE).write_bytes(checkpoint)
    return out


def _offline_agent(root, name, edit_meta=None, edit_params=None, raw_params=None):
    """A saved BC agent (random parameters, no training), then damaged."""
    from frugalrl.offline.api import OfflineAgent
    from frugalrl.offline.bc import policy_init
    from frugalrl.offline.drivers import FitResult

    agent = OfflineAgent("bc", hidden=(8, 8))
    params = policy_init(jax.random.PRNGKey(0), 3, 1, agent.config.policy)
    agent.result = FitResult(params, None, params, None, [])
    agent.obs_dim, agent.act_dim = 3, 1
    out = agent.save(root / name)
    if edit_meta is not None:
        meta = json.loads((out / "agent.json").read_text())
        (out / "agent.json").write_text(json.dumps(edit_meta(meta)))
    if edit_params is not None:
        with np.load(out / "params.npz") as z:
            arrays = edit_params({k: z[k] for k in z.files})
        np.savez(out / "params.npz", **arrays)
    if raw_params is not None:
        (out / "params.npz").write_bytes(raw_params((out / "params.npz").read_bytes()))
    return out


def _without_policy(arrays):
    return {k: v for k, v in arrays.items() if not k.startswith("policy/")}


def _bad_first_layer(arrays):
    return {k: np.zeros((5, 5), np.float32) if k.endswith("/0/w") else v for k, v in arrays.items()}


def _del(meta, *keys):
    for key in keys[:-1]:
        meta = meta[key]
    del meta[keys[-1]]


def _run_folder(root, name, metrics=None, config=None):
    """A run folder of a registered experiment with one cell's metrics.json given."""
    from frugalrl.runner import rundir
    from frugalrl.runner.registry import get_experiment, module_path
    from frugalrl.runner.run import resolve_config

    experiment = get_experiment("_selftest")
    cfg = resolve_config(experiment, "quick", seeds=1)
    cells = experiment.cells(cfg)
    out = root / name
    header = rundir.make_header(experiment="_selftest", module=module_path("_selftest"),
                                scale="quick", config=cfg, overrides={}, backend="local",
                                cells=cells)  # fmt: skip
    rundir.prepare(out, header)
    if metrics is not None:
        cell = rundir.cell_dir(out, cells[0].id)
        cell.mkdir(parents=True, exist_ok=True)
        (cell / rundir.METRICS_FILE).write_bytes(metrics)
    if config is not None:
        (out / rundir.CONFIG_FILE).write_bytes(config)
    return out


@pytest.fixture(scope="module")
def fx(tmp_path_factory):
    root = tmp_path_factory.mktemp("bad-inputs")
    p = {"root": root}
    (root / "afile").write_text("x")
    (root / "folder").mkdir()
    rng = np.random.default_rng(0)
    arrays: dict[str, np.ndarray] = {
        "f": rng.normal(size=(60, 4)).astype(np.float32),
        "l": np.arange(60) % 3,
        "complex": rng.normal(size=(60, 4)) + 1j,
        "strings": np.array(["a"] * 60),
        "oneclass": np.zeros(60, int),
    }
    for name, arr in arrays.items():
        np.save(root / f"{name}.npy", arr)
        p[name] = root / f"{name}.npy"
    np.savez(root / "arch.npz", a=np.zeros(3))
    p["npz"] = root / "arch.npz"
    (root / "trunc.npy").write_bytes(p["f"].read_bytes()[:100])
    (root / "empty.npy").write_bytes(b"")
    p["trunc_npy"], p["empty_npy"] = root / "trunc.npy", root / "empty.npy"

    p["ok"] = _d4rl(root / "ok.hdf5")
    with h5py.File(_d4rl(root / "rgroup.hdf5", rewards=None), "a") as f:
        f.create_group("rewards")["x"] = np.zeros(N)
    with h5py.File(_d4rl(root / "ext.hdf5", rewards=None), "a") as f:
        f["rewards"] = h5py.ExternalLink(str(p["ok"]), "/rewards")
    with h5py.File(_d4rl(root / "virt.hdf5", rewards=None), "a") as f:
        layout = h5py.VirtualLayout(shape=(N,), dtype="f4")
        layout[:] = h5py.VirtualSource(str(p["ok"]), "rewards", shape=(N,))
        f.create_virtual_dataset("rewards", layout)
    _d4rl(root / "cplx.hdf5", rewards=np.zeros(N) + 1j)
    _d4rl(root / "strs.hdf5", rewards=np.array([b"a"] * N))
    _d4rl(root / "nan.hdf5", rewards=np.full(N, np.nan))
    _d4rl(root / "short.hdf5", rewards=np.zeros(N - 1))
    _d4rl(root / "noterm.hdf5", terminals=None)
    (root / "trunc.hdf5").write_bytes(p["ok"].read_bytes()[:2000])
    (root / "text.hdf5").write_text("not hdf5")
    _minari(root / "mgroup.hdf5", None)
    _minari(root / "mlen.hdf5", np.zeros(7))

    good = ckpt.save_checkpoint  # a real (small) checkpoint of another state, then damaged
    good(root / "small.npz", {"w": np.zeros((3, 4), np.float32)}, {}, {}, {"t": 0})
    small = (root / "small.npz").read_bytes()
    flipped = bytearray(small)
    flipped[len(flipped) // 2] ^= 0xFF
    _train_run(root, "ck_garbage", b"not a checkpoint at all")
    _train_run(root, "ck_empty", b"")
    _train_run(root, "ck_trunc", small[: len(small) // 2])
    _train_run(root, "ck_flip", bytes(flipped))
    _train_run(root, "ck_other", small)
    _train_run(root, "cfg_torn", small, config=b'{"kind": "train", "run": {"age')
    _train_run(root, "cfg_list", small, config=b"[1, 2]")
    _train_run(root, "cfg_bytes", small, config=b"\xff\xfe\x00 garbage")

    _run_folder(root, "cell_torn", metrics=b'{"a": 1, "b"')
    _run_folder(root, "cell_list", metrics=b"[1, 2]")
    _run_folder(root, "cell_bytes", metrics=b"\xff\xfe")
    _run_folder(root, "run_cfg_torn", config=b'{"experiment": "_sel')

    _offline_agent(root, "ag_ok")
    _offline_agent(root, "ag_trunc", raw_params=lambda b: b[: len(b) // 2])
    _offline_agent(root, "ag_empty", raw_params=lambda b: b"")
    _offline_agent(root, "ag_nokey", edit_meta=lambda m: _del(m, "obs_dim") or m)
    _offline_agent(root, "ag_cfgkey", edit_meta=lambda m: _del(m, "config", "policy") or m)
    _offline_agent(root, "ag_algo", edit_meta=lambda m: {**m, "algo": "nope"})
    _offline_agent(root, "ag_dim", edit_meta=lambda m: {**m, "obs_dim": 7})
    _offline_agent(root, "ag_std", edit_meta=lambda m: {**m, "obs_mean": [0.0] * 3})
    _offline_agent(root, "ag_nan", edit_params=lambda z: {k: v * np.nan for k, v in z.items()})
    _offline_agent(root, "ag_nonet", edit_params=_without_policy)
    _offline_agent(root, "ag_junk", edit_params=lambda z: {**z, "junk": np.zeros(1)})
    _offline_agent(root, "ag_shape", edit_params=_bad_first_layer)
    _offline_agent(root, "ag_json_torn")
    text = (root / "ag_json_torn" / "agent.json").read_text()
    (root / "ag_json_torn" / "agent.json").write_text(text[: len(text) // 2])
    _offline_agent(root, "ag_json_list")
    (root / "ag_json_list" / "agent.json").write_text("[1]")
    return p


def _r(fx, name):
    return str(fx["root"] / name)


def _rep(fx, *extra, features="f", labels="l"):
    return ["evaluate-representation", "--features", str(fx[features]), "--labels",
            str(fx[labels]), "--steps", "5", "--seeds", "1", "--quiet", *extra]  # fmt: skip


def _off(fx, data, *extra):
    return ["offline", "train", "--data", _r(fx, data), "--algo", "bc", "--out",
            _r(fx, "fresh-offline"), "--no-progress", *extra]  # fmt: skip


def _eval(fx, run, *extra):
    return ["offline", "evaluate", "--run", _r(fx, run), "--env", "Pendulum-v1", *extra]


def _gen(*extra):
    return ["offline", "generate", "--env", "Pendulum-v1", "--preset", "quick", *extra]


def _run(fx, *extra):
    return ["run", "_selftest", "--workers", "1", "--no-progress", *extra]


# (id, argv builder, the option the message must name)
CASES = [
    # -- output locations, checked before any work ------------------------------------
    ("train-out-file", lambda fx: [*TRAIN, "--out", _r(fx, "afile")], "--out"),
    ("train-out-proc", lambda fx: [*TRAIN, "--out", "/proc/frugalrl-x"], "--out"),
    ("train-out-devnull", lambda fx: [*TRAIN, "--out", "/dev/null/x"], "--out"),
    ("train-out-long", lambda fx: [*TRAIN, "--out", _r(fx, LONG)], "--out"),
    ("train-out-long-deep", lambda fx: [*TRAIN, "--out", _r(fx, f"{LONG}/run")], "--out"),
    ("train-out-under-file", lambda fx: [*TRAIN, "--out", _r(fx, "afile/run")], "--out"),
    ("run-out-file", lambda fx: _run(fx, "--out", _r(fx, "afile")), "--out"),
    ("run-out-proc", lambda fx: _run(fx, "--out", "/proc/frugalrl-x"), "--out"),
    ("run-out-devnull", lambda fx: _run(fx, "--out", "/dev/null/x"), "--out"),
    ("run-out-long", lambda fx: _run(fx, "--out", _r(fx, LONG)), "--out"),
    ("reproduce-out-file", lambda fx: ["reproduce", "--out", _r(fx, "afile")], "--out"),
    ("reproduce-out-devnull", lambda fx: ["reproduce", "--out", "/dev/null/x"], "--out"),
    ("report-dir-file", lambda fx: ["report", _r(fx, "afile")], "DIR"),
    ("report-dir-missing", lambda fx: ["report", _r(fx, "missing")], "DIR"),
    ("report-dir-proc", lambda fx: ["report", "/proc"], "DIR"),
    ("report-dir-not-run", lambda fx: ["report", _r(fx, "folder")], "DIR"),
    ("rep-out-file", lambda fx: _rep(fx, "--out", _r(fx, "afile")), "--out"),
    ("rep-out-proc", lambda fx: _rep(fx, "--out", "/proc/frugalrl-x"), "--out"),
    ("rep-out-devnull", lambda fx: _rep(fx, "--out", "/dev/null/x"), "--out"),
    ("rep-out-long", lambda fx: _rep(fx, "--out", _r(fx, LONG)), "--out"),
    ("rep-json-devnull", lambda fx: _rep(fx, "--json", "/dev/null"), "--json"),
    ("rep-json-dir", lambda fx: _rep(fx, "--json", _r(fx, "folder")), "--json"),
    ("rep-json-under-devnull", lambda fx: _rep(fx, "--json", "/dev/null/x.json"), "--json"),
    ("rep-json-long", lambda fx: _rep(fx, "--json", _r(fx, f"{LONG}.json")), "--json"),
    ("rep-json-proc", lambda fx: _rep(fx, "--json", "/proc/frugalrl-x.json"), "--json"),
    ("offline-out-file", lambda fx: [*_off(fx, "ok.hdf5"), "--out", _r(fx, "afile")], "--out"),
    ("offline-out-proc", lambda fx: [*_off(fx, "ok.hdf5"), "--out", "/proc/x"], "--out"),
    ("offline-out-devnull", lambda fx: [*_off(fx, "ok.hdf5"), "--out", "/dev/null/x"], "--out"),
    ("offline-out-long", lambda fx: [*_off(fx, "ok.hdf5"), "--out", _r(fx, LONG)], "--out"),
    ("generate-out-file", lambda fx: _gen("--out", _r(fx, "afile")), "--out"),
    ("generate-out-devnull", lambda fx: _gen("--out", "/dev/null/x"), "--out"),
    # -- odd values ---------------------------------------------------------------------
    (
        "train-seed-2**64",
        lambda fx: [*TRAIN, "--seed", str(2**64), "--out", _r(fx, "fresh")],
        "--seed",
    ),  # fmt: skip
    (
        "train-seed-2**31",
        lambda fx: [*TRAIN, "--seed", str(2**31), "--out", _r(fx, "fresh")],
        "--seed",
    ),  # fmt: skip
    (
        "train-seed-negative",
        lambda fx: [*TRAIN, "--seed", "-1", "--out", _r(fx, "fresh")],
        "--seed",
    ),  # fmt: skip
    (
        "train-env-not-utf8",
        lambda fx: [*TRAIN[:3], BAD_UTF8, *TRAIN[4:], "--out", _r(fx, "fresh")],
        "--env",
    ),  # fmt: skip
    (
        "train-env-malformed",
        lambda fx: [*TRAIN[:3], "Cart Pole", *TRAIN[4:], "--out", _r(fx, "fresh")],
        "--env",
    ),  # fmt: skip
    (
        "train-env-empty",
        lambda fx: [*TRAIN[:3], "", *TRAIN[4:], "--out", _r(fx, "fresh")],
        "--env",
    ),  # fmt: skip
    (
        "train-preset-not-utf8",
        lambda fx: [*TRAIN, "--preset", BAD_UTF8, "--out", _r(fx, "fresh")],
        "--preset",
    ),  # fmt: skip
    (
        "train-stop-nan",
        lambda fx: [*TRAIN, "--stop-at-return", "nan", "--out", _r(fx, "fresh")],
        "--stop-at-return",
    ),  # fmt: skip
    (
        "run-seeds-10**11",
        lambda fx: _run(fx, "--seeds", str(10**11), "--out", _r(fx, "fresh")),
        "--seeds",
    ),  # fmt: skip
    ("run-seeds-0", lambda fx: _run(fx, "--seeds", "0", "--out", _r(fx, "fresh")), "--seeds"),
    ("run-workers-huge", lambda fx: ["run", "_selftest", "--workers", str(10**11)], "--workers"),
    ("run-name-not-utf8", lambda fx: ["run", BAD_UTF8, "--out", _r(fx, "fresh")], "NAME"),
    ("run-address-not-utf8", lambda fx: _run(fx, "--address", BAD_UTF8), "--address"),
    ("rep-seeds-10**11", lambda fx: [*_rep(fx), "--seeds", str(10**11)], "--seeds"),
    ("rep-n-boot-0", lambda fx: [*_rep(fx), "--n-boot", "0"], "--n-boot"),
    ("rep-seed-2**64", lambda fx: [*_rep(fx), "--seed", str(2**64)], "--seed"),
    ("rep-hidden-huge", lambda fx: [*_rep(fx), "--hidden", str(10**11)], "--hidden"),
    ("rep-steps-0", lambda fx: [*_rep(fx), "--steps", "0"], "--steps"),
    ("offline-seed-negative", lambda fx: _off(fx, "ok.hdf5", "--seed", "-1"), "--seed"),
    ("offline-seed-2**64", lambda fx: _off(fx, "ok.hdf5", "--seed", str(2**64)), "--seed"),
    ("offline-batch-0", lambda fx: _off(fx, "ok.hdf5", "--batch-size", "0"), "--batch-size"),
    (
        "offline-batch-above-data",
        lambda fx: _off(fx, "ok.hdf5", "--batch-size", "1000"),
        "--batch-size",
    ),  # fmt: skip
    ("offline-hidden-huge", lambda fx: _off(fx, "ok.hdf5", "--hidden", str(10**9)), "--hidden"),
    ("offline-env-not-utf8", lambda fx: _off(fx, "ok.hdf5", "--env", BAD_UTF8), "--env"),
    ("evaluate-seed-negative", lambda fx: _eval(fx, "ag_ok", "--seed", "-1"), "--seed"),
    ("evaluate-episodes-0", lambda fx: _eval(fx, "ag_ok", "--episodes", "0"), "--episodes"),
    ("evaluate-env-not-utf8", lambda fx: [*_eval(fx, "ag_ok")[:5], BAD_UTF8], "--env"),
    ("generate-seed-negative", lambda fx: _gen("--seed", "-1"), "--seed"),
    ("generate-env-not-utf8", lambda fx: ["offline", "generate", "--env", BAD_UTF8], "--env"),
    # -- damaged files we wrote ourselves ------------------------------------------------
    ("ckpt-garbage", lambda fx: [*TRAIN, "--out", _r(fx, "ck_garbage"), "--resume"], "--resume"),
    ("ckpt-empty", lambda fx: [*TRAIN, "--out", _r(fx, "ck_empty"), "--resume"], "--resume"),
    ("ckpt-truncated", lambda fx: [*TRAIN, "--out", _r(fx, "ck_trunc"), "--resume"], "--resume"),
    (
        "ckpt-bit-flipped",
        lambda fx: [*TRAIN, "--out", _r(fx, "ck_flip"), "--resume"],
        "--resume",
    ),  # fmt: skip
    (
        "ckpt-other-state",
        lambda fx: [*TRAIN, "--out", _r(fx, "ck_other"), "--resume"],
        "--resume",
    ),  # fmt: skip
    (
        "config-torn-resume",
        lambda fx: [*TRAIN, "--out", _r(fx, "cfg_torn"), "--resume"],
        "--resume",
    ),  # fmt: skip
    ("config-torn-fresh", lambda fx: [*TRAIN, "--out", _r(fx, "cfg_torn")], "--out"),
    ("config-list", lambda fx: [*TRAIN, "--out", _r(fx, "cfg_list"), "--resume"], "--resume"),
    (
        "config-not-utf8",
        lambda fx: [*TRAIN, "--out", _r(fx, "cfg_bytes"), "--resume"],
        "--resume",
    ),  # fmt: skip
    ("report-cell-torn", lambda fx: ["report", _r(fx, "cell_torn")], "DIR"),
    ("report-cell-list", lambda fx: ["report", _r(fx, "cell_list")], "DIR"),
    ("report-cell-not-utf8", lambda fx: ["report", _r(fx, "cell_bytes")], "DIR"),
    ("report-config-torn", lambda fx: ["report", _r(fx, "run_cfg_torn")], "DIR"),
    ("agent-params-truncated", lambda fx: _eval(fx, "ag_trunc"), "--run"),
    ("agent-params-empty", lambda fx: _eval(fx, "ag_empty"), "--run"),
    ("agent-json-torn", lambda fx: _eval(fx, "ag_json_torn"), "--run"),
    ("agent-json-list", lambda fx: _eval(fx, "ag_json_list"), "--run"),
    ("agent-json-no-obs-dim", lambda fx: _eval(fx, "ag_nokey"), "--run"),
    ("agent-json-no-policy-config", lambda fx: _eval(fx, "ag_cfgkey"), "--run"),
    ("agent-json-unknown-algo", lambda fx: _eval(fx, "ag_algo"), "--run"),
    ("agent-json-obs-dim-mismatch", lambda fx: _eval(fx, "ag_dim"), "--run"),
    ("agent-json-mean-without-std", lambda fx: _eval(fx, "ag_std"), "--run"),
    ("agent-params-nan", lambda fx: _eval(fx, "ag_nan"), "--run"),
    ("agent-params-no-policy", lambda fx: _eval(fx, "ag_nonet"), "--run"),
    ("agent-params-junk-key", lambda fx: _eval(fx, "ag_junk"), "--run"),
    ("agent-params-bad-shape", lambda fx: _eval(fx, "ag_shape"), "--run"),
    ("agent-missing", lambda fx: _eval(fx, "folder"), "--run"),
    # -- hostile data files ---------------------------------------------------------------
    ("rep-features-complex", lambda fx: _rep(fx, features="complex"), "--features"),
    ("rep-features-strings", lambda fx: _rep(fx, features="strings"), "--features"),
    ("rep-features-npz", lambda fx: _rep(fx, features="npz"), "--features"),
    ("rep-features-truncated", lambda fx: _rep(fx, features="trunc_npy"), "--features"),
    ("rep-features-empty", lambda fx: _rep(fx, features="empty_npy"), "--features"),
    ("rep-labels-one-class", lambda fx: _rep(fx, labels="oneclass"), "--labels"),
    ("rep-labels-complex", lambda fx: _rep(fx, labels="complex"), "--labels"),
    ("hdf5-rewards-group", lambda fx: _off(fx, "rgroup.hdf5"), "--data"),
    ("hdf5-external-link", lambda fx: _off(fx, "ext.hdf5"), "--data"),
    ("hdf5-virtual-dataset", lambda fx: _off(fx, "virt.hdf5"), "--data"),
    ("hdf5-complex-rewards", lambda fx: _off(fx, "cplx.hdf5"), "--data"),
    ("hdf5-string-rewards", lambda fx: _off(fx, "strs.hdf5"), "--data"),
    ("hdf5-nan-rewards", lambda fx: _off(fx, "nan.hdf5"), "--data"),
    ("hdf5-short-rewards", lambda fx: _off(fx, "short.hdf5"), "--data"),
    ("hdf5-no-terminals", lambda fx: _off(fx, "noterm.hdf5"), "--data"),
    ("hdf5-truncated", lambda fx: _off(fx, "trunc.hdf5"), "--data"),
    ("hdf5-text-file", lambda fx: _off(fx, "text.hdf5"), "--data"),
    ("hdf5-folder", lambda fx: _off(fx, "folder"), "--data"),
    ("hdf5-missing", lambda fx: _off(fx, "missing.hdf5"), "--data"),
    ("minari-rewards-group", lambda fx: _off(fx, "mgroup.hdf5"), "--data"),
    ("minari-rewards-length", lambda fx: _off(fx, "mlen.hdf5"), "--data"),
]


def test_at_least_sixty_cases():
    assert len(CASES) >= 60 and len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize(("build", "option"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_naming_the_option(build, option, fx, capsys):
    argv = build(fx)
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    captured = capsys.readouterr()
    assert code == 2, captured.err
    assert "Traceback" not in captured.err + captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], captured.err
    assert option in lines[0], lines[0]
    for fresh in ("fresh", "fresh-offline"):  # refused before anything is written
        assert not (fx["root"] / fresh).exists(), fresh


def test_damaged_files_are_left_as_they_were(fx, capsys):
    """A refused resume deletes nothing (the damaged checkpoint stays for inspection)."""
    before = (fx["root"] / "ck_flip" / "checkpoint.npz").read_bytes()
    assert main([*TRAIN, "--out", _r(fx, "ck_flip"), "--resume"]) == 2
    assert (fx["root"] / "ck_flip" / "checkpoint.npz").read_bytes() == before
    capsys.readouterr()


def test_a_torn_cell_is_run_again_on_a_rerun(tmp_path, capsys):
    """A rerun sets a torn metrics.json aside (kept as metrics.json.damaged) and runs the
    cell again; ``report`` names the torn file instead (exit 2)."""
    out = tmp_path / "run"
    argv = ["run", "_selftest", "--out", str(out), "--workers", "1", "--no-progress",
            "--seeds", "1"]  # fmt: skip
    assert main(argv) == 0
    cells = sorted((out / "cells").glob("*/metrics.json"))
    good = cells[0].read_bytes()
    cells[0].write_bytes(good[: len(good) // 2])
    capsys.readouterr()
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert "DIR:" in err and cells[0].parent.name in err and "Traceback" not in err
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "set aside" in err and "metrics.json.damaged" in err
    assert json.loads(cells[0].read_text()) == json.loads(good)
    assert (cells[0].parent / "metrics.json.damaged").is_file()
    assert main(["report", str(out)]) == 0
    shutil.rmtree(out)


def _raise_in_h5py(path):
    with h5py.File(path, "r") as f:
        return f["no-such-key"]  # h5py raises KeyError from its own code


@pytest.mark.parametrize(
    ("error", "option"),
    [
        (lambda fx: OSError(28, "No space left on device", _r(fx, "out/metrics.csv")), "--out"),
        (lambda fx: PermissionError(13, "Permission denied", _r(fx, "out")), "--out"),
        (lambda fx: ConnectionRefusedError(111, "Connection refused"), "Connection refused"),
        (lambda fx: EOFError("No data left in file"), "damaged"),
        (lambda fx: json.JSONDecodeError("Expecting value", "", 0), "JSON"),
        (lambda fx: b"\xff".decode("utf-8"), "UTF-8"),
        (lambda fx: MemoryError(), "too large"),
        (lambda fx: OverflowError("int too large"), "too large"),
        (lambda fx: _raise_in_h5py(fx["ok"]), "HDF5"),
    ],
    ids=["enospc", "eacces", "connection", "eof", "json", "utf8", "memory", "overflow", "h5py"],
)
def test_the_boundary_turns_what_escapes_into_one_line(error, option, fx, monkeypatch, capsys):
    """Errors no command check caught still end as one line and exit 2 (never a traceback)."""
    import importlib

    cli_main = importlib.import_module("frugalrl.cli.main")
    build = cli_main.build_parser

    def command(args):
        value = error(fx)
        if isinstance(value, BaseException):
            raise value

    def patched():
        parser = build()
        train = parser._subparsers._group_actions[0].choices["train"]  # type: ignore[union-attr]
        train.set_defaults(func=command)
        return parser

    monkeypatch.setattr(cli_main, "build_parser", patched)
    assert cli_main.main(["train", "sac", "--env", "Pendulum-v1", "--out", _r(fx, "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert option in err, err


def test_a_foreign_folder_is_refused_without_writing_into_it(tmp_path, capsys):
    folder = tmp_path / "documents"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    assert main([*TRAIN, "--out", str(folder)]) == 2
    assert main([*TRAIN, "--out", str(tmp_path / "nothing"), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "no training run to resume" in err
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]  # no .lock left there
    assert not (tmp_path / "nothing").exists()
