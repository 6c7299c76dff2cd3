"""Configuration of the appearance descriptor the tracker and the identifier share."""

from __future__ import annotations

from dataclasses import dataclass

from common.config.loader import setting


@dataclass(frozen=True)
class AppearanceSection:
    """Colour histograms of a person's head/hair, torso and legs, plus height, and the distance between two.

    Pixels are binned as the identifier's colour model bins them (its ``saturation_min`` and ``value_min``
    gate hue against brightness), with this section's own bin counts."""

    head: tuple[float, float, float, float] = setting(
        (0.30, 0.00, 0.70, 0.13), ge=0.0, le=1.0, doc="Head/hair region as fractions of the box: u_min, v_min, u_max, v_max")
    torso: tuple[float, float, float, float] = setting(
        (0.25, 0.18, 0.75, 0.50), ge=0.0, le=1.0, doc="Torso region as fractions of the box")
    legs: tuple[float, float, float, float] = setting(
        (0.28, 0.56, 0.72, 0.92), ge=0.0, le=1.0, doc="Legs region as fractions of the box")
    grid: tuple[int, int] = setting((8, 10), ge=1, le=64, unit="samples",
                                    doc="Each region is sampled on this many columns, rows of pixels")
    hue_bins: int = setting(12, ge=2, le=180, doc="Hue bins of the chromatic pixels")
    value_bins: int = setting(16, ge=2, le=256, doc="Brightness bins of the achromatic pixels (dark clothes differ in shade)")
    min_coverage: float = setting(0.5, gt=0.0, le=1.0,
                                  doc="A region counts only if at least this share of its samples is in the image and "
                                      "not covered by a nearer person's box")
    weights: tuple[float, float, float] = setting(
        (0.5, 1.0, 1.0), ge=0.0, le=10.0, doc="Weights of the head, torso and legs distances in the combined distance")
    height_weight: float = setting(0.5, ge=0.0, le=10.0, doc="Weight of the height difference in the combined distance")
    power: float = setting(2.0, ge=1.0, le=8.0,
                           doc="The regions' and height's distances are combined by this power mean (1 = mean; "
                               "2 = root mean square: one wholly different region, another shirt, weighs more)")
    height_scale_m: float = setting(0.15, gt=0.0, le=2.0, unit="m",
                                    doc="A height difference this large counts as fully different (distance 1)")
    rate: float = setting(0.1, gt=0.0, le=1.0,
                          doc="A track's running descriptor takes this share of each new sighting's region histograms")

    def __post_init__(self) -> None:
        for name in ("head", "torso", "legs"):
            u0, v0, u1, v1 = getattr(self, name)
            if not (u0 < u1 and v0 < v1):
                raise ValueError(f"{name} = {list(getattr(self, name))}: needs u_min < u_max and v_min < v_max")

    @property
    def parts(self) -> tuple[tuple[float, float, float, float], ...]:
        return (self.head, self.torso, self.legs)
