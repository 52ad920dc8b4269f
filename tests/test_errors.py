"""Bad input gets a clear error naming the argument or agent, and the env stays usable."""
from __future__ import annotations

import json
import os
import re
import shutil

import numpy as np
import pytest
import torch

from conftest import make_env
from marl_arm.cli import main as cli_main
from marl_arm.envs.actions import EpisodeOverError
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv

STAY = {"joint_0": 1, "joint_1": 1, "joint_2": 1}
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("bad,error,match", [
    ({"joint_0": 1, "joint_1": 1}, ValueError, r"missing.*joint_2"),
    ({**STAY, "joint_9": 1}, ValueError, r"unknown agent.*joint_9"),
    ({**STAY, "joint_1": 3}, ValueError, r"joint_1.*\[0, 2\]"),
    ({**STAY, "joint_1": -1}, ValueError, r"joint_1.*\[0, 2\]"),
    ({**STAY, "joint_2": 1.0}, TypeError, r"joint_2.*integer"),
    ({**STAY, "joint_2": True}, TypeError, r"joint_2.*integer"),
    ({**STAY, "joint_0": np.array([1, 2])}, ValueError, r"joint_0.*single integer"),
    ({**STAY, "joint_0": np.array([1.0])}, TypeError, r"joint_0.*integer dtype"),
    ([1, 1, 1], TypeError, r"dict"),
])
def test_bad_discrete_actions(state_env, bad, error, match):
    state_env.reset(seed=0)
    with pytest.raises(error, match=match):
        state_env.step(bad)
    state_env.step(STAY)
    state_env.step({"joint_0": np.int64(2), "joint_1": np.array(0), "joint_2": np.array([1])})


@pytest.mark.parametrize("bad,error,match", [
    (np.array([np.nan], np.float32), ValueError, r"joint_1.*finite"),
    (np.array([1.5], np.float32), ValueError, r"joint_1.*\[-1, 1\]"),
    (np.zeros(2, np.float32), ValueError, r"joint_1.*shape \(1,\)"),
    ("up", TypeError, r"joint_1.*float"),
])
def test_bad_continuous_actions(bad, error, match):
    env = make_env(continuous=True)
    env.reset(seed=0)
    good = {a: np.zeros(1, np.float32) for a in env.agents}
    with pytest.raises(error, match=match):
        env.step({**good, "joint_1": bad})
    env.step(good)


def test_step_after_the_episode_ended(state_env):
    state_env = make_env(max_cycles=2)
    state_env.reset(seed=0)
    state_env.step(STAY)
    state_env.step(STAY)
    assert state_env.agents == []
    with pytest.raises(EpisodeOverError, match="reset"):
        state_env.step(STAY)
    state_env.reset(seed=0)
    state_env.step(STAY)


def test_unknown_agent_space(state_env):
    with pytest.raises(ValueError, match="joint_7"):
        state_env.action_space("joint_7")


@pytest.mark.parametrize("kwargs,error,match", [
    ({"num_joints": 1}, ValueError, "num_joints"),
    ({"num_joints": 8}, ValueError, "num_joints"),
    ({"num_joints": 3.0}, TypeError, "num_joints"),
    ({"actions_per_joint": 4}, ValueError, "actions_per_joint must be odd"),
    ({"delta": -0.1}, ValueError, "delta"),
    ({"obs_type": "rgb"}, ValueError, "obs_type"),
    ({"object_set": "kitchen"}, ValueError, "object_set"),
    ({"num_objects": 0}, ValueError, "num_objects"),
    ({"max_cycles": 0}, ValueError, "max_cycles"),
    ({"reward_mode": "dense"}, ValueError, "reward_mode"),
    ({"render_mode": "ansi"}, ValueError, "render_mode"),
    ({"continuous": "yes"}, TypeError, "continuous"),
    ({"image_size": 8}, ValueError, "image_size"),
    ({"colour": "red"}, TypeError, "colour"),
    ({"robot": "ur5"}, ValueError, r"robot must be one of \('kuka'"),
    ({"shaping_gamma": 1.5}, ValueError, "shaping_gamma"),
    ({"gamma": 0.9}, TypeError, "gamma"),
])
def test_bad_constructor_values(kwargs, error, match):
    with pytest.raises(error, match=match):
        ArmGraspEnv(**kwargs)


@pytest.mark.parametrize("face,bad,error,match", [
    ("single", 27, ValueError, r"\[0, 26\]"),
    ("single", 2.0, TypeError, "integer"),
    ("vector", np.array([1, 1]), ValueError, r"shape \(3,\)"),
    ("vector", np.array([1.0, 1.0, 1.0]), TypeError, "integer dtype"),
    ("vector", np.array([1, 3, 1]), ValueError, r"joint_1.*\[0, 2\]"),
])
def test_bad_single_agent_actions(face, bad, error, match):
    env = ArmGraspSingleAgentEnv(face, obs_type="state", object_set="cube")
    env.reset(seed=0)
    with pytest.raises(error, match=match):
        env.step(bad)
    env.step(13 if face == "single" else np.array([1, 1, 1]))


