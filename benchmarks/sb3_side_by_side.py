"""Stable-Baselines3's DQN and PPO beside our `dqn` and `ppo`: wall clock and held-out success.

    pip install -e .[sb3]        # stable-baselines3, an optional benchmark dependency
    flock /tmp/marl-timing.lock nice -n 0 python benchmarks/sb3_side_by_side.py   # results/speed/

Each run (algo x library x seed) trains in a fresh process of its own, each library at its
default way of collecting (ours: TorchRL's `Collector` over our default batch of 4 envs stepped
together, `num_envs=4`, the policy acting for the four at once; SB3: a `DummyVecEnv` of one
env), torch at one thread (`torch.set_num_threads(1)`) on both sides, on the same task and
budget:

- **Task**: our training defaults, `marl_arm.trainers.config.TRAINING_ENV`: state observation,
  3 joints, the cube, shaped reward at scale 5, 50-step episodes. SB3 builds it from the env id,
  `make_vec_env("marl_arm/ArmGraspSingle-v0"` (DQN, `Discrete(27)`) or
  `"marl_arm/ArmGraspVector-v0"` (PPO, `MultiDiscrete([3, 3, 3])`)`, env_kwargs=TRAINING_ENV)`,
  as a user would; ours steps the id's entry point, `ArmGraspSingleAgentEnv`, through its
  trainer's batched env (`marl_arm.trainers.batched_env.ArmGraspBatchEnv`, 4 of them, with the
  keys and specs of TorchRL's `GymWrapper`).
- **Budget**: `--frames` (15,000) environment steps.
- **Seeds**: `--seeds` (0 1 2): SB3's `seed` (torch, NumPy, `random`, the action space and the
  first training episode, seeded `seed`); ours `TrainConfig.seed` (torch, NumPy, `random`;
  training episodes start at `seed * 1000`: seed 0 is 0 on both sides).

| setting | ours (`TrainConfig` defaults) | Stable-Baselines3 |
|---|---|---|
| network | MLP 256x256, ReLU, PyTorch's default init | `net_arch=[256, 256]`, ReLU (DQN's default) |
| optimiser | Adam, lr 3e-4 (eps 1e-8) | Adam, `learning_rate=3e-4` (eps 1e-8) |
| discount | 0.95 | `gamma=0.95` |
| DQN batch | 128 | `batch_size=128` |
| DQN update ratio | 25 updates after each 200-frame batch: one per 8 frames on average | `train_freq=8, gradient_steps=1` |
| DQN learning starts | after the first 200-frame batch (the buffer holds 128 by then) | `learning_starts=200` (first update at 208) |
| DQN target | hard copy every 250 updates = 2,000 frames | `target_update_interval=2000`, `tau=1.0` |
| DQN epsilon | 1.0 -> 0.05 over 30% of the frames, stepped once per 200-frame batch | `exploration_*_eps=1.0, 0.05`, `exploration_fraction=0.3`, stepped every frame |
| DQN replay | 100,000, uniform | `buffer_size=100_000`, uniform |
| PPO rollout | 200 frames, 4 epochs of minibatches 128 + 72 | `n_steps=200, n_epochs=4, batch_size=128` (also 128 + 72) |
| PPO loss | clip 0.2, entropy 0.01, GAE lambda 0.95 | `clip_range=0.2, ent_coef=0.01, gae_lambda=0.95` |
| PPO networks | separate actor and critic, MLP 256x256 ReLU each | `net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.ReLU` (SB3's default is Tanh) |
| observations | standardised by fixed statistics of a 600-step seeded random rollout (std floored at 0.05) | `VecNormalize(norm_obs=True, norm_reward=False)`: running statistics, clipped at 10 |

Every other SB3 setting is SB3's default; what still differs at these settings is listed, from
both sources, in `DIFFERENCES` (and under the table).

**Timing.** Wall clock is set-up plus training, evaluations excluded on both sides. SB3: the
`make_vec_env` + `VecNormalize` + model construction, then `model.learn` (no callback, no
logger output). Ours: `Trainer(config)` (its probe env and the random rollout of the fixed
statistics), then training to the last batch: the wall clock of the last `train` row of
`metrics.jsonl`, with `eval_every` set to the whole budget, so the run's only evaluation is the
final one, timed apart (ours logs `metrics.jsonl` and TensorBoard every batch; that is counted).
Gradient steps are counted on both sides by a hook on the optimiser's `step`.

**Evaluation.** The same code path for both: `marl_arm.evaluation.evaluate_policy` over an
`ArmGraspEnv` of the same config, `--episodes` (100) episodes seeded from 1,000,000 (never a
training seed), deterministic actions. Ours through `Trainer.run()`'s final evaluation
(`evaluate_agent`, `LearnedPolicy`); SB3 through `SB3Policy`: the state, standardised by the
frozen `VecNormalize` statistics, `model.predict(deterministic=True)`, the action mapped to the
joints as the env id does.

The rows are interleaved (seed by seed, ours then SB3) so that load drift on the machine falls
on both libraries alike; the load average is recorded before each run.
"""  # noqa: E501 (the table's rows)
from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch

