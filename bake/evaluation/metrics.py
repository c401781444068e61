"""Compare a render of the baked lights with the ground truth. Pure NumPy, no bpy.

Images are linear light passes, shape (h, w, 3) float, in the units of Blender's diffuse light
passes (irradiance / pi, W m^-2 sr^-1 per RGB channel; no albedo). Only the pixels where the
camera sees a surface count (`mask`, shape (h, w) bool).

Figures, summed over the masked pixels and the three channels:
  relative L1        sum|b - g| / sum(g)
  block relative L1  the same after averaging both images over block x block pixels (which
                     forgives errors in where light lands by less than a block, and averages
                     away most of the sampling noise)
  relative RMSE      sqrt(mean((b - g)^2)) / mean(g)
  energy ratio       sum(b) / sum(g)
  hot blocks         the share of the lit blocks (blocks holding at least LIT_BLOCK_SHARE of the
                     mean block's light, all channels together) where b is more than
                     SPOT_RATIO times g: hot spots
  dark blocks        the share of the lit blocks where b is less than g / SPOT_RATIO: patches
                     left dark (a corner the lights cannot reach)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

BLOCK_PX = 4
"""Edge of the averaging blocks, pixels."""

SPOT_RATIO = 1.5
"""A block more than this many times as bright as the reference is hot, less than its inverse
dark."""

LIT_BLOCK_SHARE = 0.25
"""Blocks with less than this share of the mean block's reference light do not count as lit
(their ratios are mostly the sampling noise of very little light)."""

DIFFERENCE_RANGE = 0.5
"""Difference images show 0..DIFFERENCE_RANGE (of the display scale) as black..white, as the
thesis's difference figures remap 0.0-0.5 to 0.0-1.0."""


@dataclass(frozen=True)
class Comparison:
    """Error figures of one image against a reference (all relative, dimensionless)."""

    relative_l1: float
    block_relative_l1: float
    relative_rmse: float
    energy_ratio: float
    hot_blocks: float = 0.0
    """Share of the lit blocks more than SPOT_RATIO times as bright as the reference."""
    dark_blocks: float = 0.0
    """Share of the lit blocks less than 1 / SPOT_RATIO as bright as the reference."""

    def as_dict(self) -> dict:
        return asdict(self)

    def within(self, noise: "Comparison") -> dict[str, bool]:
        """Per figure, whether this error is no larger than the noise figure: such an error
        cannot be told apart from the reference's own sampling noise. For the energy ratio the
        distance from 1 is compared."""
        return {
            "relative_l1": self.relative_l1 <= noise.relative_l1,
            "block_relative_l1": self.block_relative_l1 <= noise.block_relative_l1,
            "relative_rmse": self.relative_rmse <= noise.relative_rmse,
            "energy_ratio": abs(self.energy_ratio - 1.0) <= abs(noise.energy_ratio - 1.0),
            "hot_blocks": self.hot_blocks <= noise.hot_blocks,
            "dark_blocks": self.dark_blocks <= noise.dark_blocks,
        }


def surface_mask(depth_m: np.ndarray, far_m: float = 1e9) -> np.ndarray:
    """Pixels (h, w) bool that see a surface: finite depth nearer than far_m (Cycles writes
    1e10 for the background). depth_m : (h, w) or (h, w, 1), metres."""
    depth_m = np.asarray(depth_m)
    if depth_m.ndim == 3:
        depth_m = depth_m[:, :, 0]
    return np.isfinite(depth_m) & (depth_m < far_m)


