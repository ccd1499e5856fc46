"""Sensing in a viscoelastic skin: undoing the skin's delay on an embedded sensor's strain.

:mod:`fingersim.sensing.compensate` holds the causal compensation filter (the inverse of the
1D Prony solid's creep, one exact recursion per sample), its forward model, its noise gain and the
static calibration. See docs/sensing.md.
"""
from __future__ import annotations

from fingersim.sensing.compensate import (Compensator, calibrate, creep, high_frequency_gain, impulse_response,
                                          noise_gain, prony_ratios)

__all__ = ["Compensator", "calibrate", "creep", "high_frequency_gain", "impulse_response", "noise_gain",
           "prony_ratios"]
