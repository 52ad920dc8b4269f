"""n-step transitions (`marl_arm.trainers.n_step`) on hand-made trajectories whose answer is
known, and the Q-learners' TD targets discounted by gamma**k."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from marl_arm.trainers import TrainConfig
from marl_arm.trainers.faces import GROUP, make_env
from marl_arm.trainers.n_step import STEPS_KEY, n_step_transitions

GAMMA, N = 0.5, 3


def _batch(terminated_at=(), truncated_at=(), length=10, agents=None) -> TensorDict:
    """A batch of `length` frames: observation t, next observation t + 1, reward 10**t (with
    `agents`, per-agent rewards `[m, 1]` of 10**t * (k + 1) for agent k), so every sum of
    rewards tells which rewards it holds."""
    t = torch.arange(length, dtype=torch.float32)
    terminated = torch.zeros(length, 1, dtype=torch.bool)
    truncated = torch.zeros(length, 1, dtype=torch.bool)
    terminated[list(terminated_at)] = True
    truncated[list(truncated_at)] = True
    reward = (10.0 ** t)[:, None]
    following = {"observation": (t + 1)[:, None], "done": terminated | truncated,
                 "terminated": terminated, "truncated": truncated}
    if agents is None:
        following["reward"] = reward
    else:
        scale = torch.arange(1, agents + 1, dtype=torch.float32)[:, None]
        following[GROUP] = TensorDict({"reward": reward[:, None] * scale},
                                      batch_size=[length, agents])
    return TensorDict({"observation": t[:, None], "next": following}, batch_size=[length])


def _expected(batch: TensorDict, t: int, n: int = N, reward_key="reward"):
    """The n-step transition of frame t, by hand: sum rewards until n steps, the episode's
    last frame or the batch's last frame, whichever comes first."""
    done = batch.get(("next", "done")).squeeze(-1)
    rewards = batch.get(("next", reward_key))
    last = t
    while last < min(t + n, len(done)) - 1 and not done[last]:
        last += 1
    k = last - t + 1
    summed = sum(GAMMA ** i * rewards[t + i] for i in range(k))
    return k, summed, last


def _check(batch: TensorDict, out: TensorDict, reward_key="reward") -> list[int]:
    steps = []
    for t in range(batch.shape[0]):
        k, summed, last = _expected(batch, t, reward_key=reward_key)
        steps.append(k)
        assert int(out.get(STEPS_KEY)[t]) == k, t
        assert torch.allclose(out.get(("next", reward_key))[t], summed), t
        for key in ("observation", "terminated", "truncated", "done"):
            assert torch.equal(out.get(("next", key))[t], batch.get(("next", key))[last]), (t, key)
        assert torch.equal(out.get("observation")[t], batch.get("observation")[t])
    return steps


def test_episode_ends_and_the_batch_edge_end_the_windows():
    """Terminated at frame 3, truncated at 6, the batch cut after frame 9: windows stop at each
    (a window that ends in the termination is terminated; one cut by the batch edge bootstraps
    from the batch's last next observation, with its own shorter length)."""
    batch = _batch(terminated_at=[3], truncated_at=[6])
    out = n_step_transitions(batch, N, GAMMA)
    assert _check(batch, out) == [3, 3, 2, 1, 3, 2, 1, 3, 2, 1]
    assert out.get(("next", "terminated")).squeeze(-1)[:4].tolist() == [False, True, True, True]
    # frame 2: r2 + gamma * r3, then nothing (terminated); frame 8 stops at the batch edge
    assert float(out.get(("next", "reward"))[2]) == pytest.approx(100 + GAMMA * 1000)
    assert float(out.get(("next", "observation"))[8]) == 10.0
    assert float(out.get(("next", "reward"))[8]) == pytest.approx(1e8 + GAMMA * 1e9)
    assert set(out.keys(True, True)) == set(batch.keys(True, True)) | {STEPS_KEY}


def test_a_batch_cut_mid_episode_never_sums_across_the_cut():
    """One 14-frame episode cut into batches of 7 frames: the frames whose window fits in a batch
    get the n-step transition of the whole trajectory; those near the cut get a shorter one
    from their own batch alone."""
    whole = _batch(length=14)
    whole_out = n_step_transitions(whole, N, GAMMA)
    for start in (0, 7):
        part = whole[start:start + 7]
        out = n_step_transitions(part, N, GAMMA)
        assert _check(part, out) == [3, 3, 3, 3, 3, 2, 1]
        fits = slice(0, 5)
        assert torch.equal(out.get(("next", "reward"))[fits],
                           whole_out.get(("next", "reward"))[start:start + 5])


def test_the_workers_rows_are_windows_apart():
    """[workers, T]: the last frames of worker 0 do not reach into worker 1's frames."""
    rows = [_batch(length=5), _batch(terminated_at=[1], length=5)]
    stacked = torch.stack(rows)
    out = n_step_transitions(stacked, N, GAMMA)
    for row, batch in enumerate(rows):
        _check(batch, out[row])


