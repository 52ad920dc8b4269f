"""Retrain a run from its `config.json` and log a fingerprint of every collected batch, to tell a
run that parts from another in its data (the env) from one that parts in its updates (torch).

    python benchmarks/batch_hashes.py RUN/config.json --until 2600 --out /tmp/rerun --log a.jsonl
    python benchmarks/batch_hashes.py --compare a.jsonl b.jsonl

Each line of `--log` is one collected batch: `frames` (after it), `batch` (SHA-256 of every key
and value of the collected tensordict, 16 hex digits), `max_abs` (its largest finite |value|),
`nonfinite` (its keys holding NaN or inf), then `losses` (each update's loss on it, for
algorithms whose `update` takes one minibatch: the Q-learners), `loss` (the logged mean) and
`params` (SHA-256 of the learner's parameters after its updates). Two seeded runs of one config
agree on every line until the first place they part; `--compare` prints that place.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys

import torch
from tensordict import TensorDictBase

from marl_arm.trainers import Trainer
from marl_arm.trainers.config import TrainConfig


def tensordict_digest(data: TensorDictBase) -> str:
    """SHA-256 of `data`'s keys and values in key order, 16 hex digits."""
    digest = hashlib.sha256()
    for key in sorted(data.keys(True, True), key=str):
        digest.update(str(key).encode() + data.get(key).detach().contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def parameters_digest(module: torch.nn.Module) -> str:
    """SHA-256 of `module`'s parameters in order, 16 hex digits."""
    digest = hashlib.sha256()
    for parameter in module.parameters():
        digest.update(parameter.detach().contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def value_summary(data: TensorDictBase) -> tuple[list[str], float]:
    """(keys of `data` holding NaN or inf, the largest finite |value| of its float keys)."""
    floats = [key for key in data.keys(True, True) if data.get(key).is_floating_point()]
    nonfinite = [str(key) for key in floats if not torch.isfinite(data.get(key)).all()]
    finite = [data.get(key)[torch.isfinite(data.get(key))].abs() for key in floats]
    return nonfinite, max((float(v.max()) for v in finite if v.numel()), default=0.0)


def log_batches(config: TrainConfig, until: int, log_path: str) -> int:
    """Train `config` (from scratch, into `config.out`) until `until` frames, logging each
    batch to `log_path`; returns the frames trained."""
    trainer = Trainer(config)
    learn, agent = trainer._learn, trainer.agent
    update = getattr(agent, "update", None)
    losses: list[float] = []
    if update is not None:
        def logged_update(minibatch, optimizer):
            losses.append(update(minibatch, optimizer))
            return losses[-1]
        agent.update = logged_update

    class Done(Exception):
        pass

    with open(log_path, "w") as log:
        def logged_learn(batch: TensorDictBase) -> dict:
            nonfinite, max_abs = value_summary(batch)
            row = {"frames": trainer.counters["frames"], "batch": tensordict_digest(batch),
                   "max_abs": max_abs, "nonfinite": nonfinite}
            losses.clear()
            result = learn(batch)
            row.update(losses=list(losses), loss=result["loss"],
                       params=parameters_digest(agent.loss))
            log.write(json.dumps(row) + "\n")
            log.flush()
            if trainer.counters["frames"] >= until:
                raise Done
            return result

        trainer._learn = logged_learn
        try:
            trainer.run()
        except Done:
            pass
    return trainer.counters["frames"]


def first_difference(path_a: str, path_b: str) -> str:
    """Where two `--log` files part: the first batch whose data, losses or parameters differ."""
    with open(path_a) as a, open(path_b) as b:
        for row_a, row_b in zip(map(json.loads, a), map(json.loads, b)):
            parted = [key for key in ("batch", "losses", "params") if row_a[key] != row_b[key]]
            if parted:
                return f"they part at the batch ending at frame {row_a['frames']}: {parted}"
    return "no difference over the batches both logged"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", help="a run's config.json")
    parser.add_argument("--until", type=int, default=2600, help="frames to train")
    parser.add_argument("--out", help="the rerun's run directory (replaced)")
    parser.add_argument("--log", help="where to write the batch log (JSON lines)")
    parser.add_argument("--compare", nargs=2, metavar="LOG", help="two logs to compare")
    args = parser.parse_args()
    if args.compare:
        print(first_difference(*args.compare))
        return
    if not (args.config and args.out and args.log):
        parser.error("give a config.json, --out and --log (or --compare A B)")
    if args.until < 1:
        parser.error(f"--until must be at least 1, got {args.until}")
    with open(args.config) as stream:
        config = TrainConfig.from_dict({**json.load(stream), "out": args.out})
    shutil.rmtree(args.out, ignore_errors=True)
    frames = log_batches(config, args.until, args.log)
    print(f"{frames} frames; batches logged to {args.log}", file=sys.stderr)


if __name__ == "__main__":
    main()
