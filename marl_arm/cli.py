"""The `marl-arm` command line.

    marl-arm envs                                   # the registered env ids and their spaces
    marl-arm demo                                   # the reference controllers, seeded
    marl-arm train --algo vdn --frames 60000 --out runs/vdn
    marl-arm train --algo vdn --frames 60000 --out runs/vdn --resume
    marl-arm eval runs/vdn --episodes 100
    marl-arm bench action-space --profile quick     # results/action-space/: table, plots
    marl-arm plot action-space                      # redraw them from runs.jsonl
    marl-arm misses action-space --row dqn --reference scripted   # the episodes each seed misses
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys

from marl_arm.demo import DemoConfig, run_demo


def _envs(_: argparse.Namespace) -> None:
    import gymnasium
    import pettingzoo

    from marl_arm.envs.registration import GYMNASIUM_IDS, PETTINGZOO_ID

    env = pettingzoo.make("parallel", PETTINGZOO_ID, obs_type="state")
    print(f"{PETTINGZOO_ID}  (PettingZoo, parallel and aec)")
    print(f"    agents {env.possible_agents}, each {env.action_space('joint_0')}")
    env.close()
    for env_id in GYMNASIUM_IDS:
        env = gymnasium.make(env_id, obs_type="state")
        print(f"{env_id}  (gymnasium)\n    action {env.action_space}")
        env.close()


def _add_dataclass_options(parser: argparse.ArgumentParser, config_class) -> None:
    """One `--option` per field of a frozen config dataclass, with its doc line as help."""
    import dataclasses

    for field in dataclasses.fields(config_class):
        flag = "--" + field.name.replace("_", "-")
        help_text = f"{field.metadata.get('help', '')} (default: {field.default})"
        if isinstance(field.default, bool):
            parser.add_argument(flag, dest=field.name, action=argparse.BooleanOptionalAction,
                                default=field.default, help=help_text)
        else:
            parser.add_argument(flag, dest=field.name, type=type(field.default),
                                default=field.default, help=help_text)


def _config_from(args: argparse.Namespace, config_class, skip=("command", "run")):
    import dataclasses

    names = {f.name for f in dataclasses.fields(config_class)}
    return config_class(**{k: v for k, v in vars(args).items() if k in names and k not in skip})


def _train(args: argparse.Namespace) -> None:
    import torch

    from marl_arm.provenance import bfloat16_native
    from marl_arm.trainers import TrainConfig, Trainer
    from marl_arm.trainers.train_options import given_options

    config = TrainConfig.from_options(**given_options(args, exclude=("resume",)))
    if config.device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {config.device!r} needs a CUDA GPU, and torch sees none on "
                         f"this machine: pass --device cpu")
    if config.precision == "bfloat16" and config.device == "cpu" and not bfloat16_native():
        print(f"marl-arm train: warning: this CPU ({torch.backends.cpu.get_cpu_capability()}) "
              "has no bfloat16 instructions (AVX-512 BF16 or AMX): --precision bfloat16 is "
              "emulated there, several times slower than float32", file=sys.stderr)
    final = Trainer(config, resume=args.resume).run()
    print(_format_eval(final))


def _eval(args: argparse.Namespace) -> None:
    from marl_arm.trainers.trainer import evaluate_agent, load_trained

    if args.filmstrip_seed is not None and not args.filmstrip:
        raise ValueError("--filmstrip-seed names the filmed episode: pass --filmstrip PNG too")
    if args.filmstrip_seed is not None and args.filmstrip_seed < 0:
        raise ValueError(f"--filmstrip-seed must be a non-negative integer, got "
                         f"{args.filmstrip_seed}")
    if args.filmstrip and not args.filmstrip.lower().endswith(".png"):
        raise ValueError(f"--filmstrip must be a path ending in .png, got {args.filmstrip!r}")
    config, agent = load_trained(args.run_dir)  # once, for the evaluation and the film
    print(_format_eval(evaluate_agent(agent, config, args.episodes)))
    if args.filmstrip:
        from marl_arm.filmstrip import film_run

        path = film_run(args.run_dir, args.filmstrip, args.filmstrip_seed, (config, agent))
        print(f"saved {path}")


def _bench(args: argparse.Namespace) -> None:
    from marl_arm.bench import BenchOptions, run_study
    from marl_arm.bench.runner import RunsDiverged

    options = BenchOptions(study=args.study, profile=args.profile, seeds=args.seeds,
                           workers=args.workers, ray_address=args.ray_address, out=args.out,
                           rows=tuple(args.rows) if args.rows else None,
                           rerun_stale=args.rerun_stale)
    command = shlex.join(["marl-arm", *args.argv])  # pastes back into a shell
    if args.plan:
        from marl_arm.bench import plan_jobs
        from marl_arm.bench.estimate import plan_summary

        for study in options.studies():
            jobs = plan_jobs(study, options.profile, options.seeds, options.out, options.rows)
            print(plan_summary(study, jobs, options.profile, options.out,
                               options.rerun_stale))
        return
    if args.status:
        from marl_arm.bench import plan_jobs
        from marl_arm.bench.status import status_summary

        for study in options.studies():
            jobs = plan_jobs(study, options.profile, options.seeds, options.out, options.rows)
            print(status_summary(study, jobs, options.profile))
        return
    diverged = []
    for study in options.studies():  # a study with diverged runs does not stop the next
        try:
            run_study(study, options, command)
        except RunsDiverged as error:
            if study == "sweep":  # the studies after it train with its picks
                raise
            diverged.append(str(error))
        print(f"{study}: {os.path.join(args.out, study, 'table.md')}"
              + _staleness(os.path.join(args.out, study)))
    if diverged:
        raise RunsDiverged("; ".join(diverged))


def _readme(args: argparse.Namespace) -> None:
    from marl_arm.bench.readme import sync_readme

    changed = sync_readme(args.root, check=args.check)
    for spec in changed:
        print(f"{'differs' if args.check else 'rewrote'}: {spec}")
    if not changed:
        print("README.md quotes every table as committed")
    elif args.check:
        sys.exit(1)


def _plot(args: argparse.Namespace) -> None:
    from marl_arm.bench.report import regenerate
    from marl_arm.bench.studies import STUDIES, get_study

    chosen = list(STUDIES) if args.study == "all" else [get_study(args.study, all_too=True).name]
    for study in chosen:
        study_dir = os.path.join(args.out, study)
        if args.study == "all" and not os.path.exists(os.path.join(study_dir, "meta.json")):
            print(f"{study}: not run yet (no {os.path.join(study_dir, 'meta.json')})")
            continue
        regenerate(study_dir)
        print(f"{study}: {os.path.join(study_dir, 'table.md')}, plots/"
              + _staleness(study_dir))


def _misses(args: argparse.Namespace) -> None:
    from marl_arm.bench.misses import format_report, miss_report
    from marl_arm.bench.records import read_runs
    from marl_arm.bench.studies import get_study

    study = get_study(args.study)
    if args.limit < 0:
        raise ValueError(f"--limit must be at least 0, got {args.limit}")
    report = miss_report(read_runs(os.path.join(args.out, study.name)), args.row,
                         args.evaluation, args.reference, study.baseline_columns,
                         dict(study.evaluations).get(args.evaluation))
    print(format_report(report, args.limit))


def _staleness(study_dir: str) -> str:
    """' (stale: why)' when the study's runs were trained with other code, else ''."""
    from marl_arm.bench.freshness import study_staleness

    reason = study_staleness(study_dir)
    return f" (stale: {reason})" if reason else ""


