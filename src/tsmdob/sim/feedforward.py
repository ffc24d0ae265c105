"""The capstan feedforward and the inverse hysteresis, re-exported from the control layer
where they live (:mod:`tsmdob.control.feedforward`), so that ``tsmdob.sim.feedforward``
keeps working."""

from ..control.feedforward import CapstanFeedforward, HysteresisInverse, branch_state

__all__ = ["CapstanFeedforward", "HysteresisInverse", "branch_state"]
