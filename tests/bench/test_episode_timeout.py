"""A hung episode becomes an error row naming the timeout; the other controllers of the trial still run."""

import time

import numpy as np
import pytest

from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.plan import Trial
from grasptune_sdk.bench.runner import EpisodeTimeout, TrialWorker, episode_deadline
from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.protocols import PolicyOutput


def test_deadline_interrupts_a_python_loop_and_disarms():
    t0 = time.monotonic()
    with pytest.raises(EpisodeTimeout, match="0.2 s"):
        with episode_deadline(0.2):
            while True:
                time.sleep(0.01)
    assert time.monotonic() - t0 < 2.0
    with episode_deadline(0.2):
        pass
    time.sleep(0.3)  # an alarm left armed would raise here
    with episode_deadline(0):  # off
        time.sleep(0.01)


class HangingPolicy:
    name, refines = "hang", True

    def reset(self, proposal):
        pass

    def act(self, obs):
        while True:
            time.sleep(0.01)
        return PolicyOutput(np.zeros(4))  # pragma: no cover


def test_hung_controller_is_recorded_and_the_trial_goes_on(tmp_path, monkeypatch):
    config = EvalConfig(controllers=("scripted", "raw"), classes=("apple",), trials=1, tactile_shape=(100, 175),
                        episode_timeout_s=1.0)
    worker = TrialWorker(config, str(tmp_path))
    real_policy = worker.policy
    monkeypatch.setattr(worker, "policy", lambda name, ckpt: HangingPolicy() if name == "scripted" else real_policy(name, ckpt))
    rows = worker.run_trial(Trial("oracle", "apple", 0.0, 0, 7), ["scripted", "raw"])
    hung, raw = rows
    assert hung.error and "episode_timeout_s" in hung.reason and not hung.stable_hold
    assert raw.stable_hold and not raw.error
    worker.world.close()


def test_timeout_range_is_checked():
    with pytest.raises(InvalidInputError, match="episode_timeout_s"):
        EvalConfig(classes=("apple",), episode_timeout_s=-1.0)
