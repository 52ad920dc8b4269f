"""The training loop shared by every algorithm: env -> policy -> collector -> buffer -> loss.

A run directory holds `config.json`, `metrics.jsonl`, `tensorboard/`, `checkpoint.pt` (written
atomically at every evaluation) and `final_eval.json`. Starting a run in a directory that holds a
checkpoint needs `resume=True`, which continues from its counters.

Training is cut into segments at the checkpoints: each segment starts a fresh collector whose
envs (`num_envs` in each of `workers` processes, one `ArmGraspBatchEnv` each) are seeded
`seed * 1000 + (segment * workers + worker) * num_envs + env` (`collector_env_seeds`). A run
resumed from a checkpoint therefore continues exactly as the uninterrupted run would have (same
episodes, same RNG, same buffer), and gives the same evaluations.
"""
from __future__ import annotations

import functools
import math
import os
import random
import time

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from marl_arm.atomic import write_json_atomic
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.evaluation import evaluate_policy
from marl_arm.locks import claim
from marl_arm.models.standardize import STATISTICS, Standardize, observing
from marl_arm.trainers.algorithms import Algorithm
from marl_arm.trainers.batched_env import ArmGraspBatchEnv
from marl_arm.trainers.checkpoint import (
    PREVIOUS_NAME,
    CheckpointError,
    buffer_state,
    has_checkpoint,
    load_buffer_state,
    load_checkpoint,
    load_resumable,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from marl_arm.trainers.config import TrainConfig
from marl_arm.trainers.faces import LearnedPolicy
from marl_arm.trainers.metrics import MetricsLog
from marl_arm.trainers.normalization import state_statistics


def build_agent(config: TrainConfig) -> Algorithm:
    """The `Algorithm` of `config.algo`, its specs read from a probe env.

    The state statistics come from a seeded random rollout (for state observations, for the
    proprioception of `pixels_proprio`, and for an algorithm that reads `state()`); they are
    buffers of the networks, so checkpoints keep them.
    """
    algorithm_class = config.algorithm_class
    env = ArmGraspBatchEnv(config.face, config.env, [training_seed(config, 0)],
                           with_state=algorithm_class.collects_state(config))
    needs_stats = config.env.obs_type != "pixels" or algorithm_class.needs_state
    stats = state_statistics(config) if needs_stats else None
    agent = algorithm_class(config, env, stats)
    env.close()
    agent.loss.to(config.device)
    return agent


def training_seed(config: TrainConfig, index: int) -> int:
    """The seed of training env `index`: `seed * 1000 + index`, below every evaluation seed
    (`TrainConfig` keeps training seeds under 1,000,000 and evaluation seeds above)."""
    return config.seed * 1000 + index


def collector_env_seeds(config: TrainConfig, segment: int, worker: int) -> list[int]:
    """The seeds of the `num_envs` envs of collector process `worker` in checkpoint segment
    `segment`: consecutive training seeds, each env's its own."""
    first = (segment * config.workers + worker) * config.num_envs
    return [training_seed(config, first + i) for i in range(config.num_envs)]


def _seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def _seeded_batch_env(face: str, env_config, seeds: list[int],
                      with_state: bool) -> ArmGraspBatchEnv:
    """A collector process's envs, its RNGs seeded first from its envs' first seed: the
    policy's exploration draws there, so an unseeded process would give other episodes at
    every run, and a resumed segment others than the uninterrupted run's."""
    _seed_everything(seeds[0])
    return ArmGraspBatchEnv(face, env_config, seeds, with_state=with_state)


class TrainingDiverged(FloatingPointError):
    """The loss became NaN or infinite; the run stopped."""


class Trainer:
    """Trains `config.algo` and evaluates it on seeds disjoint from training."""

    def __init__(self, config: TrainConfig, resume: bool = False):
        self.config = config
        self._claim = claim(config.out)  # one process per run directory (DirectoryBusy)
        if has_checkpoint(config.out) and not resume:
            self._claim.release()
            raise ValueError(f"{config.out} already holds a run; pass resume=True (--resume) "
                             f"to continue it, or choose another out directory")
        use_torch_threads(config)
        _seed_everything(config.seed)
        self.agent = build_agent(config)
        # fused: one kernel for every parameter, 0.11 ms a step of the MLP's instead of 0.29 at
        # one thread; the update is the learner's hot path (`benchmarks/train_profile.py`)
        self.optimizer = torch.optim.Adam(self.agent.loss.parameters(), lr=config.lr,
                                          fused=True)
        self.buffer = self.agent.buffer
        self.counters = {"frames": 0, "updates": 0, "batches": 0, "starts": 0, "segments": 0,
                         "next_eval": config.eval_every, "wall_s": 0.0}
        if resume and has_checkpoint(config.out):
            try:
                self._restore(load_resumable(config.out))
            except BaseException:
                self._claim.release()
                raise
        write_json_atomic(os.path.join(config.out, "config.json"), config.to_dict())
        self.metrics = MetricsLog(config.out)
        self.metrics.truncate_after(self.counters["frames"])
        self.eval_env = ArmGraspEnv(**vars(config.env))
        self.keys = self.agent.keys
        self.last_eval: dict | None = None
        self._envs: ArmGraspBatchEnv | None = None  # the collector's envs, with workers == 1

    # -- pieces -------------------------------------------------------------------------
    def _make_collector(self):
        config, segment = self.config, self.counters["segments"]
        with_state = config.algorithm_class.collects_state(config)
        # No policy here is recurrent, so the env needs no `InitTracker` or primer from it
        # (left unset, TorchRL 0.14 warns at every collector start that 0.15 will add one).
        common = {"frames_per_batch": config.frames_per_batch, "total_frames": -1,
                  "auto_register_policy_transforms": False}
        if config.device != "cpu":  # on the CPU the casts would copy every step's data twice
            common.update(policy_device=config.device, storing_device="cpu")
        if config.workers == 1:
            # The envs live as long as the trainer and are reseeded at each segment: building
            # them loads their URDFs (about 0.1 s an env), and a reseeded env gives the
            # episodes a fresh one would (tests/test_batched_env.py).
            seeds = collector_env_seeds(config, segment, 0)
            if self._envs is None:
                self._envs = ArmGraspBatchEnv(config.face, config.env, seeds,
                                              with_state=with_state)
            else:
                self._envs.reseed(seeds)
            return Collector(self._envs, self.agent.collector_policy, **common)
        env_fns = [functools.partial(_seeded_batch_env, config.face, config.env,
                                     collector_env_seeds(config, segment, w), with_state)
                   for w in range(config.workers)]
        collector_class = MultiAsyncCollector if config.async_collection else MultiSyncCollector
        return collector_class(env_fns, self.agent.collector_policy, **common)

    # -- learning -----------------------------------------------------------------------
    def _learn(self, batch: TensorDictBase) -> dict:
        data = self.agent.process_batch(batch).reshape(-1)
        losses = self.agent.learn(data, self.optimizer)
        self._update_statistics(data)
        self.counters["updates"] += len(losses)
        # None: no update yet (the buffer holds less than a batch), told apart from a NaN loss
        return {"loss": float(np.mean(losses)) if losses else None}

    def _update_statistics(self, data: TensorDictBase) -> None:
        """Fold the batch's inputs into the networks' running standardisations, after learning
        from it, so that PPO's update sees the statistics its batch was acted with."""
        # a network without a running standardisation (image-only) has nothing to fold in
        networks = [network for network in self.agent.standardized_networks()
                    if any(isinstance(m, Standardize) for m in network.modules())]
        if not networks:
            return
        with observing(*networks), torch.no_grad(), \
                set_exploration_type(ExplorationType.DETERMINISTIC):
            for network in networks:
                network(data.select(*network.in_keys, strict=False))
        share_statistics_with_targets(self.agent.loss)

    def evaluate(self, episodes: int | None = None) -> dict:
        """Evaluate the current policy (see `evaluate_agent`)."""
        return evaluate_agent(self.agent, self.config, episodes or self.config.eval_episodes,
                              self.eval_env)

    # -- the loop -----------------------------------------------------------------------
    def run(self) -> dict:
        """Train until `config.frames`; returns the final evaluation. The run directory is
        given back at the end, whether the run finished or failed."""
        try:
            return self._run_to_the_end()
        finally:
            if self._envs is not None:
                self._envs.close()
                self._envs = None
            self._claim.release()

    def _run_to_the_end(self) -> dict:
        config, counters = self.config, self.counters
        counters["starts"] += 1
        started = time.perf_counter() - counters["wall_s"]
        bar = tqdm(total=config.frames, initial=counters["frames"], unit="frame",
                   desc=f"{config.algo} seed {config.seed}", dynamic_ncols=True)
        try:
            while counters["frames"] < config.frames:
                self._run_segment(started, bar)
        finally:
            bar.close()
        final = self.last_eval if self.last_eval is not None else self.evaluate()
        write_json_atomic(os.path.join(config.out, "final_eval.json"),
                          {"frames": counters["frames"], "wall_s": counters["wall_s"], **final})
        self.metrics.close()
        return final

    def _run_segment(self, started: float, bar: tqdm) -> None:
        """Collect and learn with a fresh collector until the next checkpoint."""
        config, counters = self.config, self.counters
        collector = self._make_collector()
        try:
            for batch in collector:
                frames = batch.numel()
                counters["frames"] += frames
                counters["batches"] += 1
                values = {**self._learn(batch), **self.agent.after_batch(frames)}
                collector.update_policy_weights_()
                counters["wall_s"] = time.perf_counter() - started
                values["fps"] = counters["frames"] / max(counters["wall_s"], 1e-9)
                self.metrics.write("train", counters["frames"], counters["wall_s"], values)
                self._stop_if_diverged(values["loss"])
                bar.update(frames)
                bar.set_postfix(fps=f"{values['fps']:.0f}", eval=self._eval_label())
                if counters["frames"] >= min(counters["next_eval"], config.frames):
                    counters["segments"] += 1
                    self._evaluate_and_checkpoint(started)
                    bar.set_postfix(fps=f"{values['fps']:.0f}", eval=self._eval_label())
                    return
        finally:
            # the in-process envs serve the next segment; worker processes end with theirs
            collector.shutdown(close_env=self._envs is None)

    def _stop_if_diverged(self, loss: float | None) -> None:
        """A NaN or infinite loss ends the run, recorded as an `error` row of the metrics."""
        if loss is None or math.isfinite(loss):
            return
        counters = self.counters
        message = (f"the loss became {loss} at frame {counters['frames']} (update "
                   f"{counters['updates']}); training stopped (lower --lr, or check the rewards)")
        self.metrics.write("error", counters["frames"], counters["wall_s"], {"error": message})
        raise TrainingDiverged(f"{self.config.out}: {message}")

    def _evaluate_and_checkpoint(self, started: float) -> None:
        counters = self.counters
        self.last_eval = self.evaluate()
        counters["wall_s"] = time.perf_counter() - started
        self.metrics.write("eval", counters["frames"], counters["wall_s"], self.last_eval)
        while counters["next_eval"] <= counters["frames"]:
            counters["next_eval"] += self.config.eval_every
        save_checkpoint(self.config.out, self._checkpoint_payload())

    def _eval_label(self) -> str:
        if self.last_eval is None:
            return "-"
        return f"{self.last_eval['success_rate']:.0%}"

    # -- checkpoints --------------------------------------------------------------------
    def _checkpoint_payload(self) -> dict:
        return {"config": self.config.to_dict(), "counters": dict(self.counters),
                "modules": {k: m.state_dict() for k, m in self.agent.modules().items()},
                "optimizer": self.optimizer.state_dict(), "rng": rng_state(),
                "buffer": buffer_state(self.buffer) if self.buffer is not None else None,
                "last_eval": self.last_eval}

    def _restore(self, payload: dict) -> None:
        saved = TrainConfig.from_dict(payload["config"]).to_options()
        current = self.config.to_options()
        changed = sorted(k for k in saved if k not in ("out", "frames")
                         and saved[k] != current.get(k))
        if changed:
            raise ValueError(f"cannot resume: the checkpoint was made with other values of "
                             f"{changed}")
        missing = sorted(set(self.agent.modules()) - set(payload["modules"]))
        if missing:
            raise CheckpointError(f"cannot resume: the checkpoint holds no state for "
                                  f"{missing} (made by older training code); start the run "
                                  f"afresh in another out directory")
        for name, module in self.agent.modules().items():
            module.load_state_dict(payload["modules"][name])
        self.optimizer.load_state_dict(payload["optimizer"])
        if self.buffer is not None and payload["buffer"] is not None:
            load_buffer_state(self.buffer, payload["buffer"])
        self.counters = dict(payload["counters"])
        self.last_eval = payload.get("last_eval")
        set_rng_state(payload["rng"])


def share_statistics_with_targets(loss) -> None:
    """Copy the online networks' standardisation statistics into the loss's target networks
    (`target_<name>_params` of TorchRL's losses), so that a target standardises a sampled
    batch as the online network does, as Stable-Baselines3's DQN does. A target that kept the
    statistics of its last copy collapsed 4 of 10 DQN seeds (`docs/decisions.md`)."""
    for attribute in dir(loss):
        if not (attribute.startswith("target_") and attribute.endswith("_params")):
            continue
        online = getattr(loss, attribute.removeprefix("target_"), None)
        target = getattr(loss, attribute)
        if online is None or target is None:
            continue
        for key in online.keys(True, True):
            if key[-1] in STATISTICS and target.get(key) is not online.get(key):
                target.get(key).copy_(online.get(key))


def use_torch_threads(config: TrainConfig) -> None:
    """Run torch at `config.torch_threads` (0: torch's default, a thread per core).

    One thread by default: batch-1 acting and small updates gain nothing from more on a CPU, a
    second process on the other core makes two threads contend (measured: PPO's forward 0.27 ms
    with one, 2.0 ms with two, `benchmarks/train_profile.py`; a pixel dqn's evaluation 97 ms a
    step at torch's default beside three other processes, 2.9 ms at one), and a fixed count
    keeps a seeded run the same on machines with other core counts.
    """
    if config.torch_threads:
        torch.set_num_threads(config.torch_threads)


def load_trained(run_dir: str):
    """(config, agent) of a finished or checkpointed run, ready to evaluate: torch runs at the
    run's threads from here on (`use_torch_threads`), as its own evaluations did."""
    try:
        payload = load_checkpoint(run_dir)  # no fallback: say which checkpoint is evaluated
    except CheckpointError as error:
        older = os.path.join(run_dir, PREVIOUS_NAME)
        hint = f"; the older one may be readable: {older}" if os.path.isfile(older) else ""
        raise CheckpointError(f"{error}{hint}") from None
    config = TrainConfig.from_dict(payload["config"])
    use_torch_threads(config)
    agent = build_agent(config)
    for name, module in agent.modules().items():
        module.load_state_dict(payload["modules"][name])
    return config, agent


def evaluate_agent(agent, config: TrainConfig, episodes: int,
                   env: ArmGraspEnv | None = None) -> dict:
    """Success rate (95% Wilson CI), steps per success, time per task, policy time per step and
    the per-episode outcomes of `agent`'s deterministic policy on `episodes` episodes seeded
    from `config.eval_seed`."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    env = env if env is not None else ArmGraspEnv(**vars(config.env))
    policy = LearnedPolicy(agent.policy, agent.keys, config.face)
    stats = evaluate_policy(policy, env, range(config.eval_seed, config.eval_seed + episodes))
    return {**stats.summary(), "policy_ms_per_step": policy.median_forward_ms()}


def evaluate_run(run_dir: str, episodes: int) -> dict:
    """Evaluate the checkpoint of `run_dir` on `episodes` held-out seeded episodes."""
    config, agent = load_trained(run_dir)
    return evaluate_agent(agent, config, episodes)