from marl_arm.atomic import write_json_atomic, write_record
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.joint_map import decode_single
from marl_arm.evaluation import evaluate_policy
from marl_arm.provenance import package_versions, provenance

ALGOS = ("dqn", "ppo")
LIBRARIES = ("ours", "sb3")
ENV_IDS = {"dqn": "marl_arm/ArmGraspSingle-v0", "ppo": "marl_arm/ArmGraspVector-v0"}
FACES = {"dqn": "single", "ppo": "vector"}
EVAL_SEED = 1_000_000
SB3_MISSING = ("stable-baselines3 is not installed; this benchmark needs the optional extra: "
               "pip install -e .[sb3]")
VERSIONED = ("torch", "torchrl", "stable-baselines3", "gymnasium", "pybullet")

# How our `dqn` and `ppo` differ from SB3's at the settings above, read from both sources
# (ours: marl_arm/trainers/algorithms/{q_learning,dqn,clipped_ppo}.py, TorchRL 0.14.1's
# objectives; SB3 2.9.2: dqn/dqn.py, ppo/ppo.py, common/{off,on}_policy_algorithm.py,
# common/buffers.py, common/policies.py, common/vec_env/vec_normalize.py).
DIFFERENCES = """\
**DQN**
- **Update cadence.** Ours collects 200 frames with a fixed policy, then makes 25 updates in a
  row (`updates_per_batch`); SB3 makes one update every 8 frames (`train_freq=8`,
  `gradient_steps=1`). The averages match (1 per 8 frames), but ours acts for up to 200 frames
  with weights 25 updates old, and makes its updates in bursts on a buffer that grew by 200.
  Over 15,000 frames ours makes 75 x 25 = 1,875 updates, SB3 (15,000 - 200) / 8 = 1,850.
- **Learning starts.** Ours: the first 25 updates right after frame 200 (the buffer holds at
  least `batch_size` = 128 after the first batch). SB3 trains once `num_timesteps >
  learning_starts` (`OffPolicyAlgorithm.learn`): with 200, the first update is at frame 208; it
  also acts uniformly at random below `learning_starts` (`_sample_action`), which ours does too
  through epsilon = 1.0 in its first batch.
- **Targets.** Ours: double DQN (`double_dqn=True`, TorchRL `DQNLoss`: the online network picks
  the next action, the target network values it). SB3: the target network's own maximum
  (`q_net_target(next_obs).max(dim=1)`); SB3 has no double-DQN option.
- **Target copy.** Both hard copies: ours every 250 updates (TorchRL `HardUpdate`, counted in
  updates), SB3 every 2,000 environment steps (`_on_step`, counted in frames, `tau=1.0`). With
  ours' learning start and ratio the copies fall at the same frames (2,000, 4,000, ...).
- **Loss and clipping.** The same: Huber (`smooth_l1`, beta 1) on the TD error, mean over the
  batch; gradient norm clipped at 10 on both (ours `GRADIENT_CLIP_NORM = 10.0`, SB3
  `max_grad_norm=10` by default).
- **Epsilon schedule.** Same line (1.0 to 0.05 over 30% of the frames), but ours steps it once
  per 200-frame batch (`EGreedyModule.step` in `after_batch`), SB3 every frame.
- **Observation standardisation.** Ours: fixed (mean, std) of a 600-step seeded random rollout
  (std floored at 0.05), inside the network, never updated, no clipping. SB3 with
  `VecNormalize`: running mean and variance over every observation seen (updated each step
  while training), clipped at +-10; the replay buffer keeps the raw observations and
  standardises a sampled batch with the statistics of the moment (`ReplayBuffer._get_samples`
  with `env=self._vec_normalize_env`), so old transitions are re-standardised as the statistics
  move.
- **Truncation.** Both bootstrap through the 50-step time limit: ours because TorchRL's TD(0)
  cuts on `terminated`, not `done`; SB3 through `handle_timeout_termination` (the
  `TimeLimit.truncated` info) and the stored `terminal_observation`.
- **Replay sampling.** Both uniform with replacement (TorchRL `RandomSampler`, SB3
  `np.random.randint`).
- **Same**: the network (256x256 ReLU, PyTorch's default initialisation on both: SB3's
  `QNetwork` has no orthogonal init) and Adam (eps 1e-8 on both).

**PPO**
- **Critic loss.** Ours: TorchRL `ClipPPOLoss` defaults, Huber (`loss_critic_type="smooth_l1"`)
  with `critic_coeff` 1.0 (for errors below 1 that is 0.5 x squared error, beyond it linear);
  SB3: squared error (`F.mse_loss`) times `vf_coef=0.5`. With the reward shaped at scale 5 the
  value errors often exceed 1, where ours' critic gradient is bounded and SB3's is not.
- **Value clipping.** Neither: ours `clip_value=None` (TorchRL's default), SB3
  `clip_range_vf=None`.
- **Advantage normalisation.** Both per minibatch, (A - mean) / std with the sample std: ours
  `normalize_advantage=True` (TorchRL `_standardize`, std floored at 1e-6; our batches carry no
  `shifted_valid` mask), SB3 `normalize_advantage=True` (std + 1e-8).
- **Gradient clipping.** Ours: norm 1.0 (`clipped_ppo.GRADIENT_CLIP_NORM`); SB3: 0.5
  (`max_grad_norm` default).
- **Optimiser.** Ours: Adam, eps 1e-8 (PyTorch's default); SB3's `ActorCriticPolicy`: Adam with
  eps 1e-5.
- **Initialisation.** Ours: PyTorch's default (Kaiming-uniform) for every layer; SB3:
  orthogonal (`ortho_init=True`), gain sqrt(2) for the hidden layers, 0.01 for the action
  logits, 1 for the value head, so its initial policy is near uniform.
- **Observation standardisation.** Ours fixed as for DQN; SB3 `VecNormalize` running
  statistics, clipped at +-10; each observation is stored standardised with the statistics of
  its step, so the 4 epochs see a rollout as it was collected.
- **Truncation.** Both bootstrap at the time limit: ours through TorchRL's GAE on the next
  observation's value with the trace cut at `done`; SB3 by adding gamma x V(terminal
  observation) to the last reward (`OnPolicyAlgorithm.collect_rollouts`).
- **Same**: the clipped ratio objective (clip 0.2), entropy bonus 0.01 on the summed entropy of
  the per-joint categoricals, GAE lambda 0.95 computed once per rollout with the collecting
  critic, 4 shuffled epochs over minibatches of 128 and 72, separate actor and critic networks,
  one Adam for both, no KL early stop (SB3 `target_kl=None`).
"""