def test_single_face_refuses_continuous():
    with pytest.raises(ValueError, match="face='vector'"):
        ArmGraspSingleAgentEnv("single", continuous=True)
    with pytest.raises(ValueError, match="face.*ParallelEnv"):
        ArmGraspSingleAgentEnv("joint")
    with pytest.raises(ValueError, match="face must be one of"):
        ArmGraspSingleAgentEnv(face="multi")
    with pytest.raises(TypeError, match="action_mode"):
        ArmGraspSingleAgentEnv(action_mode="vector")


def _drop_field(path, field, line=0):
    rows = [json.loads(row) for row in open(path)]
    del rows[line][field]
    with open(path, "w") as stream:
        stream.write("".join(json.dumps(row) + "\n" for row in rows))


def _truncate(path, size=500):
    with open(path) as stream:
        text = stream.read()
    with open(path, "w") as stream:
        stream.write(text[:size])


RESULT = "runs/quick/replay__1_process-seed100/result.json"
ROW = "replay, 1 process"


@pytest.mark.parametrize("command,damage,match", [
    ("plot", lambda d: _truncate(d / "runs.jsonl", 3000), r"runs.jsonl line 6 is not JSON"),
    ("misses", lambda d: (d / "runs.jsonl").write_text("[1, 2]\n"),
     r"runs.jsonl line 1 must be a JSON object"),
    ("plot", lambda d: (d / "runs.jsonl").write_text(""), r"runs.jsonl holds no runs"),
    ("plot", lambda d: _drop_field(d / "runs.jsonl", "success_rate"),
     r"a row of .*runs.jsonl lacks the field 'success_rate'"),
    ("plot", lambda d: (d / "meta.json").write_text(""), r"meta.json is not JSON"),
    ("plot", lambda d: _truncate(d / "meta.json"), r"meta.json is not JSON"),
    ("plot", lambda d: (d / "meta.json").write_text("[]"), r"meta.json must be a JSON object"),
    ("plot", lambda d: (d / "meta.json").write_text(json.dumps(
        {k: v for k, v in json.loads((d / "meta.json").read_text()).items() if k != "machine"})),
     r"meta.json lacks the field 'machine'"),
    ("status", lambda d: (d / RESULT).write_text("[1]"),
     r"result.json must be a JSON object, got list: move it aside"),
    ("plan", lambda d: (d / RESULT).write_text('{"final": null}'),
     r"result.json must have an object as its 'final'"),
])
def test_damaged_study_files_are_named_in_one_line(tmp_path, capsys, command, damage, match):
    study_dir = tmp_path / "replay"
    shutil.copytree(os.path.join(REPO, "results", "replay"), study_dir)
    damage(study_dir)
    argv = {"plot": ["plot", "replay"], "misses": ["misses", "replay", "--row", ROW],
            "status": ["bench", "replay", "--status"],
            "plan": ["bench", "replay", "--plan"]}[command]
    with pytest.raises(SystemExit) as stop:
        cli_main(argv + ["--out", str(tmp_path)])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) <= 2  # bench may say where its picks came from first
    assert re.search(match, err.strip().splitlines()[-1])


@pytest.mark.parametrize("argv,match", [
    (["bench", "replay", "--plan", "--ray-address", "bogus address"],
     "ray_address must be 'local', 'auto' or a cluster's [ray://]HOST:PORT, got 'bogus"),
    (["bench", "replay", "--plan", "--ray-address", ""], "ray_address must be"),
    (["bench", "replay", "--plan", "--ray-address", "local", "--workers", "4"],
     "workers (local processes) and ray_address (Ray tasks) exclude each other: pass one"),
    (["misses", "all", "--row", ROW], "'headline'), got 'all'"),
    (["demo", "--seed", "-1"], "seed must be a non-negative integer, got -1"),
    (["eval", "no-such-run", "--filmstrip", "film.png", "--filmstrip-seed", "-1"],
     "--filmstrip-seed must be a non-negative integer, got -1"),
    (["eval", "no-such-run", "--filmstrip", "film"], "--filmstrip must be a path ending in .png"),
    pytest.param(["train", "--device", "cuda", "--frames", "200"],
                 "device 'cuda' needs a CUDA GPU", marks=pytest.mark.skipif(
                     torch.cuda.is_available(), reason="this machine has a GPU")),
])
def test_bad_cli_flags_are_refused_before_any_work(tmp_path, monkeypatch, capsys, argv, match):
    monkeypatch.chdir(tmp_path)  # where a relative path would be written
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as stop:
        cli_main(argv + (["--out", str(out)] if argv[0] != "eval" else []))
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and match in err
    assert not out.exists() and not os.listdir(tmp_path)