def _format_eval(result: dict) -> str:
    import math

    steps = result["mean_success_steps"]  # NaN (or null in JSON) when nothing succeeded
    steps = "-" if steps is None or math.isnan(steps) else f"{steps:.1f}"
    return (f"success {result['success_rate']:.1%} (95% CI {result['success_ci95_low']:.1%}"
            f"..{result['success_ci95_high']:.1%}) over {result['episodes']} episodes from seed "
            f"{result['first_seed']}; {steps} steps per success; "
            f"{result['seconds_per_task']:.3f} s per task; policy "
            f"{result['policy_ms_per_step']:.2f} ms per step")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="marl-arm", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    envs = commands.add_parser("envs", help="list the registered environment ids")
    envs.set_defaults(run=_envs)
    demo = commands.add_parser("demo", help="run the reference controllers on seeded episodes "
                                            "and save a filmstrip of one")
    _add_dataclass_options(demo, DemoConfig)
    demo.set_defaults(run=lambda args: run_demo(_config_from(args, DemoConfig)))
    from marl_arm.trainers.train_options import add_train_options

    train = commands.add_parser("train", help="train one algorithm; the run directory gets "
                                              "config.json, metrics, checkpoints")
    add_train_options(train)
    train.add_argument("--resume", action="store_true",
                       help="continue the run in --out from its checkpoint")
    train.set_defaults(run=_train)
    evaluate = commands.add_parser("eval", help="evaluate a run's checkpoint on held-out seeds")
    evaluate.add_argument("run_dir", help="a run directory (or its checkpoint.pt)")
    evaluate.add_argument("--episodes", type=int, default=100, help="episodes (default: 100)")
    evaluate.add_argument("--filmstrip", metavar="PNG",
                          help="also save one episode as the images the policy saw, one row "
                               "per camera")
    evaluate.add_argument("--filmstrip-seed", type=int, metavar="SEED",
                          help="the filmed episode's seed (default: the first evaluated one)")
    evaluate.set_defaults(run=_eval)
    _add_bench_parsers(commands)
    return parser


