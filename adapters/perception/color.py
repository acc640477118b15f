"""Color names from RGB: the nearest ontology colors in CIELAB (CIE76 distance, D65 white).

The reference sRGB value of each color is in the ontology (``lk:srgb`` on the color values of
``ontology/link.ttl``); ``clear`` and ``colorful`` have none (transparency and "many colors" are not
one RGB value), so they are never named from a single color; a region with three or more distinct
named colors is also ``colorful``.

- ``color_reading(mean=(r, g, b))``: the nearest color (and any other within ``margin`` of it);
- ``color_reading(region=pixels)``: pixels (an ``(n, 3)`` or ``(h, w, 3)`` array, 0..255) are
  clustered (k-means, fixed seed) and every cluster holding at least ``min_share`` of the pixels is
  named, so a red-and-white mug gives both colors.

RGB is 8-bit sRGB, 0..255, unless ``scale=1`` says the values are floats in 0..1 (as many image
libraries give them). Without ``scale``, values that all lie in 0..1 with some fraction among them
are refused rather than read as near-black: ``(0.9, 0.1, 0.1)`` is red in 0..1 and black in 0..255,
and the sensor must say which (``scale=255`` reads them as 8-bit all the same).
"""

from __future__ import annotations

import math

import numpy as np

from linkkb.ontology.vocabulary import load_vocabulary

from .evidence import PerceptionError, Reading

