"""Random-shift augmentation of pixel batches, as in the FQL reference (``p_aug``).

The reference edge-pads each frame by ``pad`` pixels and crops it back to its size at an
independent random offset per sample (uniform in ``[0, 2 * pad]`` on each axis), with the same
offset for ``s`` and ``s'``; one coin flip per batch decides whether the batch is augmented.

Here the crop is one ``torch.gather`` per tensor: replicate padding is obtained by clamping the
source indices to the image, so no padded copy is made and there is no loop over the batch.
Works on uint8 or float channel-first batches ``(B, C, H, W)`` on any device.
"""

from __future__ import annotations

from typing import Dict, Optional, Sequence, Tuple, TypeVar, Union

import torch as th

Obs = Union[th.Tensor, Dict[str, th.Tensor]]
ObsT = TypeVar("ObsT", th.Tensor, Dict[str, th.Tensor])


def _check_images(x: th.Tensor, name: str) -> None:
    if not isinstance(x, th.Tensor) or x.ndim != 4:
        shape = tuple(x.shape) if isinstance(x, th.Tensor) else type(x).__name__
        raise ValueError(f"{name} must be a channel-first image batch (B, C, H, W), got {shape}")


def crop_with_offsets(images: th.Tensor, offset_y: th.Tensor, offset_x: th.Tensor, pad: int) -> th.Tensor:
    """Crop each image of a batch from its edge-padded version at the given offsets.

    ``out[b] = edge_pad(images[b], pad)[:, offset_y[b] : offset_y[b] + H, offset_x[b] : offset_x[b] + W]``

    :param images: ``(B, C, H, W)`` batch (any dtype).
    :param offset_y: ``(B,)`` integer row offsets in ``[0, 2 * pad]``.
    :param offset_x: ``(B,)`` integer column offsets in ``[0, 2 * pad]``.
    :param pad: padding (pixels on each side).
    :return: ``(B, C, H, W)`` crops, same dtype and device as ``images``.
    """
    _check_images(images, "images")
    batch, channels, height, width = images.shape
    device = images.device
    offset_y = offset_y.to(device=device, dtype=th.long).view(batch, 1)
    offset_x = offset_x.to(device=device, dtype=th.long).view(batch, 1)
    # Source row / column of each output pixel; clamping = replicate ("edge") padding.
    rows = (th.arange(height, device=device).view(1, height) + offset_y - pad).clamp_(0, height - 1)
    cols = (th.arange(width, device=device).view(1, width) + offset_x - pad).clamp_(0, width - 1)
    flat_index = (rows.unsqueeze(2) * width + cols.unsqueeze(1)).view(batch, 1, height * width)
    flat = images.reshape(batch, channels, height * width)
    # expand() is a view: the index is not copied per channel.
    out = flat.gather(2, flat_index.expand(batch, channels, height * width))
    return out.view(batch, channels, height, width)


def _image_keys(obs: Dict[str, th.Tensor], image_keys: Optional[Sequence[str]]) -> Sequence[str]:
    if image_keys is not None:
        missing = [k for k in image_keys if k not in obs]
        if missing:
            raise KeyError(f"image keys {missing} not in observation keys {list(obs)}")
        return list(image_keys)
    return [k for k, v in obs.items() if isinstance(v, th.Tensor) and v.ndim == 4]


def _batch_size_and_device(obs: Obs, image_keys: Optional[Sequence[str]]) -> Tuple[int, th.device]:
    if isinstance(obs, dict):
        keys = _image_keys(obs, image_keys)
        if not keys:
            raise ValueError(f"no image key (4-D tensor) among observation keys {list(obs)}")
        first = obs[keys[0]]
    else:
        first = obs
    _check_images(first, "obs")
    return first.shape[0], first.device


def _apply(obs: ObsT, offset_y: th.Tensor, offset_x: th.Tensor, pad: int, image_keys, name: str) -> ObsT:
    if isinstance(obs, dict):
        out = dict(obs)
        for key in _image_keys(obs, image_keys):
            _check_images(obs[key], f"{name}[{key!r}]")
            out[key] = crop_with_offsets(obs[key], offset_y, offset_x, pad)
        return out
    _check_images(obs, name)
    return crop_with_offsets(obs, offset_y, offset_x, pad)


def random_crop(
    obs: ObsT,
    next_obs: Optional[ObsT] = None,
    pad: int = 3,
    generator: Optional[th.Generator] = None,
    image_keys: Optional[Sequence[str]] = None,
) -> Tuple[ObsT, Optional[ObsT]]:
    """Random shift: edge-pad by ``pad`` and crop back at an independent offset per sample.

    The same offset is used for ``obs[b]`` and ``next_obs[b]`` (and for every image key of a
    dict observation); non-image keys are returned unchanged.

    :param obs: ``(B, C, H, W)`` uint8/float batch, or a dict holding such batches.
    :param next_obs: optional batch of the same structure, cropped at the same offsets.
    :param pad: padding in pixels on each side; offsets are uniform in ``[0, 2 * pad]``.
    :param generator: ``torch.Generator`` for reproducible offsets (torch's global RNG if ``None``).
    :param image_keys: for dict observations, the keys to crop (default: every 4-D tensor).
    :return: ``(obs, next_obs)`` cropped (``next_obs`` is ``None`` if it was).
    """
    if pad < 0:
        raise ValueError(f"pad must be >= 0, got {pad}")
    batch, device = _batch_size_and_device(obs, image_keys)
    rng_device = generator.device if generator is not None else device
    offsets = th.randint(0, 2 * pad + 1, (2, batch), generator=generator, device=rng_device).to(device)
    offset_y, offset_x = offsets[0], offsets[1]
    obs = _apply(obs, offset_y, offset_x, pad, image_keys, "obs")
    if next_obs is not None:
        next_obs = _apply(next_obs, offset_y, offset_x, pad, image_keys, "next_obs")
    return obs, next_obs


def maybe_augment(
    obs: ObsT,
    next_obs: Optional[ObsT] = None,
    p_aug: float = 0.5,
    pad: int = 3,
    generator: Optional[th.Generator] = None,
    image_keys: Optional[Sequence[str]] = None,
) -> Tuple[ObsT, Optional[ObsT]]:
    """With probability ``p_aug`` (one coin flip for the whole batch), apply :func:`random_crop`.

    :param obs: ``(B, C, H, W)`` batch or dict of batches.
    :param next_obs: optional next observations, cropped at the same offsets.
    :param p_aug: probability that the batch is augmented (0: never, 1: always).
    :param pad: padding of the random shift.
    :param generator: ``torch.Generator`` for the coin flip and the offsets.
    :param image_keys: for dict observations, the keys to crop.
    :return: ``(obs, next_obs)``, cropped or unchanged.
    """
    if not 0.0 <= p_aug <= 1.0:
        raise ValueError(f"p_aug must be in [0, 1], got {p_aug}")
    rng_device = generator.device if generator is not None else "cpu"
    if th.rand((), generator=generator, device=rng_device).item() < p_aug:
        return random_crop(obs, next_obs, pad=pad, generator=generator, image_keys=image_keys)
    return obs, next_obs
