"""Pixel DynE models (§5.6.2, App. 5.B): loss pieces on hand cases, shapes, training, storage.

Everything runs on synthetic 8x8 frames; nothing renders.
"""

from __future__ import annotations

import math
from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from frugalrl.core.conv import (
    conv_decoder_apply,
    conv_encoder_apply,
    init_conv_decoder,
    init_conv_encoder,
)
from frugalrl.core.errors import InputError
from frugalrl.dyne import pixel_model
from frugalrl.dyne.model import kl_diag_gaussian_std_normal
from frugalrl.dyne.pixel_config import PIXEL_PRESETS, PixelDynEConfig
from frugalrl.dyne.pixel_encode import encode, predict_future_frames
from frugalrl.dyne.pixel_losses import bernoulli_nll, cyclic_kl_weight, gaussian_nll, pixel_loss
from frugalrl.dyne.pixel_params import init_pixel_params
from frugalrl.dyne.pixel_storage import load_pixel_model, save_pixel_model
from frugalrl.dyne.pixel_train import train_pixel_model
from frugalrl.dyne.pixels import PixelWindowDataset

TINY = PixelDynEConfig(
    state_embed_dim=4, base_channels=4, hidden=16, batch_size=16, steps=40, learning_rate=3e-3
)


def square(pos: np.ndarray, size: int = 8) -> np.ndarray:
    frame = np.zeros((size, size, 3), np.uint8)
    r, c = int(pos[0]), int(pos[1])
    frame[r : r + 2, c : c + 2] = 255
    return frame


@pytest.fixture(scope="module")
def data() -> PixelWindowDataset:
    """A 2x2 white square on black; the 4 actions' sum moves it."""
    rng = np.random.default_rng(0)
    obs, tgt, acts = [], [], []
    for _ in range(48):
        p = rng.integers(0, 5, 2)
        a = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        q = np.clip(p + np.rint(a.sum(0)).astype(int), 0, 6)
        obs.append(np.concatenate([square(p)] * 4, -1))
        tgt.append(np.concatenate([square(q)] * 2, -1))
        acts.append(a)
    return PixelWindowDataset.from_arrays(
        np.stack(obs), np.stack(acts), np.stack(tgt), -np.ones(2), np.ones(2)
    )


def test_pixel_model_module_still_exports_every_piece():
    # code written against the single pixel-model module keeps running
    for name in pixel_model.__all__:
        assert getattr(pixel_model, name) is not None
    assert pixel_model.init_conv_encoder is init_conv_encoder
    assert pixel_model.train_pixel_model is train_pixel_model
    assert pixel_model.kl_std_normal is kl_diag_gaussian_std_normal


def test_kl_of_known_gaussian():
    kl = kl_diag_gaussian_std_normal
    mu = jnp.array([[1.0, 0.0]])
    log_var = jnp.array([[0.0, math.log(2.0)]])
    # ½[(1 + 1 - 1 - 0) + (0 + 2 - 1 - log 2)] = 1 - ½ log 2
    np.testing.assert_allclose(kl(mu, log_var), [1.0 - 0.5 * math.log(2.0)], rtol=1e-6)
    np.testing.assert_allclose(kl(jnp.zeros((1, 3)), jnp.zeros((1, 3))), [0.0])


def test_bernoulli_nll_on_two_pixels():
    logits = jnp.array([[[math.log(3.0)], [0.0]]])  # p = 0.75, 0.5
    target = jnp.array([[[1.0], [0.5]]])
    # -log 0.75 + (-½ log ½ - ½ log ½) = -log 0.75 + log 2
    want = -math.log(0.75) + math.log(2.0)
    np.testing.assert_allclose(bernoulli_nll(logits, target), [want], rtol=1e-6)


def test_gaussian_nll_on_two_pixels():
    mean = jnp.array([[0.5, 0.0]])
    target = jnp.array([[1.0, 0.0]])
    # 0.25 / (2 * 0.5) + 2 * ½ log(2π * 0.5)
    np.testing.assert_allclose(gaussian_nll(mean, target, 0.5), [0.25 + math.log(math.pi)])


def test_cyclic_kl_weight():
    w = [float(cyclic_kl_weight(t, 100, 4, 0.5)) for t in (0, 6.25, 12.5, 20, 25, 31.25)]
    np.testing.assert_allclose(w, [0.0, 0.5, 1.0, 1.0, 0.0, 0.5], atol=1e-6)
    assert float(cyclic_kl_weight(3, 100, 0, 0.5)) == 1.0