def require_sb3() -> None:
    """Exit with one line on stderr when stable-baselines3 cannot be imported."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print(f"error: {SB3_MISSING}", file=sys.stderr)
        raise SystemExit(2) from None


def training_env_kwargs() -> dict:
    """The env keywords of our training task (`TRAINING_ENV`)."""
    from marl_arm.trainers.config import TRAINING_ENV

    return dict(vars(TRAINING_ENV))


class StepCounter:
    """Counts an optimiser's steps through its post-step hook."""

    def __init__(self, optimizer: torch.optim.Optimizer):
        self.steps = 0
        self._handle = optimizer.register_step_post_hook(self._count)

    def _count(self, *_):
        self.steps += 1

    def remove(self) -> None:
        self._handle.remove()


# -- Stable-Baselines3 --------------------------------------------------------------------------
# `--sb3-as-ours`: SB3 with one of its settings changed to ours, to find which difference makes
# its success (`DIFFERENCES`). PPO's are keywords of SB3's `PPO` or of its policy:
SB3_PPO_AS_OURS = {
    "init": ("policy_kwargs", {"ortho_init": False}),  # PyTorch's default initialisation
    "adam-eps": ("policy_kwargs", {"optimizer_kwargs": {"eps": 1e-8}}),
    "grad-clip": ("max_grad_norm", 1.0),
}
# and, for DQN and PPO, ours' standardisation: `VecNormalize` frozen at the fixed statistics
# ours computes for the run's seed (`state_statistics`), unclipped as ours is
FIXED_STATS = "fixed-stats"
SB3_AS_OURS = sorted([*SB3_PPO_AS_OURS, FIXED_STATS])


