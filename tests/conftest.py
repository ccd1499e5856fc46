"""Test-suite settings shared by every test directory.

Property tests (hypothesis) are derandomized by default: the same examples on every machine and
every run, so that CI on a fresh clone (no example database) sees what a developer saw, and a
failure is reproducible. No deadline: the machines are shared and a slow example is not a bug.
``HYPOTHESIS_PROFILE=explore`` draws new random examples (run it when changing the engines)."""
import os

from hypothesis import settings

settings.register_profile("fingersim", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fingersim"))