def test_conv_shapes():
    key = jax.random.key(0)

    def shapes(fn, *args):
        return jax.eval_shape(fn, *args)

    enc = shapes(lambda: init_conv_encoder(key, 16, 12, 5, base=4, hidden=8))
    assert [p["w"].shape[-1] for p in enc["convs"]] == [4, 8]  # 16 -> 8 -> 4
    mu, lv = shapes(conv_encoder_apply, enc, jnp.zeros((3, 16, 16, 12)))
    assert mu.shape == lv.shape == (3, 5)
    for size in (16, 64):
        dec = shapes(lambda s=size: init_conv_decoder(key, s, 7, 6, base=4, hidden=8))
        out = shapes(conv_decoder_apply, dec, jnp.zeros((3, 7)))
        assert out.shape == (3, size, size, 6)


def test_loss_terms_combine_as_documented(data):
    params = init_pixel_params(
        jax.random.key(1), TINY, size=8, stack=4, action_dim=2, k=4, predict_frames=2
    )
    batch = (
        jnp.asarray(data.obs(slice(0, 8)), jnp.float32) / 255,
        jnp.asarray(data.actions[:8]),
        jnp.asarray(data.targets(slice(0, 8)), jnp.float32) / 255,
    )
    key = jax.random.key(2)
    cfg = replace(TINY, kl_state=0.3, kl_action=0.7)
    loss_fn = jax.jit(pixel_loss, static_argnums=3)
    loss, parts = loss_fn(params, batch, key, cfg, 0.5)
    want = parts["nll"] + 0.5 * (0.3 * parts["kl_state"] + 0.7 * parts["kl_action"])
    np.testing.assert_allclose(loss, want, rtol=1e-6)
    assert float(parts["kl_action"]) > 0 and float(parts["kl_state"]) > 0
    det_loss, det_parts = loss_fn(params, batch, key, replace(cfg, deterministic=True), 0.5)
    np.testing.assert_allclose(det_loss, det_parts["nll"], rtol=1e-6)
    per_dim, pd = loss_fn(params, batch, key, replace(cfg, nll_per_dim=True), 0.0)
    np.testing.assert_allclose(pd["nll"] * 8 * 8 * 6, parts["nll"], rtol=1e-5)
    np.testing.assert_allclose(per_dim, pd["nll"], rtol=1e-6)


@pytest.mark.parametrize(
    ("method", "deterministic"),
    [("s-dyne", False), ("sa-dyne", False), ("vae", True)],
)
def test_training_reduces_loss_and_encodes(data, method, deterministic, tmp_path):
    cfg = replace(TINY, method=method, deterministic=deterministic, kl_cycles=0)
    seen: list[int] = []
    model, losses = train_pixel_model(
        data, jax.random.key(0), cfg, log_every=20, progress=lambda s, info: seen.append(s)
    )
    assert seen == [20, 40] and losses.shape == (40,)
    assert np.all(np.isfinite(losses))
    assert losses[-5:].mean() < 0.8 * losses[:5].mean()
    z = encode(model, data.obs(slice(0, 3)))
    want = 4 * 4 if method == "vae" else 4
    assert z.shape == (3, want) and model.embed_dim == want
    assert encode(model, data.obs(slice(0, 1))[0]).shape == (want,)
    if method != "vae":
        pred = predict_future_frames(model, data.obs(slice(0, 2)), data.actions[:2])
        assert pred.shape == (2, 8, 8, 6) and np.all((pred >= 0) & (pred <= 1))
    if method == "sa-dyne":
        check_round_trip_and_encode_errors(model, data, tmp_path)


def check_round_trip_and_encode_errors(model, data, tmp_path):
    save_pixel_model(tmp_path / "m", model)
    back = load_pixel_model(tmp_path / "m")
    assert back.config == model.config and back.k == model.k and back.stack == model.stack
    x = data.obs(slice(0, 4))
    np.testing.assert_array_equal(encode(back, x), encode(model, x))
    with pytest.raises(InputError, match="path"):
        load_pixel_model(tmp_path / "missing")
    with pytest.raises(InputError, match="frames"):
        encode(model, np.zeros((2, 8, 8, 9), np.uint8))
    with pytest.raises(InputError, match="frames: expected uint8"):
        encode(model, np.zeros((2, 8, 8, 12), np.float32))


def test_bad_input(data):
    with pytest.raises(InputError, match="config.method"):
        train_pixel_model(data, jax.random.key(0), replace(TINY, method="pixel-td3"))
    with pytest.raises(InputError, match="config.kl_ramp"):
        train_pixel_model(data, jax.random.key(0), replace(TINY, kl_ramp=0.0))
    with pytest.raises(InputError, match="data"):
        train_pixel_model("frames", jax.random.key(0), TINY)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="size"):
        init_pixel_params(jax.random.key(0), TINY, size=12, stack=4, action_dim=2, k=4)
    with pytest.raises(InputError, match="predict_frames"):
        init_pixel_params(
            jax.random.key(0), TINY, size=8, stack=2, action_dim=2, k=4, predict_frames=3
        )
    assert PIXEL_PRESETS["paper"].state_embed_dim == 100
