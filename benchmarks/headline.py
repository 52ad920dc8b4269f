"""The headline: the best learned controller against the paper's 92.37% success at ~32 steps a task.

    python benchmarks/learning.py --algos dqn vdn --frames 40000      # runs/learning/vdn (cube)
    marl-arm train --algo vdn --object-set train --frames 60000 --out runs/headline/vdn-train
    python benchmarks/headline.py runs/learning/vdn runs/headline/vdn-train --episodes 200

Each run's checkpoint is evaluated on `--episodes` episodes seeded from 1,000,000 (never used in
training) on the object set it trained on; a run trained on `train` objects is also evaluated on
the held-out `test` objects. Success rates come with their 95% Wilson interval.
"""
from __future__ import annotations

import argparse
import os
import sys

from marl_arm.atomic import write_json_atomic, write_text_atomic
from marl_arm.provenance import provenance
from marl_arm.trainers.checkpoint import load_checkpoint
from marl_arm.trainers.trainer import evaluate_agent, load_trained

PAPER_SUCCESS, PAPER_STEPS = 0.9237, 32


def evaluate_headline_run(run_dir: str, episodes: int) -> list[dict]:
    """One row per object set the run is evaluated on."""
    config, agent = load_trained(run_dir)
    counters = load_checkpoint(run_dir)["counters"]
    trained_on = config.env.object_set
    object_sets = [trained_on] + (["test"] if trained_on == "train" else [])
    rows = []
    for object_set in object_sets:
        result = evaluate_agent(agent, config.replace(object_set=object_set), episodes)
        rows.append({"run": run_dir, "algo": config.algo, "trained_on": trained_on,
                     "evaluated_on": object_set, "frames": counters["frames"],
                     "train_wall_s": counters["wall_s"], "train_config": config.to_dict(),
                     **{k: v for k, v in result.items() if not k.startswith("episode_")}})
    return rows


def markdown(record: dict) -> str:
    lines = [f"# Headline: learned controllers against the paper\n\n`{record['command']}`, "
             f"commit `{record['git_commit']}`, {record['utc']}, {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores). State observations, 3 joints. The "
             f"paper: {PAPER_SUCCESS:.2%} success at about {PAPER_STEPS} steps a task.\n",
             "| algo | trained on | evaluated on | frames | training (min) | success | 95% CI | "
             "steps per success | beats the paper |", "|---|---|---|---|---|---|---|---|---|"]
    for r in record["rows"]:
        beats = r["success_ci95_low"] > PAPER_SUCCESS and r["mean_success_steps"] <= PAPER_STEPS
        point = r["success_rate"] >= PAPER_SUCCESS and r["mean_success_steps"] <= PAPER_STEPS
        verdict = "yes (CI above)" if beats else ("point estimate only" if point else "no")
        lines.append(f"| {r['algo']} | {r['trained_on']} | {r['evaluated_on']} | {r['frames']} "
                     f"| {r['train_wall_s'] / 60:.1f} | {r['success_rate']:.3f} | "
                     f"[{r['success_ci95_low']:.3f}, {r['success_ci95_high']:.3f}] | "
                     f"{r['mean_success_steps']:.1f} | {verdict} |")
    lines.append(f"\n{record['rows'][0]['episodes']} episodes per row, seeded from "
                 f"{record['rows'][0]['first_seed']}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories (marl-arm train --out)")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per evaluation")
    parser.add_argument("--out", default="results/headline", help="folder for the results")
    args = parser.parse_args()
    rows = [row for run in args.runs for row in evaluate_headline_run(run, args.episodes)]
    record = {"command": "python " + " ".join(sys.argv), "rows": rows, **provenance()}
    write_json_atomic(os.path.join(args.out, "summary.json"), record)
    write_text_atomic(os.path.join(args.out, "summary.md"), markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