# `--ours-as-sb3`: ours with one of its settings changed to SB3's, the converse probe; each is a
# `TrainConfig` field of ours.
OURS_AS_SB3 = {
    "one-env": {"num_envs": 1},  # collect from one env, as SB3's DummyVecEnv of one does
}


def build_sb3(algo: str, seed: int, as_ours: tuple[str, ...] = ()):
    """(model, VecNormalize env) of SB3's `algo` at the settings of the module docstring, with
    the settings named in `as_ours` (`SB3_AS_OURS`) changed to ours."""
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize
    from torch import nn

    import marl_arm  # noqa: F401 (registers the env ids)

    venv = make_vec_env(ENV_IDS[algo], n_envs=1, seed=seed, env_kwargs=training_env_kwargs())
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
    if FIXED_STATS in as_ours:
        freeze_at_ours_statistics(venv, algo, seed)
    common = {"learning_rate": 3e-4, "gamma": 0.95, "seed": seed, "device": "cpu",
              "verbose": 0}
    if algo == "dqn":
        model = DQN("MlpPolicy", venv, buffer_size=100_000, learning_starts=200,
                    batch_size=128, tau=1.0, train_freq=8, gradient_steps=1,
                    target_update_interval=2000, exploration_fraction=0.3,
                    exploration_initial_eps=1.0, exploration_final_eps=0.05,
                    policy_kwargs={"net_arch": [256, 256]}, **common)
    else:
        changes = {"policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]},
                                     "activation_fn": nn.ReLU}}
        for name in set(as_ours) & set(SB3_PPO_AS_OURS):
            key, value = SB3_PPO_AS_OURS[name]
            changes[key] = {**changes[key], **value} if isinstance(value, dict) else value
        model = PPO("MlpPolicy", venv, n_steps=200, batch_size=128, n_epochs=4,
                    gae_lambda=0.95, clip_range=0.2, ent_coef=0.01, **changes, **common)
    return model, venv


def freeze_at_ours_statistics(normalizer, algo: str, seed: int) -> None:
    """Set `normalizer` (a `VecNormalize`) to the fixed (mean, std) ours' `algo` standardises
    with at `seed`, and stop it updating them; no clipping, as ours has none."""
    from marl_arm.trainers import TrainConfig
    from marl_arm.trainers.normalization import state_statistics

    mean, std = state_statistics(TrainConfig.from_options(algo=algo, seed=seed))
    normalizer.obs_rms.mean = mean.double().numpy()
    normalizer.obs_rms.var = std.double().numpy() ** 2 - normalizer.epsilon
    normalizer.clip_obs = float("inf")
    normalizer.training = False


