"""Random-shift augmentation: every crop is an edge-padded shift, shared by obs and next_obs."""

import numpy as np
import pytest
import torch as th

from sb3_cfql.common.augment import crop_with_offsets, maybe_augment, random_crop

PAD = 3


def frames(batch=16, channels=9, size=16, seed=0, dtype=th.uint8):
    gen = th.Generator().manual_seed(seed)
    return th.randint(0, 256, (batch, channels, size, size), generator=gen, dtype=th.uint8).to(dtype)


def edge_padded(image, pad=PAD):
    """Reference padding with numpy's 'edge' mode (the reference's jnp.pad mode)."""
    return th.from_numpy(np.pad(image.numpy(), ((0, 0), (pad, pad), (pad, pad)), mode="edge"))


def find_offset(crop, image, pad=PAD):
    """All offsets (dy, dx) in [0, 2 * pad]^2 at which ``crop`` equals the edge-padded ``image``."""
    padded = edge_padded(image, pad)
    height, width = image.shape[-2:]
    return [
        (dy, dx)
        for dy in range(2 * pad + 1)
        for dx in range(2 * pad + 1)
        if th.equal(padded[:, dy : dy + height, dx : dx + width], crop)
    ]


def test_output_keeps_shape_dtype_and_device():
    obs, next_obs = frames(), frames(seed=1)
    out, next_out = random_crop(obs, next_obs)
    assert out.shape == obs.shape and out.dtype == th.uint8
    assert next_out.shape == next_obs.shape and next_out.dtype == th.uint8
    float_out, none = random_crop(obs.float())
    assert float_out.dtype == th.float32 and none is None


def test_each_sample_is_the_edge_padded_image_at_one_offset_shared_with_next_obs():
    obs, next_obs = frames(), frames(seed=1)
    out, next_out = random_crop(obs, next_obs, generator=th.Generator().manual_seed(3))
    offsets = []
    for b in range(obs.shape[0]):
        found = find_offset(out[b], obs[b])
        assert len(found) == 1, f"sample {b}: crop is not a single edge-padded shift ({found})"
        assert find_offset(next_out[b], next_obs[b]) == found, f"sample {b}: next_obs shifted differently"
        offsets.append(found[0])
    assert len(set(offsets)) > 1, "offsets should vary across samples"


def test_offsets_cover_the_whole_range_uniformly():
    batch = 2000
    # A 1-channel ramp identifies the offset from a single pixel: value = 16 * row + col.
    ramp = (16 * th.arange(16).view(16, 1) + th.arange(16).view(1, 16)).to(th.uint8)
    images = ramp.expand(batch, 1, 16, 16).contiguous()
    out, _ = random_crop(images, generator=th.Generator().manual_seed(0))
    centre = out[:, 0, 8, 8].long()  # source pixel (8 + dy - pad, 8 + dx - pad)
    dy, dx = centre // 16 - 8 + PAD, centre % 16 - 8 + PAD
    assert dy.min() == 0 and dy.max() == 2 * PAD and dx.min() == 0 and dx.max() == 2 * PAD
    counts = th.bincount(dy * (2 * PAD + 1) + dx, minlength=(2 * PAD + 1) ** 2).float()
    expected = batch / (2 * PAD + 1) ** 2
    assert counts.min() > 0.5 * expected and counts.max() < 1.6 * expected


def test_edge_padding_replicates_border_pixels():
    image = th.arange(1, 17, dtype=th.uint8).view(1, 1, 4, 4)
    # Offset (0, 0): shifted down-right by pad, the top-left corner pixel fills the margin.
    out = crop_with_offsets(image, th.tensor([0]), th.tensor([0]), pad=2)
    expected = th.tensor([[1, 1, 1, 2], [1, 1, 1, 2], [1, 1, 1, 2], [5, 5, 5, 6]], dtype=th.uint8)
    assert th.equal(out[0, 0], expected)
    # Offset (2 * pad, 2 * pad): shifted up-left, the bottom-right pixel fills the margin.
    out = crop_with_offsets(image, th.tensor([4]), th.tensor([4]), pad=2)
    expected = th.tensor([[11, 12, 12, 12], [15, 16, 16, 16], [15, 16, 16, 16], [15, 16, 16, 16]], dtype=th.uint8)
    assert th.equal(out[0, 0], expected)
    # Offset (pad, pad) is the identity.
    assert th.equal(crop_with_offsets(image, th.tensor([2]), th.tensor([2]), pad=2), image)


