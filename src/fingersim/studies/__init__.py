"""Whole studies, above the API that runs one case: the regime map of the lumped finger, the
skin-recovery study of the FE fingertip, and the demo that runs both (``make demo``). Each is a
sweep (:mod:`fingersim.sweep`) of validated cases."""