class SB3Policy:
    """`act(env, observations)` for `evaluate_policy`, from an SB3 model trained on a face.

    The observation is the env's `state()` (what both single-agent faces observe), standardised
    with `normalizer`'s statistics frozen (`training = False`); the action is
    `model.predict(deterministic=True)`, mapped to per-joint choices as the env id maps it.
    """

    def __init__(self, model, normalizer, face: str):
        self.model, self.normalizer, self.face = model, normalizer, face
        normalizer.training = False
        self.forward_seconds: list[float] = []

    def act(self, env: ArmGraspEnv, observations: dict) -> dict:
        observation = self.normalizer.normalize_obs(env.state()[None])
        start = time.perf_counter()
        action, _ = self.model.predict(observation, deterministic=True)
        self.forward_seconds.append(time.perf_counter() - start)
        agents, config = env.possible_agents, env.config
        action = np.asarray(action)[0]
        if self.face == "single":
            choices = decode_single(int(action), config.actions_per_joint, len(agents))
        else:
            choices = action.reshape(len(agents))
        return {a: int(choices[k]) for k, a in enumerate(agents)}

    def median_forward_ms(self) -> float:
        if not self.forward_seconds:
            return float("nan")
        return 1000 * float(np.median(self.forward_seconds))


def evaluate_sb3(model, normalizer, algo: str, episodes: int) -> dict:
    """Held-out evaluation of an SB3 model through `evaluate_policy`, as ours is evaluated."""
    env = ArmGraspEnv(**training_env_kwargs())
    try:
        policy = SB3Policy(model, normalizer, FACES[algo])
        stats = evaluate_policy(policy, env, range(EVAL_SEED, EVAL_SEED + episodes))
    finally:
        env.close()
    return {**stats.summary(), "policy_ms_per_step": policy.median_forward_ms()}


def run_sb3(algo: str, seed: int, frames: int, episodes: int,
            as_ours: tuple[str, ...] = ()) -> dict:
    # imported before the clock starts, as ours is (`run_ours`): `training_env_kwargs` imports
    # marl_arm.trainers (TorchRL), which took 2 of the 2.8 s of a first `build_sb3`
    import stable_baselines3.common.env_util  # noqa: F401
    import stable_baselines3.common.vec_env  # noqa: F401

    training_env_kwargs()

    torch.set_num_threads(1)
    start = time.perf_counter()
    model, venv = build_sb3(algo, seed, as_ours)
    setup_s = time.perf_counter() - start
    counter = StepCounter(model.policy.optimizer)
    start = time.perf_counter()
    model.learn(total_timesteps=frames)
    train_s = time.perf_counter() - start
    counter.remove()
    start = time.perf_counter()
    final = evaluate_sb3(model, venv, algo, episodes)
    eval_s = time.perf_counter() - start
    venv.close()
    return {"frames": int(model.num_timesteps), "updates": counter.steps, "setup_s": setup_s,
            "train_s": train_s, "eval_s": eval_s, "final": final}


# -- ours ---------------------------------------------------------------------------------------
def run_ours(algo: str, seed: int, frames: int, episodes: int, out: str,
             as_sb3: tuple[str, ...] = ()) -> dict:
    """Train and evaluate ours' `algo` at our defaults, with the settings named in `as_sb3`
    (keys of `OURS_AS_SB3`) changed to SB3's."""
    from marl_arm.trainers import TrainConfig, Trainer
    from marl_arm.trainers.metrics import read_metrics

    torch.set_num_threads(1)  # the Trainer sets it too (torch_threads=1, the default)
    changed = {field: value for name in as_sb3 for field, value in OURS_AS_SB3[name].items()}
    config = TrainConfig.from_options(algo=algo, frames=frames, seed=seed, eval_every=frames,
                                      eval_episodes=episodes, eval_seed=EVAL_SEED,
                                      torch_threads=1, workers=1, out=out, **changed)
    start = time.perf_counter()
    trainer = Trainer(config)
    setup_s = time.perf_counter() - start
    counter = StepCounter(trainer.optimizer)
    evaluating = {"s": 0.0}
    evaluate = trainer.evaluate

    def timed_evaluate(*args, **kwargs):
        begin = time.perf_counter()
        try:
            return evaluate(*args, **kwargs)
        finally:
            evaluating["s"] += time.perf_counter() - begin

    trainer.evaluate = timed_evaluate
    final = trainer.run()
    counter.remove()
    train_rows = [r for r in read_metrics(out) if r["kind"] == "train"]
    return {"frames": trainer.counters["frames"], "updates": counter.steps, "setup_s": setup_s,
            "train_s": train_rows[-1]["wall_s"], "eval_s": evaluating["s"], "final": final}


