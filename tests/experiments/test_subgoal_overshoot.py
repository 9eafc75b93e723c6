"""experiments/subgoal_overshoot.py measures how far the level below went against the subgoal offsets: on the
point line (tests/point_line.py) with a scripted bottom level moving 0.05 per step, 0.15 per subgoal of 3 steps."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import load_script
from tests.test_hierarchy import script, windowed_agent


@pytest.mark.parametrize(("offset", "factor"), [(0.1, 1.5), (0.3, 0.5)])
def test_reach_factors_are_the_distance_walked_per_subgoal_over_the_offset(offset, factor):
    overshoot = load_script("experiments/subgoal_overshoot.py")
    trainer = windowed_agent(windows=1, offset=(offset,))
    bottom, top = trainer.agent.levels
    script(bottom, explore=0.5, greedy=0.5)
    script(top, explore=-1.0, greedy=-1.0)  # backwards: never reached, so every action is a hindsight one
    record = trainer.collect_episode()
    for episodes in (record.attempts[1], record.windows[1]):
        factors = overshoot.reach_factors(episodes, np.array([offset]))
        np.testing.assert_allclose(factors[:, 0], factor, atol=1e-5)
    (attempt,) = record.attempts[1]
    # The hindsight action is the offset reached; beyond the offsets, the nearest one the policy can propose.
    np.testing.assert_allclose(attempt.actions[:, 0], min(factor, 1.0), atol=1e-5)
