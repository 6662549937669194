"""curio.plan and curio.replay: the built-in tasks, as `curio plan` and `curio replay` run them."""

import json
import os
import signal
import threading

import numpy as np
import pytest

import curio


def test_three_stack_with_the_arm_solves_writes_its_run_folder_and_replays(tmp_path):
    out = tmp_path / "run"
    r = curio.plan("three-stack", seed=10, max_samples=20_000, out=out)
    assert r.solved and r.status == "solved"
    assert r.out == str(out)
    on_disk = json.loads((out / "run.json").read_text())
    assert on_disk["samples"] == r.samples == r.run["samples"]
    assert on_disk["arm"] is True and on_disk["plan"] == r.plan
    # The arm's joint trajectories travel with each step.
    assert all(step["motion"] for step in r.plan)
    assert r.raw_actions.shape == (len(r.plan), len(r.plan[0]["raw_action"]))
    assert r.observations.shape == (len(r.plan) + 1, len(r.run["start_state"]))
    assert r.observations.dtype == np.float32
    assert np.array_equal(r.observations[-1], np.array(r.plan[-1]["state"], dtype=np.float32))
    replayed = curio.replay(out)
    assert replayed == {"task": "three-stack", "steps": len(r.plan), "goal_reached": True}


def test_the_same_options_give_the_same_run_and_no_folder_without_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a = curio.plan("blocks-3", seed=4, max_samples=20_000, policy="random")
    b = curio.plan("blocks-3", seed=4, max_samples=20_000, policy="random")
    assert a.solved and a.out is None
    assert (a.samples, a.plan) == (b.samples, b.plan)
    assert a.run["policy"] == "random"
    assert list(tmp_path.iterdir()) == []


def test_options_are_the_commands_and_bad_ones_are_its_one_line_errors(tmp_path):
    r = curio.plan("three-stack", seed=1, no_arm=True, curiosity="none", max_samples=300)
    assert (r.solved, r.status, r.samples) == (False, "budget:samples", 300)
    assert r.run["arm"] is False and r.run["curiosity"] == "none"
    for kwargs, message in [
        ({"task": "three-stak"}, "unknown task 'three-stak'"),
        ({"task": "three-stack", "max_samples": "many"}, "invalid value 'many'"),
        ({"task": "three-stack", "curiosity": "telepathy"}, "telepathy"),
        ({"task": "three-stack", "colour": "red"}, "unexpected argument '--colour'"),
        ({"task": "simple-2d", "curiosity": "se"}, "se"),
        ({"resume": str(tmp_path)}, "--resume is not offered here"),
        ({}, "required"),
    ]:
        with pytest.raises(curio.CurioError, match=message) as e:
            curio.plan(**kwargs)
        assert "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(curio.CurioError, match="run.json"):
        curio.replay(tmp_path)


def test_ctrl_c_stops_the_run_at_a_sample_boundary_and_its_folder_says_aborted(tmp_path):
    out = tmp_path / "run"
    # A process started in the background by a non-interactive shell inherits SIGINT ignored, and
    # Python then installs no KeyboardInterrupt handler: install it, as an interactive one has.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            curio.plan("five-stack", seed=2, curiosity="none", max_samples=10**7, out=out)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "aborted" and 0 < run["samples"] < 10**7
    # The stop flag was lowered again: the next run is not aborted at once.
    assert curio.plan("blocks-3", seed=4, max_samples=20_000).solved