# -- one run, in a process of its own -----------------------------------------------------------
def run_one(algo: str, library: str, seed: int, frames: int, episodes: int,
            as_ours: tuple[str, ...] = (), as_sb3: tuple[str, ...] = ()) -> dict:
    """Train and evaluate one run in this process; its row of the record."""
    load = os.getloadavg()
    if library == "sb3":
        row = run_sb3(algo, seed, frames, episodes, as_ours)
    else:
        with tempfile.TemporaryDirectory() as scratch:
            row = run_ours(algo, seed, frames, episodes, os.path.join(scratch, "run"), as_sb3)
    wall_s = row["setup_s"] + row["train_s"]
    return {"algo": algo, "library": library, "seed": seed, **row,
            "wall_s": wall_s, "fps": row["frames"] / wall_s,
            "torch_threads": torch.get_num_threads(),
            "loadavg_start": [round(x, 2) for x in load]}


def run_in_subprocess(algo: str, library: str, seed: int, args) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        path = os.path.join(scratch, "row.json")
        command = [sys.executable, os.path.abspath(__file__), "--one", algo, library, str(seed),
                   "--frames", str(args.frames), "--episodes", str(args.episodes),
                   "--row-out", path, *(["--sb3-as-ours", *args.sb3_as_ours]
                                         if args.sb3_as_ours else []),
                   *(["--ours-as-sb3", *args.ours_as_sb3] if args.ours_as_sb3 else [])]
        subprocess.run(command, check=True)
        with open(path) as stream:
            return json.load(stream)


# -- the record ---------------------------------------------------------------------------------
def summarise(rows: list[dict]) -> list[dict]:
    """Per algo and library: mean wall clock and frames/s, success IQM with its interval."""
    from marl_arm.bench.stats import iqm_interval

    summary = []
    for algo in ALGOS:
        walls = {}
        for library in LIBRARIES:
            group = [r for r in rows if r["algo"] == algo and r["library"] == library]
            if not group:
                continue
            rates = [r["final"]["success_rate"] for r in group]
            point, low, high = iqm_interval(rates)
            steps = [_number(r["final"]["mean_success_steps"]) for r in group]
            walls[library] = float(np.mean([r["wall_s"] for r in group]))
            summary.append({"algo": algo, "library": library, "runs": len(group),
                            "mean_wall_s": walls[library],
                            "mean_train_s": float(np.mean([r["train_s"] for r in group])),
                            "mean_fps": float(np.mean([r["fps"] for r in group])),
                            "success_mean": float(np.mean(rates)), "success_iqm": point,
                            "success_iqm_low": low, "success_iqm_high": high,
                            "mean_success_steps": float(np.nanmean(steps))
                            if not all(math.isnan(s) for s in steps) else float("nan")})
        if "ours" in walls and "sb3" in walls:
            for entry in summary:
                if entry["algo"] == algo:
                    entry["wall_ratio_ours_over_sb3"] = walls["ours"] / walls["sb3"]
    return summary


def _number(value) -> float:
    """A JSON number back as a float (`write_json_atomic` writes NaN as null)."""
    return float("nan") if value is None else float(value)