def test_generator_makes_crops_reproducible():
    obs = frames()
    first, _ = random_crop(obs, generator=th.Generator().manual_seed(7))
    second, _ = random_crop(obs, generator=th.Generator().manual_seed(7))
    other, _ = random_crop(obs, generator=th.Generator().manual_seed(8))
    assert th.equal(first, second)
    assert not th.equal(first, other)


def test_global_rng_is_used_without_a_generator():
    obs = frames()
    th.manual_seed(5)
    first, _ = random_crop(obs)
    th.manual_seed(5)
    second, _ = random_crop(obs)
    assert th.equal(first, second)


def test_maybe_augment_with_p_zero_is_the_identity():
    obs, next_obs = frames(), frames(seed=1)
    gen = th.Generator().manual_seed(0)
    for _ in range(20):
        out, next_out = maybe_augment(obs, next_obs, p_aug=0.0, generator=gen)
        assert out is obs and next_out is next_obs


def test_maybe_augment_with_p_one_always_crops():
    obs, next_obs = frames(batch=64), frames(batch=64, seed=1)
    gen = th.Generator().manual_seed(0)
    for _ in range(10):
        out, next_out = maybe_augment(obs, next_obs, p_aug=1.0, generator=gen)
        assert out is not obs and not th.equal(out, obs)  # 64 samples at offset (pad, pad): p = 49^-64
        assert find_offset(next_out[0], next_obs[0]) == find_offset(out[0], obs[0])


def test_maybe_augment_flips_one_coin_per_batch():
    obs = frames(batch=64)
    gen = th.Generator().manual_seed(0)
    fired = 0
    for _ in range(200):
        out, _ = maybe_augment(obs, p_aug=0.5, generator=gen)
        if out is not obs:
            fired += 1
            assert not th.equal(out, obs)
    assert 70 < fired < 130


def test_dict_observations_crop_image_keys_with_one_offset_per_sample():
    obs = {"pixels": frames(), "wrist": frames(channels=3, seed=2), "proprio": th.randn(16, 5)}
    next_obs = {"pixels": frames(seed=1), "wrist": frames(channels=3, seed=3), "proprio": th.randn(16, 5)}
    out, next_out = random_crop(obs, next_obs, generator=th.Generator().manual_seed(1))
    assert out["proprio"] is obs["proprio"] and next_out["proprio"] is next_obs["proprio"]
    for b in range(16):
        found = find_offset(out["pixels"][b], obs["pixels"][b])
        assert len(found) == 1
        assert find_offset(out["wrist"][b], obs["wrist"][b]) == found
        assert find_offset(next_out["pixels"][b], next_obs["pixels"][b]) == found
        assert find_offset(next_out["wrist"][b], next_obs["wrist"][b]) == found
    assert set(obs) == set(out)


def test_dict_image_keys_can_be_chosen():
    obs = {"pixels": frames(), "depth": frames(channels=1, seed=2)}
    out, _ = random_crop(obs, image_keys=["pixels"], generator=th.Generator().manual_seed(0))
    assert out["depth"] is obs["depth"] and not th.equal(out["pixels"], obs["pixels"])
    with pytest.raises(KeyError, match="missing_key"):
        random_crop(obs, image_keys=["missing_key"])


def test_non_image_input_is_rejected_with_a_clear_error():
    with pytest.raises(ValueError, match=r"\(B, C, H, W\)"):
        random_crop(th.zeros(4, 64, 64, dtype=th.uint8))
    with pytest.raises(ValueError, match="p_aug"):
        maybe_augment(frames(), p_aug=1.5)


def test_crops_64x64_frame_stacks_at_batch_256():
    obs = frames(batch=256, size=64)
    out, next_out = random_crop(obs, obs.clone(), generator=th.Generator().manual_seed(0))
    assert out.shape == (256, 9, 64, 64) and th.equal(out, next_out)
    assert len(find_offset(out[0], obs[0])) == 1
