"""Makes the scripts in `benchmarks/` importable from the tests (they are not a package)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))

from grasp_reliability import grasp_success_rate  # noqa: E402

__all__ = ["grasp_success_rate"]