def _fmt(value: float, digits: int = 2) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def markdown(record: dict) -> str:
    machine, load = record["machine"], record["loadavg_start"]
    versions_text = ", ".join(f"{k} {v}" for k, v in record["versions"].items())
    lines = ["# Stable-Baselines3 side by side", "",
             f"`{record['command']}` on {machine['cpu']} ({machine['usable_cores']} cores), "
             f"commit `{record['git_commit']}`, {record['utc']}; {versions_text}; torch "
             f"threads 1 on both sides. Load average "
             f"{' '.join(f'{x:.2f}' for x in load)} when it started. {record['note']}".rstrip(),
             "",
             f"Task: our training defaults (state, 3 joints, cube, shaped reward scale 5, "
             f"50-step episodes), {record['frames']:,} frames per run in one process (ours 4 envs "
             f"stepped together, SB3 one). "
             f"Settings of each side: the docstring of `benchmarks/sb3_side_by_side.py`"
             + (f", except that SB3 took ours for: {', '.join(record['sb3_as_ours'])} "
                f"(`SB3_AS_OURS`)" if record.get("sb3_as_ours") else "")
             + (f", except that ours took SB3's for: {', '.join(record['ours_as_sb3'])} "
                f"(`OURS_AS_SB3`)" if record.get("ours_as_sb3") else "") + ". " +
             f"Held-out success on {record['episodes']} episodes seeded from 1,000,000 (the "
             f"same episodes for every row), deterministic actions, with its Wilson 95% "
             f"interval. Wall clock: set-up plus training, evaluations excluded. The load "
             f"average counts this benchmark's own run (1) and whatever else the machine ran; "
             f"above 2, the second core was busy too.", "",
             "| algo | library | seed | wall clock s | of it set-up s | frames/s | updates | "
             "success [95% CI] | steps per success | load average at start |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in record["rows"]:
        final = row["final"]
        lines.append(f"| {row['algo']} | {row['library']} | {row['seed']} | "
                     f"{row['wall_s']:.1f} | {row['setup_s']:.1f} | {row['fps']:.1f} | "
                     f"{row['updates']} | {final['success_rate']:.2f} "
                     f"[{final['success_ci95_low']:.2f}, {final['success_ci95_high']:.2f}] | "
                     f"{_fmt(final['mean_success_steps'], 1)} | "
                     f"{row['loadavg_start'][0]:.2f} |")
    lines += ["", "| algo | library | runs | mean wall clock s | mean training s | "
              "mean frames/s | ours / SB3 wall clock | success IQM [95% CI] | "
              "steps per success |", "|---|---|---|---|---|---|---|---|---|"]
    for entry in record["summary"]:
        ratio = entry.get("wall_ratio_ours_over_sb3")
        lines.append(f"| {entry['algo']} | {entry['library']} | {entry['runs']} | "
                     f"{entry['mean_wall_s']:.1f} | {entry['mean_train_s']:.1f} | "
                     f"{entry['mean_fps']:.1f} | "
                     f"{_fmt(ratio) if entry['library'] == 'ours' else '–'} | "
                     f"{entry['success_iqm']:.2f} [{entry['success_iqm_low']:.2f}, "
                     f"{entry['success_iqm_high']:.2f}] | "
                     f"{_fmt(entry['mean_success_steps'], 1)} |")
    lines += ["", "Summary: the mean over seeds of wall clock and frames/s; success as the "
              "IQM over seeds (the mean of the middle half; at 3 seeds, the mean) with "
              "rliable's stratified-bootstrap 95% interval over seeds "
              "(`marl_arm.bench.stats.iqm_interval`).", ""]
    lines += verdicts(record)
    lines += ["", "## How the learners differ at these settings", "",
              "Read from both sources (ours and TorchRL 0.14.1's objectives; SB3's installed "
              "package), not assumed.", "", record["differences"]]
    return "\n".join(lines).rstrip() + "\n"


def verdicts(record: dict) -> list[str]:
    """Issue 11's goal per algo: ours in at most half SB3's wall clock (mean over seeds), with
    success at least as high, judged as the studies judge a finding: P(ours > SB3) over the
    seeds' held-out success with its bootstrap 95% interval, its permutation test and the
    IQM difference's interval (`bench.verdicts`)."""
    from marl_arm.bench.stats import improvement_p_value, iqm_difference, probability_of_improvement
    from marl_arm.bench.verdicts import can_separate, smallest_p_value, verdict_word

    lines = []
    for algo in ALGOS:
        entries = {e["library"]: e for e in record["summary"] if e["algo"] == algo}
        if set(entries) != set(LIBRARIES):
            continue
        ours, sb3 = entries["ours"], entries["sb3"]
        ratio = ours["wall_ratio_ours_over_sb3"]
        fast = "met" if ratio <= 0.5 else "not met"
        line = (f"- `{algo}`: ours / SB3 wall clock {ratio:.2f} (goal at most 0.5: {fast}); "
                f"success IQM ours {ours['success_iqm']:.2f} vs SB3 {sb3['success_iqm']:.2f}")
        x, y = ([row["final"]["success_rate"] for row in record["rows"]
                 if row["algo"] == algo and row["library"] == library]
                for library in LIBRARIES)
        if not can_separate(len(x), len(y)):
            lines.append(f"{line} (no verdict at {len(x)} vs {len(y)} seeds: the permutation "
                         f"test's smallest p-value is {smallest_p_value(len(x), len(y)):.3f}).")
            continue
        p, low, high = probability_of_improvement(x, y)
        p_value = improvement_p_value(x, y)
        _, d_low, d_high = iqm_difference(x, y)
        verdict = verdict_word(p_value, low, high, (d_low, d_high))
        goal = {"holds": "met, ours better", "not separable": "not shown otherwise: not "
                "separable", "reversed": "not met, SB3 better"}[verdict]
        lines.append(f"{line}, P(ours > SB3) = {p:.2f} [{low:.2f}, {high:.2f}], permutation p "
                     f"= {p_value:.3f}, IQM difference [{d_low:+.2f}, {d_high:+.2f}] at "
                     f"{len(x)} vs {len(y)} seeds (goal at least as high: {goal}).")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    parser.add_argument("--libraries", nargs="+", choices=LIBRARIES, default=list(LIBRARIES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--frames", type=int, default=15_000, help="frames per run")
    parser.add_argument("--episodes", type=int, default=100,
                        help="held-out evaluation episodes per run, seeded from 1,000,000")
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    parser.add_argument("--redraw", action="store_true",
                        help="rewrite the markdown from the JSON in --out, with this file's "
                             "list of differences (trains nothing)")
    parser.add_argument("--one", nargs=3, metavar=("ALGO", "LIBRARY", "SEED"),
                        help=argparse.SUPPRESS)
    parser.add_argument("--sb3-as-ours", nargs="+", choices=SB3_AS_OURS, default=[],
                        help="SB3 with these settings changed to ours (write to another --out); "
                             f"all but {FIXED_STATS} are PPO's")
    parser.add_argument("--ours-as-sb3", nargs="+", choices=sorted(OURS_AS_SB3), default=[],
                        help="ours with these settings changed to SB3's (write to another "
                             "--out)")
    parser.add_argument("--row-out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    ppo_only = sorted(set(args.sb3_as_ours) & set(SB3_PPO_AS_OURS))
    if ppo_only and "dqn" in ([args.one[0]] if args.one else args.algos):
        parser.error(f"--sb3-as-ours {' '.join(ppo_only)} changes PPO's settings only: pass "
                     f"--algos ppo")
    if args.redraw:
        path = os.path.join(args.out, "sb3_side_by_side.json")
        with open(path) as stream:
            record = {**json.load(stream), "differences": DIFFERENCES}
        write_record(args.out, "sb3_side_by_side", record, markdown(record))
        return
    if "sb3" in args.libraries or args.one:
        require_sb3()
    if args.one:
        algo, library, seed = args.one
        row = run_one(algo, library, int(seed), args.frames, args.episodes,
                      tuple(args.sb3_as_ours), tuple(args.ours_as_sb3))
        write_json_atomic(args.row_out, row)
        return
    load = [round(x, 2) for x in os.getloadavg()]
    origin = provenance()
    origin["versions"] = {**origin["versions"], **package_versions(VERSIONED)}
    command = "python " + shlex.join(sys.argv)
    rows = []
    for seed in args.seeds:
        for algo in args.algos:
            for library in args.libraries:
                rows.append(run_in_subprocess(algo, library, seed, args))
                row = rows[-1]
                print(f"{algo} {library} seed {seed}: {row['wall_s']:.1f} s, "
                      f"{row['fps']:.1f} frames/s, {row['updates']} updates, success "
                      f"{row['final']['success_rate']:.2f}", flush=True)
    record = {"command": command, "note": args.note, "frames": args.frames,
              "episodes": args.episodes, "seeds": args.seeds, "loadavg_start": load,
              "sb3_as_ours": args.sb3_as_ours, "ours_as_sb3": args.ours_as_sb3,
              "loadavg_end": [round(x, 2) for x in os.getloadavg()],
              "rows": rows, "summary": summarise(rows), "differences": DIFFERENCES,
              **origin}
    write_record(args.out, "sb3_side_by_side", record, markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