WHITE_D65 = np.array([0.95047, 1.0, 1.08883])


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in 0..255 (last axis 3) -> CIELAB L*, a*, b*."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124564, 0.3575761, 0.1804375],
                  [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = lin @ m.T / WHITE_D65
    eps, kappa = 216 / 24389, 24389 / 27
    f = np.where(xyz > eps, np.cbrt(xyz), (kappa * xyz + 16) / 116)
    L = 116 * f[..., 1] - 16
    a = 500 * (f[..., 0] - f[..., 1])
    b = 200 * (f[..., 1] - f[..., 2])
    return np.stack([L, a, b], axis=-1)


SCALES = (1, 255)


def _check_rgb(x, what: str, scale: "float | None" = None) -> np.ndarray:
    """RGB as floats in 0..255, from 0..255 or (``scale=1``) 0..1 input (see the module doc)."""
    if scale is not None and (isinstance(scale, bool) or scale not in SCALES):
        raise PerceptionError(f"scale={scale!r}: use 255 (8-bit values) or 1 (floats in 0..1)")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise PerceptionError(f"{what} must be numbers, got {x!r}") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise PerceptionError(f"{what} must have 3 channels (R, G, B) on its last axis, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise PerceptionError(f"{what} holds NaN or infinite values")
    top = 1.0 if scale == 1 else 255.0
    bad = (arr < 0) | (arr > top)
    if bad.any():
        v = arr[bad].flat[0]
        raise PerceptionError(f"{what} holds {v:g}, outside 0..{top:g}" + (" (8-bit sRGB expected)" if top > 1 else ""))
    if scale == 1:
        return arr * 255.0
    if scale is None and arr.size and arr.max() <= 1.0 and (arr != np.round(arr)).any():
        raise PerceptionError(f"{what} lies in 0..1 ({arr.reshape(-1)[:3].tolist()}...): in 8-bit sRGB that is "
                              "near-black; pass scale=1 if the values are floats in 0..1, or scale=255 if they "
                              "are 8-bit values")
    return arr


def _count(x, name: str, least: int = 1) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < least:
        raise PerceptionError(f"{name}={x!r}: it must be a whole number of at least {least}")
    return int(x)


def _fraction(x, name: str, high: float = 1.0) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not 0.0 <= x <= high:
        raise PerceptionError(f"{name}={x!r}: it must be a number in 0..{high:g}" if high < math.inf else f"{name}={x!r}: it must be a number of at least 0")
    return float(x)


class ColorNamer:
    def __init__(self, vocabulary: str = "link") -> None:
        ref = load_vocabulary(vocabulary).srgb
        if not ref:
            raise PerceptionError("the ontology has no reference colors (lk:srgb)")
        self.names = sorted(ref)
        self.lab = srgb_to_lab(np.array([ref[n] for n in self.names], dtype=np.float64))

    def distances(self, rgb) -> dict[str, float]:
        d = np.linalg.norm(self.lab - srgb_to_lab(np.asarray(rgb, dtype=np.float64)), axis=1)
        return {n: float(x) for n, x in zip(self.names, d)}

    def nearest(self, rgb, margin: float = 0.0) -> list[tuple[str, float]]:
        d = sorted(self.distances(rgb).items(), key=lambda kv: kv[1])
        return [(n, x) for n, x in d if x <= d[0][1] + margin]


def _kmeans(x: np.ndarray, k: int, iters: int = 20, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    k = min(k, len(np.unique(x, axis=0)))
    centers = x[rng.choice(len(x), size=1)]
    while len(centers) < k:                     # k-means++ seeding
        d = np.min(((x[:, None, :] - centers[None]) ** 2).sum(-1), axis=1)
        centers = np.vstack([centers, x[rng.choice(len(x), p=d / d.sum())]])
    for _ in range(iters):
        assign = np.argmin(((x[:, None, :] - centers[None]) ** 2).sum(-1), axis=1)
        new = np.array([x[assign == j].mean(0) if (assign == j).any() else centers[j] for j in range(k)])
        if np.allclose(new, centers):
            break
        centers = new
    return centers, assign


_NAMER: ColorNamer | None = None


def color_reading(mean=None, region=None, sensor: str = "camera", k: int = 3, min_share: float = 0.15,
                  margin: float = 0.0, max_pixels: int = 20000, time: str | None = None,
                  scale: "float | None" = None) -> Reading:
    """A hard color reading (one or several colors) from a mean RGB color or a region's pixels
    (``k`` clusters, each named when it holds ``min_share`` of the pixels; ``margin``: other colors
    within that CIELAB distance of the nearest are named too; ``scale``: the module doc). Every
    bad argument is a :class:`PerceptionError`."""
    global _NAMER
    if (mean is None) == (region is None):
        raise PerceptionError("give either mean=(r, g, b) or region=pixels")
    k, max_pixels = _count(k, "k"), _count(max_pixels, "max_pixels")
    min_share, margin = _fraction(min_share, "min_share"), _fraction(margin, "margin", high=math.inf)
    namer = _NAMER = _NAMER or ColorNamer()
    if mean is not None:
        rgb = _check_rgb(mean, "mean color", scale)
        if rgb.shape != (3,):
            raise PerceptionError(f"mean color must be one (r, g, b) triple, got shape {rgb.shape}")
        hits = namer.nearest(rgb, margin)
        return Reading("color", sensor, values=tuple(n for n, _ in hits), time=time,
                       detail={"rgb": rgb.tolist(), "delta_e": {n: round(d, 2) for n, d in hits}})
    px = _check_rgb(region, "region", scale).reshape(-1, 3)
    if len(px) == 0:
        raise PerceptionError("the region has no pixels")
    if len(px) > max_pixels:
        px = px[np.random.default_rng(0).choice(len(px), max_pixels, replace=False)]
    lab = srgb_to_lab(px)
    centers, assign = _kmeans(lab, k)
    shares = np.bincount(assign, minlength=len(centers)) / len(px)
    named: dict[str, float] = {}
    for j in np.argsort(-shares):
        if shares[j] < min_share:
            continue
        d = np.linalg.norm(namer.lab - centers[j], axis=1)
        name = namer.names[int(np.argmin(d))]
        named[name] = named.get(name, 0.0) + float(shares[j])
    values = sorted(named, key=lambda n: -named[n])
    if len(values) >= 3:
        values.append("colorful")
    return Reading("color", sensor, values=tuple(values), time=time,
                   detail={"shares": {n: round(s, 3) for n, s in named.items()}, "pixels": int(len(px))})