def _checked(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    image = np.asarray(image, dtype=np.float64)
    if image.ndim != 3 or image.shape[:2] != mask.shape:
        raise ValueError(f"image shape {image.shape} does not fit mask shape {mask.shape}")
    return image


def block_sums(image: np.ndarray, mask: np.ndarray, block: int = BLOCK_PX) -> np.ndarray:
    """Sums over block x block tiles of the masked image, shape (ceil(h/block),
    ceil(w/block), c). Pixels outside the mask count as zero; the image is padded with zeros
    to whole blocks. (Sums rather than means: the relative figures are the same.)"""
    image = _checked(image, mask) * mask[:, :, None]
    h, w, c = image.shape
    ph, pw = -h % block, -w % block
    padded = np.pad(image, ((0, ph), (0, pw), (0, 0)))
    return padded.reshape((h + ph) // block, block, (w + pw) // block, block, c).sum(axis=(1, 3))


def compare(estimate: np.ndarray, reference: np.ndarray, mask: np.ndarray,
            block: int = BLOCK_PX) -> Comparison:
    """Error figures of `estimate` against `reference` over the masked pixels (see the module
    docstring). Raises ValueError if the reference holds no light there."""
    mask = np.asarray(mask, dtype=bool)
    estimate, reference = _checked(estimate, mask), _checked(reference, mask)
    b, g = estimate[mask], reference[mask]
    total = g.sum()
    if not np.isfinite(total) or total <= 0.0:
        raise ValueError("the reference image has no light on the surfaces the camera sees")
    blocks_b, blocks_g = block_sums(estimate, mask, block), block_sums(reference, mask, block)
    light_b, light_g = blocks_b.sum(axis=2), blocks_g.sum(axis=2)
    lit = light_g >= LIT_BLOCK_SHARE * light_g.mean()
    return Comparison(
        relative_l1=float(np.abs(b - g).sum() / total),
        block_relative_l1=float(np.abs(blocks_b - blocks_g).sum() / blocks_g.sum()),
        relative_rmse=float(np.sqrt(np.mean((b - g) ** 2)) / np.mean(g)),
        energy_ratio=float(b.sum() / total),
        hot_blocks=float(np.mean(light_b[lit] > SPOT_RATIO * light_g[lit])),
        dark_blocks=float(np.mean(light_b[lit] * SPOT_RATIO < light_g[lit])),
    )


FRAME_PX = 2
"""Pixels at the image's edge left out of inner_energy_ratio. Cycles' pixel filter takes
samples beyond the frame and EEVEE's film does not, so the two engines disagree there on
the same lights: on the Cornell box at 64 px the outermost pixel holds 2% of Cycles'
light and almost none of EEVEE's (docs/accuracy.md)."""


def inner_energy_ratio(image: np.ndarray, reference: np.ndarray, mask: np.ndarray,
                       frame_px: int = FRAME_PX) -> float:
    """sum(image) / sum(reference), images (h, w, 3), over the masked pixels (mask (h, w))
    at least frame_px from the image's edge; NaN where the reference holds no light there."""
    inner = np.zeros_like(np.asarray(mask, dtype=bool))
    inner[frame_px:inner.shape[0] - frame_px, frame_px:inner.shape[1] - frame_px] = True
    inner &= np.asarray(mask, dtype=bool)
    total = float(np.asarray(reference)[inner].sum())
    return float(np.asarray(image)[inner].sum()) / total if total > 0.0 else float("nan")


def display_scale(reference: np.ndarray, mask: np.ndarray, percentile: float = 99.0) -> float:
    """One exposure for every picture of a comparison: the given percentile of the
    reference's brightest channel over the masked pixels maps to 1 (1 if there is none)."""
    values = _checked(reference, mask)[mask].max(axis=1)
    scale = float(np.percentile(values, percentile)) if len(values) else 0.0
    return scale if np.isfinite(scale) and scale > 0.0 else 1.0


def to_display(image: np.ndarray, scale: float) -> np.ndarray:
    """Linear light (h, w, 3) to 8-bit sRGB (h, w, 3) uint8 after dividing by `scale`."""
    linear = np.clip(np.nan_to_num(np.asarray(image, dtype=np.float64) / scale), 0.0, 1.0)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear,
                    1.055 * np.power(linear, 1.0 / 2.4) - 0.055)
    return np.round(srgb * 255.0).astype(np.uint8)


def difference_image(estimate: np.ndarray, reference: np.ndarray, scale: float) -> np.ndarray:
    """|estimate - reference| per channel as 8-bit (h, w, 3) uint8: after dividing by the
    display `scale`, 0..DIFFERENCE_RANGE maps linearly to 0..255 (brighter: larger error)."""
    difference = np.abs(np.asarray(estimate, dtype=np.float64)
                        - np.asarray(reference, dtype=np.float64)) / scale
    return np.round(np.clip(np.nan_to_num(difference) / DIFFERENCE_RANGE, 0.0, 1.0)
                    * 255.0).astype(np.uint8)


def side_by_side(panels: list[np.ndarray], gap_px: int = 4, gap_value: int = 255) -> np.ndarray:
    """Panels (h, w, 3) uint8 of one height joined left to right with white gaps."""
    if not panels:
        raise ValueError("no panels to join")
    height = panels[0].shape[0]
    if any(panel.shape[0] != height for panel in panels):
        raise ValueError("panels must have the same height")
    gap = np.full((height, gap_px, 3), gap_value, dtype=np.uint8)
    joined = [part for panel in panels for part in (panel, gap)][:-1]
    return np.concatenate(joined, axis=1)
