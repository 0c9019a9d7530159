"""Controllers: the RISE + adaptive core of the paper."""

from .rise import PAPER_DEAD_BAND, RiseController, RiseGains, sgn

__all__ = ["RiseController", "RiseGains", "sgn", "PAPER_DEAD_BAND"]
