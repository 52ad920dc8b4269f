"""How often each verdict rule calls a difference between two rows, when there is none and when
there is one.

    python benchmarks/verdict_calibration.py            # results/verdicts/calibration.md

Each trial draws two rows of `n` seeds the way a study's runs come out: each seed's true
success rate from one Beta distribution (mean 0.85, the spread of the state studies' seeds),
lowered by `shift` for row Y, and its held-out evaluation as 100 episodes of it. Every rule is
asked whether X is better or worse than Y (a "call": "holds" or "reversed"):

- bootstrap P interval: the 95% interval of rliable's probability of improvement excludes 0.5
  (the harness's verdict before this measurement);
- both bootstrap intervals: that, and the IQM difference's interval on the same side of 0;
- the verdict (`bench.verdicts.verdict_word`): both, and the permutation test's p below 0.05.

At `shift` 0 a call is a false one (a two-sided 5% rule should make at most 5%); at a shift, the
share of calls (for X) is the rule's power. Trials are seeded: the same arguments give the same
table. Nothing is trained; a few minutes of arithmetic.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

SUCCESS_BETA = (17.0, 3.0)  # a seed's true success rate: mean 0.85, sd about 0.08
EPISODES = 100  # a run's held-out evaluation
RULES = ("bootstrap P interval", "both bootstrap intervals", "the verdict")


def calls(x: np.ndarray, y: np.ndarray) -> dict:
    """rule -> +1 (X better), -1 (Y better) or 0 (no call) on one pair of rows."""
    from marl_arm.bench.stats import improvement_p_value, iqm_difference, probability_of_improvement
    from marl_arm.bench.verdicts import verdict_word

    _, p_low, p_high = probability_of_improvement(x, y)
    _, d_low, d_high = iqm_difference(x, y)
    side = 1 if p_low > 0.5 else -1 if p_high < 0.5 else 0
    both = side if (side == 1 and d_low > 0) or (side == -1 and d_high < 0) else 0
    word = verdict_word(improvement_p_value(x, y), p_low, p_high, (d_low, d_high))
    return dict(zip(RULES, (side, both, {"holds": 1, "reversed": -1}.get(word, 0))))


def measure(seeds: int, shift: float, trials: int, rng: np.random.Generator) -> dict:
    """rule -> share of `trials` with a call for X (any call, at shift 0)."""
    counts = dict.fromkeys(RULES, 0)
    for _ in range(trials):
        rates = rng.beta(*SUCCESS_BETA, size=(2, seeds))
        rates[1] = np.clip(rates[1] - shift, 0.0, 1.0)
        x, y = rng.binomial(EPISODES, rates) / EPISODES
        for rule, call in calls(x, y).items():
            counts[rule] += call != 0 if shift == 0 else call == 1
    return {rule: count / trials for rule, count in counts.items()}


def markdown(record: dict) -> str:
    lines = ["# How often a verdict rule calls a difference", "",
             f"`{record['command']}` at commit `{record['git_commit']}`, {record['utc']}, "
             f"{record['machine']['cpu']}; numpy {record['versions']['numpy']}, rliable "
             f"{record['versions'].get('rliable', '?')}.", "",
             f"Two rows of `seeds` runs each, {record['trials']} seeded trials a line: each run's "
             f"true success rate from Beta{SUCCESS_BETA} (mean 0.85), row Y's lowered by "
             f"`shift`, its evaluation {EPISODES} episodes. At shift 0 the share is of false "
             f"calls (\"holds\" or \"reversed\" between rows drawn alike; a 5% rule makes at "
             f"most 0.05); at a shift, of calls for X (the rule's power).", "",
             "| seeds a row | shift | " + " | ".join(RULES) + " |",
             "|---|---|" + "---|" * len(RULES)]
    for row in record["rows"]:
        lines.append(f"| {row['seeds']} | {row['shift']:g} | "
                     + " | ".join(f"{row['shares'][rule]:.3f}" for rule in RULES) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[3, 5],
                        help="runs a row (default: 3 5)")
    parser.add_argument("--shifts", nargs="+", type=float, default=[0.0, 0.08],
                        help="how much lower row Y's true success rates are (0: no difference)")
    parser.add_argument("--trials", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0, help="seed of the trials' draws")
    parser.add_argument("--out", default="results/verdicts")
    args = parser.parse_args()
    for name in ("seeds", "trials"):
        values = getattr(args, name)
        if min(values if isinstance(values, list) else [values]) < 1:
            parser.error(f"--{name} must be positive, got {values}")
    from tqdm import tqdm

    from marl_arm.atomic import write_record
    from marl_arm.provenance import package_versions, provenance

    rng = np.random.default_rng(args.seed)
    rows = []
    for seeds in args.seeds:
        for shift in tqdm(args.shifts, desc=f"{seeds} seeds a row", unit="shift"):
            rows.append({"seeds": seeds, "shift": shift,
                         "shares": measure(seeds, shift, args.trials, rng)})
    origin = provenance()
    origin["versions"] = {**origin["versions"], **package_versions(("rliable",))}
    record = {"command": "python " + shlex.join(sys.argv), "trials": args.trials,
              "seed": args.seed, "rows": rows, **origin}
    path = write_record(args.out, "calibration", record, markdown(record))
    print(markdown(record), f"written: {path}", sep="\n")


if __name__ == "__main__":
    main()