def _add_bench_parsers(commands) -> None:
    from marl_arm.bench.studies import PROFILES, STUDIES

    studies = [*STUDIES, "all"]
    bench = commands.add_parser("bench", help="run a study (or all) and write its table, "
                                              "plots and runs.jsonl under --out")
    bench.add_argument("study", help=f"one of {', '.join(studies)}")
    bench.add_argument("--profile", default="quick",
                       help=f"budget: {', '.join(PROFILES)} (default: quick)")
    bench.add_argument("--seeds", type=int, default=None,
                       help="training seeds per row (default: the profile's)")
    bench.add_argument("--workers", type=int, default=1,
                       help="runs in parallel as local processes (default: 1)")
    bench.add_argument("--ray-address", default=None,
                       help="run each job as a Ray task on this cluster ('local' starts one)")
    bench.add_argument("--out", default="results", help="results folder (default: results)")
    bench.add_argument("--rows", nargs="+", default=None, metavar="LABEL",
                       help="train only these rows of the study, by label (default: all); "
                            "the table it redraws keeps the other rows' finished runs")
    bench.add_argument("--rerun-stale", action="store_true",
                       help="also retrain the finished runs trained with other code than their "
                            "algorithm's current code (those a stale table names), each from "
                            "scratch; its old result is kept until the new one is written")
    looks = bench.add_mutually_exclusive_group()  # each prints instead of running
    looks.add_argument("--plan", action="store_true",
                       help="print the runs and frames it would train, and the hours they "
                            "would take at the speed committed runs measured; run nothing")
    looks.add_argument("--status", action="store_true",
                       help="print where each run stands (finished, stale, training with its "
                            "frames and last evaluation, diverged, interrupted), read from "
                            "the run directories; run nothing")
    bench.set_defaults(run=_bench)
    plot = commands.add_parser("plot", help="redraw a study's table and plots from its runs.jsonl")
    plot.add_argument("study", help=f"one of {', '.join(studies)}")
    plot.add_argument("--out", default="results", help="results folder (default: results)")
    plot.set_defaults(run=_plot)
    misses = commands.add_parser(
        "misses", help="which held-out episodes a row's seeds miss, and whether a baseline "
                       "misses them too (from runs.jsonl: every run meets the same episodes)")
    misses.add_argument("study", help=f"one of {', '.join(studies[:-1])}")
    misses.add_argument("--row", required=True, metavar="LABEL", help="a trained row's label")
    misses.add_argument("--evaluation", default="final",
                        help="'final' (the run's own training set, default) or the name of one "
                             "of the study's extra evaluations ('training objects')")
    misses.add_argument("--reference", default=None, metavar="BASELINE",
                        help="a baseline's label, with its columns where the label is "
                             "ambiguous ('scripted [trained_on=train]')")
    misses.add_argument("--limit", type=int, default=10,
                        help="most missed episodes listed (default: 10)")
    misses.add_argument("--out", default="results", help="results folder (default: results)")
    misses.set_defaults(run=_misses)
    readme = commands.add_parser("readme", help="rewrite the README's quoted tables from the "
                                                "committed results (bench/readme.py)")
    readme.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a quoted table differs from its file")
    readme.add_argument("--root", default=".", help="the repository (default: .)")
    readme.set_defaults(run=_readme)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    from marl_arm.locks import DirectoryBusy

    try:
        args.run(args)
    # One line, no traceback, for what the user can act on: a bad option or file (unreadable
    # checkpoints included), a full disk, a directory another process holds, a diverged loss.
    except (ValueError, TypeError, OSError, DirectoryBusy, FloatingPointError) as error:
        print(f"marl-arm {args.command}: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
