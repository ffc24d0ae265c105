"""Robust stability: polynomial families, uncertainty sets (Assumption 1) and the
verdicts of Theorem 1 over the whole set."""

from .polynomials import (
    FamilyVerdict,
    SegmentVerdict,
    hurwitz_matrix,
    interval_is_hurwitz,
    is_hurwitz,
    kharitonov_polynomials,
    polytope_is_hurwitz,
    segment_is_hurwitz,
    stability_interval,
)
from .theorem1 import (
    RobustVerdict,
    TauStar,
    Theorem1Report,
    check_theorem1,
    design_q_filter,
    qfilter_admissible,
    robustly_stable,
    tau_star,
)
from .uncertainty import (
    PHYSICAL_PARAMETERS,
    Assumption1,
    CoefficientUncertainty,
    Interval,
    PhysicalUncertainty,
    dynamic_model_polys,
    first_order_uncertainty,
)

__all__ = ["is_hurwitz", "hurwitz_matrix", "kharitonov_polynomials", "interval_is_hurwitz",
           "segment_is_hurwitz", "stability_interval", "polytope_is_hurwitz", "FamilyVerdict",
           "SegmentVerdict", "Interval", "CoefficientUncertainty", "PhysicalUncertainty",
           "Assumption1", "PHYSICAL_PARAMETERS", "first_order_uncertainty", "dynamic_model_polys",
           "Theorem1Report", "check_theorem1", "RobustVerdict", "robustly_stable", "TauStar",
           "tau_star", "design_q_filter", "qfilter_admissible"]
