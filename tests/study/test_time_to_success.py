"""Time to success read from a run's histories, on hand-made cases; a run launched to be followed stops on Ctrl-C."""

import signal

from ideas.study.time_to_success import (
    Evaluation,
    TrainingProcess,
    best_by,
    evaluations,
    seconds_to,
    steps_to,
)
from tests.conftest import TINY, tracking_uri

HISTORY = evaluations(
    success=[(10, 0.0), (20, 0.5), (30, 0.85), (40, 0.7), (50, 0.95)],
    seconds=[(10, 12.0), (20, 25.0), (30, 40.0), (40, 52.0), (50, 70.0)],
)


def test_histories_are_paired_by_step_and_steps_logged_once_are_left_out():
    paired = evaluations(success=[(20, 0.5), (10, 0.0), (30, 1.0)], seconds=[(10, 1.0), (20, 2.0)])
    assert paired == [Evaluation(10, 1.0, 0.0), Evaluation(20, 2.0, 0.5)]


def test_time_and_steps_to_the_first_evaluation_at_the_threshold():
    assert seconds_to(0.8, HISTORY) == 40.0 and steps_to(0.8, HISTORY) == 30
    assert seconds_to(0.9, HISTORY) == 70.0 and steps_to(0.9, HISTORY) == 50
    assert seconds_to(0.5, HISTORY) == 25.0  # at the threshold counts
    assert seconds_to(0.99, HISTORY) is None and steps_to(0.99, HISTORY) is None


def test_the_best_success_within_a_training_time():
    assert best_by(11.9, HISTORY) == 0.0  # before the first evaluation
    assert best_by(51.0, HISTORY) == 0.85  # a later dip does not lower it
    assert best_by(1e9, HISTORY) == 0.95


def test_a_run_started_where_ctrl_c_is_ignored_still_stops_on_it(tmp_path):
    """A shell without job control starts background jobs with SIGINT ignored; a run launched from such a process
    must still stop on the Ctrl-C that :meth:`TrainingProcess.stop` sends, even before the run's own handler."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        run = TrainingProcess([*TINY, "n_epochs=1000"], tmp_path / "run", tracking_uri(tmp_path))
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        run.process.send_signal(signal.SIGINT)  # at once, while the run still imports
        assert run.process.wait(timeout=120) != 0
    finally:
        run.process.kill()
        run.wait()