def test_a_per_agent_reward_gets_its_steps_beside_it():
    batch = _batch(terminated_at=[4], agents=3, length=8)
    out = n_step_transitions(batch, N, GAMMA, reward_key=(GROUP, "reward"))
    steps = _check(batch, out, reward_key=(GROUP, "reward"))
    beside = out.get((GROUP, STEPS_KEY))
    assert beside.shape == (8, 3, 1)
    assert torch.equal(beside, torch.tensor(steps)[:, None, None].expand(8, 3, 1))


def test_one_step_is_the_batch_itself():
    batch = _batch(terminated_at=[3])
    assert n_step_transitions(batch, 1, GAMMA) is batch


def test_n_steps_must_be_a_positive_integer():
    with pytest.raises(ValueError, match="n_steps"):
        TrainConfig.from_options(n_steps=0)
    with pytest.raises(ValueError, match="n_steps is not an option of 'ppo'"):
        TrainConfig.from_options(algo="ppo", n_steps=3)


# -- the TD targets -------------------------------------------------------------------------
def _agent_and_batch(tmp_path, algo: str):
    """An algorithm with n_steps=3 and its processed batch of a real 12-step rollout with a
    termination at frame 5 and a truncation at frame 9 (set by hand); the target networks
    equal the online ones at the start, so the double-Q target is the greedy value."""
    config = TrainConfig.from_options(algo=algo, n_steps=N, gamma=GAMMA, frames=100,
                                      frames_per_batch=100, eval_every=100, max_cycles=50,
                                      out=str(tmp_path))
    env = make_env(config.face, config.env, seed=0)
    agent = config.algorithm_class(config, env, None)
    torch.manual_seed(0)
    rollout = env.rollout(12, policy=agent.collector_policy, break_when_any_done=False)
    env.close()
    keys = agent.keys
    flags = {k: torch.zeros_like(rollout.get(("next", k))) for k in ("terminated", "truncated")}
    flags["terminated"][5] = True
    flags["truncated"][9] = True
    flags["done"] = flags["terminated"] | flags["truncated"]
    for name, flag in flags.items():
        rollout.set(("next", name), flag)
        if keys.done != "done":  # the joint face repeats the flags per agent
            group = rollout.get(("next", GROUP, name))
            rollout.set(("next", GROUP, name), flag[:, None].expand_as(group).clone())
    return config, agent, agent.process_batch(rollout)


def _greedy_next_values(agent, batch) -> torch.Tensor:
    following = batch.get("next").clone(False)
    with torch.no_grad():
        agent.policy(following)
    return following.get(agent.action_value_key).max(-1).values


@pytest.mark.parametrize("algo", ["dqn", "iql"])
def test_the_dqn_loss_bootstraps_with_gamma_to_the_window_length(tmp_path, algo):
    config, agent, batch = _agent_and_batch(tmp_path, algo)
    steps = batch.get(STEPS_KEY)
    assert steps.tolist() == [3, 3, 3, 3, 2, 1, 3, 3, 2, 1, 2, 1]
    keys = agent.keys
    reward = batch.get(("next", keys.reward)).squeeze(-1)
    alive = (~batch.get(("next", "terminated")).squeeze(-1)).float()
    assert alive[3:6].tolist() == [0.0, 0.0, 0.0]  # windows that reach the termination
    next_value = _greedy_next_values(agent, batch)
    if algo == "iql":
        steps, alive = steps[:, None], alive[:, None]  # per agent
    target = reward + GAMMA ** steps * alive * next_value
    predicted = batch.clone(False)
    with torch.no_grad():
        agent.policy(predicted)
    chosen = predicted.get(agent.action_value_key).gather(
        -1, batch.get(keys.action)[..., None]).squeeze(-1)
    agent.loss(batch)
    td_error = batch.get("td_error").squeeze(-1)
    assert torch.allclose(td_error, (chosen - target) ** 2, atol=1e-5)
    one_step = reward + GAMMA * alive * next_value
    assert not torch.allclose(td_error, (chosen - one_step) ** 2, atol=1e-5)


def test_the_mixing_loss_bootstraps_with_gamma_to_the_window_length(tmp_path):
    config, agent, batch = _agent_and_batch(tmp_path, "vdn")
    steps = batch.get(STEPS_KEY)
    reward = batch.get(("next", "reward")).squeeze(-1)
    assert torch.allclose(reward, batch.get(("next", GROUP, "reward")).mean(-2).squeeze(-1))
    alive = (~batch.get(("next", "terminated")).squeeze(-1)).float()
    next_value = _greedy_next_values(agent, batch).sum(-1)  # VDN: the agents' sum
    expected = reward + GAMMA ** steps * alive * next_value
    assert torch.allclose(agent.loss.td_target(batch), expected, atol=1e-5)
    assert alive[3:6].tolist() == [0.0, 0.0, 0.0]  # windows that reach the termination
