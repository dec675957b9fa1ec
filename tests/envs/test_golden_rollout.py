"""The env's behaviour is pinned by recorded rollouts (tests/envs/golden_rollout.py): a refactor must keep every
observation group, reward term and cost of every built-in task to 1e-6."""

import pytest
import torch
from golden_rollout import GOLDEN_DIR, golden_tasks, rollout


@pytest.mark.parametrize("task", golden_tasks())
def test_rollout_matches_the_recording(task):
    path = GOLDEN_DIR / f"{task}.pt"
    assert path.exists(), f"no golden rollout of {task!r}: record it with python tests/envs/golden_rollout.py {task}"
    want, got = torch.load(path), rollout(task)
    assert sorted(got) == sorted(want), "observation groups, reward terms or costs were added or removed"
    for key in want:
        torch.testing.assert_close(
            got[key], want[key], atol=1e-6, rtol=1e-6, msg=lambda m, key=key: f"{task} {key}: {m}"
        )


def test_the_recording_covers_resets_and_every_group():
    """The fixed actions make some worlds fall, so the recording also pins the reset path."""
    rec = torch.load(GOLDEN_DIR / "ladder_teacher.pt")
    assert rec["done"].sum() > 0
    assert {"obs/policy/sum", "obs/privileged/sum", "obs/height_scan/sum", "costs"} <= set(rec)
