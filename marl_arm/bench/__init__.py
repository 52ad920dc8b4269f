"""The benchmark harness: studies declared as data, a runner, tables, plots (`marl-arm bench`)."""
from marl_arm.bench.runner import BenchOptions, plan_jobs, run_study
from marl_arm.bench.studies import PROFILES, STUDIES

__all__ = ["PROFILES", "STUDIES", "BenchOptions", "plan_jobs", "run_study"]
