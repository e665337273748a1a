"""The tunables of :func:`pennaview.measurement.measure`: one frozen default set for every device."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MeasureParams"]


@dataclass(frozen=True)
class MeasureParams:
    """Every tunable of the measurement, with its unit in its name.

    One default set serves every data set (the benchmark and the real-data test use it as is).
    Sizes in ``*_work_px`` are at the reduced working resolution, whose longer side is
    ``work_size_px``; fractions are of the region's or the muscle's height.

    Examples
    --------
    >>> MeasureParams().work_size_px
    256
    >>> MeasureParams(work_size_px=192).work_size_px
    192
    """

    # working resolution: the region is resized (INTER_AREA) so its longer side is this long
    work_size_px: int = 256
    # aponeuroses: horizontal-ridge filter scales and the near-horizontal line search
    apo_sigma_x_work_px: float = 6.0
    apo_sigma_y_work_px: float = 2.0
    apo_max_angle_deg: float = 16.0
    apo_angle_step_deg: float = 0.5
    apo_strips: int = 16
    apo_candidates: int = 8
    apo_min_separation_frac: float = 0.05
    min_thickness_frac: float = 0.2
    # choosing the pair: share of all ridge evidence a band row must beat, weight of band strength
    pair_tau: float = 0.1
    pair_band_weight: float = 0.15
    # first orientation estimate: rows left out at the top and bottom of the region
    pre_margin_frac: float = 0.1
    # ... and bands at least this strong (relative to the strongest) with this half-width
    pre_band_frac: float = 0.2
    pre_band_halfwidth_work_px: float = 6.0
    # fascicles: ridge scale, band margin, orientation range, spectral Hough
    fas_sigma_work_px: float = 1.5
    fas_margin_frac: float = 0.08
    fas_min_angle_deg: float = 3.0
    fas_max_angle_deg: float = 75.0
    fas_r_lo: float = 0.04
    fas_r_hi: float = 0.35
    fas_bin_deg: float = 0.25
    fas_smooth_deg: float = 1.0
    fas_refine_half_deg: float = 2.0
    window_sigma_work_px: float = 4.0
    n_sub_regions: int = 3
    # the band's spectrum overrides the pair's direction only with at least this margin (0..1)
    direction_override_margin: float = 0.3
    # quality below which a warning is given
    low_quality: float = 0.3
