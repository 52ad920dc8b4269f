"""The `marl-arm` command line.

    marl-arm envs                      # the registered env ids and their spaces
    marl-arm demo                      # the reference controllers on a few seeded episodes
"""
from __future__ import annotations

import argparse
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
        parser.add_argument(flag, dest=field.name, type=type(field.default),
                            default=field.default,
                            help=f"{field.metadata.get('help', '')} (default: {field.default})")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="marl-arm", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    envs = commands.add_parser("envs", help="list the registered environment ids")
    envs.set_defaults(run=_envs)
    demo = commands.add_parser("demo", help="run the reference controllers on seeded episodes "
                                            "and save a filmstrip of one")
    _add_dataclass_options(demo, DemoConfig)
    demo.set_defaults(run=lambda args: run_demo(DemoConfig(**{
        k: v for k, v in vars(args).items() if k not in ("command", "run")})))
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (ValueError, TypeError) as error:
        print(f"marl-arm {args.command}: error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
