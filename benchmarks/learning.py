"""Does it learn? Train algorithms on the state task and record their learning curves.

    python benchmarks/learning.py --algos dqn vdn --frames 60000      # writes results/learning/

Each algorithm trains with `TrainConfig` defaults (3 joints, `object_set` cube, state
observations, shaped reward) plus `--frames` and `--seed`, evaluating every `--eval-every` frames
on 20 episodes seeded from 1,000,000 (never used in training), then once more on `--final-episodes`
episodes. The runs are kept in `--runs`; the summary, curves and plot go to `--out`.
"""
from __future__ import annotations

import argparse
import os
import sys

from marl_arm.atomic import write_json_atomic, write_text_atomic
from marl_arm.provenance import provenance
from marl_arm.trainers import TrainConfig, Trainer
from marl_arm.trainers.metrics import read_metrics
from marl_arm.trainers.trainer import evaluate_run


def train_and_evaluate(algo: str, args: argparse.Namespace) -> dict:
    """One run of `algo`; returns its final evaluation and learning curve."""
    config = TrainConfig(algo=algo, frames=args.frames, seed=args.seed,
                         eval_every=args.eval_every, out=os.path.join(args.runs, algo))
    trainer = Trainer(config, resume=True)
    if trainer.counters["frames"] > config.frames:
        raise ValueError(f"{config.out} holds a run of {trainer.counters['frames']} frames, "
                         f"more than --frames {config.frames}: use another --runs folder")
    trainer.run()
    final = evaluate_run(config.out, args.final_episodes)
    rows = read_metrics(config.out)
    curve = [{"frames": r["frames"], "wall_s": r["wall_s"], "success_rate": r["success_rate"]}
             for r in rows if r["kind"] == "eval"]
    return {"algo": algo, "config": config.to_dict(), "final": final, "curve": curve,
            "wall_s": rows[-1]["wall_s"]}


def plot_curves(results: list[dict], path: str) -> None:
    """Success rate against frames and against wall clock, one line per algorithm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (by_frames, by_time) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for result in results:
        curve = result["curve"]
        by_frames.plot([p["frames"] for p in curve], [p["success_rate"] for p in curve],
                       marker="o", label=result["algo"])
        by_time.plot([p["wall_s"] / 60 for p in curve], [p["success_rate"] for p in curve],
                     marker="o", label=result["algo"])
    by_frames.set_xlabel("environment frames")
    by_time.set_xlabel("wall clock (minutes, 2-core CPU)")
    by_frames.set_ylabel("evaluation success rate (20 held-out seeds)")
    for axis in (by_frames, by_time):
        axis.axhline(0.8, color="grey", linestyle=":", linewidth=1)
        axis.set_ylim(-0.02, 1.02)
        axis.grid(alpha=0.3)
    by_frames.legend()
    figure.suptitle("Learning on the state task (3 joints, cube, shaped reward)")
    figure.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    temp = path + ".tmp.png"
    figure.savefig(temp, dpi=110)
    os.replace(temp, path)
    plt.close(figure)


def markdown(record: dict) -> str:
    lines = [f"# Learning on the state task\n\n`{record['command']}`, seed {record['seed']}, "
             f"commit `{record['git_commit']}`, {record['utc']}, {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores).\n",
             "| algo | frames | wall clock (min) | success (final eval) | 95% CI "
             "| steps per success | policy ms/step |", "|---|---|---|---|---|---|---|"]
    for r in record["results"]:
        f = r["final"]
        lines.append(f"| {r['algo']} | {r['config']['frames']} | {r['wall_s'] / 60:.1f} | "
                     f"{f['success_rate']:.2f} | [{f['success_ci95_low']:.2f}, "
                     f"{f['success_ci95_high']:.2f}] | {f['mean_success_steps']:.1f} | "
                     f"{f['policy_ms_per_step']:.2f} |")
    lines.append(f"\nFinal evaluation: {record['results'][0]['final']['episodes']} episodes seeded "
                 f"from {record['results'][0]['final']['first_seed']}. Curves: "
                 f"`plots/learning_curves.png`.\n")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=["dqn", "vdn"], help="algorithms to train")
    parser.add_argument("--frames", type=int, default=60_000, help="frames per algorithm")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument("--eval-every", type=int, default=10_000, help="frames between evals")
    parser.add_argument("--final-episodes", type=int, default=100, help="final eval episodes")
    parser.add_argument("--runs", default="runs/learning", help="run directories")
    parser.add_argument("--out", default="results/learning", help="summary and plot folder")
    args = parser.parse_args()
    results = [train_and_evaluate(algo, args) for algo in args.algos]
    record = {"command": "python " + " ".join(sys.argv), "seed": args.seed,
              "results": results, **provenance()}
    write_json_atomic(os.path.join(args.out, "summary.json"), record)
    plot_curves(results, os.path.join(args.out, "plots", "learning_curves.png"))
    write_text_atomic(os.path.join(args.out, "summary.md"), markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
