"""The reduced plant: the stall-coupled segment plant with massless segments in the
pure play limit of their friction (:mod:`tsmdob.kernels.play`). It keeps what the
loop sees (the capstan hysteresis segment by segment, the stretch and its back-EMF,
the motor's electrics) and drops the chain's modes (11 kHz and up) and Dahl's
pre-sliding (nanometres), so one step is a scalar equation instead of a Newton solve
over the chain."""

from __future__ import annotations

from typing import final

from ..kernels.play import PlayStallPlant
from .model import COMMON_CHANNELS, SingleTendonPlant, StallDrive, register_plant_model

__all__ = ["ReducedStallPlant"]


@register_plant_model
@final
class ReducedStallPlant(StallDrive, SingleTendonPlant):
    """Stall coupling, massless segments, pure-play friction: the fast reduced plant. It is
    quasi-static, with play elements, so it has no smooth right-hand side
    (``ode_reference`` is False): check it against the full plant, coupling 'stall'."""

    name = "stall_reduced"
    channels = COMMON_CHANNELS
    full_model = "stall"
    kernel_type = PlayStallPlant

    def __init__(self, params):
        super().__init__(params)
        t, fr = self.params.tendon, self.params.friction
        for field, value, want in (("friction.model", fr.model, "dahl"), ("tendon.slack", t.slack, False),
                                   ("tendon.pretension_N", t.pretension_N, 0.0),
                                   ("environment", self.params.environment, None)):
            if value != want:
                raise ValueError(f"the reduced plant (coupling 'stall_reduced') models the paper's tendon only: "
                                 f"{field} must be {want!r}, got {value!r}; use coupling = 'stall'")
