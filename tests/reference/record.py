"""Record the reference metrics of short seeded training runs:
`python tests/reference/record.py [CASE ...]` (every case when none is named).

`reference_runs.json` holds, per kind of CPU (`marl_arm.provenance.numerics_kind()`) and for
each tiny configuration that `tests/test_trainers.py` trains, the
run's `metrics.jsonl` rows (losses, epsilon, evaluations) and a fingerprint of its final weights.
The tests train the same configurations and require the same numbers, so a restructuring that
changes what a seeded run learns fails them. Re-record only when a change of the learning itself
is intended, and say so in the commit.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from reference.cases import REFERENCE_CASES, run_case  # noqa: E402


def main(names: list[str]) -> None:
    """Record `names` (every case when empty) on this kind of CPU, keeping the other cases'
    records and the other kinds'."""
    from marl_arm.provenance import numerics_kind

    path = os.path.join(HERE, "reference_runs.json")
    by_kind = {}
    if os.path.exists(path):
        with open(path) as stream:
            by_kind = json.load(stream)
    records = by_kind.setdefault(numerics_kind(), {}) if names else {}
    by_kind[numerics_kind()] = records
    unknown = sorted(set(names) - set(REFERENCE_CASES))
    if unknown:
        raise SystemExit(f"unknown cases {unknown}; choose from {sorted(REFERENCE_CASES)}")
    with tempfile.TemporaryDirectory() as scratch:
        for name in names or REFERENCE_CASES:
            flat = REFERENCE_CASES[name]
            records[name] = {"config": flat, **run_case(flat, os.path.join(scratch, name))}
            print(name, records[name]["weights"])
    with open(path, "w") as stream:
        json.dump(by_kind, stream, indent=1, sort_keys=True)
        stream.write("\n")


if __name__ == "__main__":
    main(sys.argv[1:])
