"""experiments/plot_subgoals.py records what its figure shows: on the point line (tests/point_line.py) with
scripted levels, the path of the achieved goal and every subgoal with the point it was proposed from; the walls of
AntFourRooms' arena, rooms and doorways, read from its model."""

from __future__ import annotations

import numpy as np

from ideas.envs.ant_four_rooms import ARENA, wall_segments
from ideas.envs.registry import ENVS, make_env
from tests.conftest import load_script
from tests.test_hierarchy import point_agent, script


def episode_panels(fig) -> list:
    """The figure's panels of test episodes (titled "test episode N: …")."""
    return [ax for ax in fig.axes if ax.get_title().startswith("test episode")]


def test_a_trace_holds_the_path_and_each_subgoal_from_where_it_was_proposed():
    # Subgoal offsets of 0.3 · 0.5 = +0.15 from where each is proposed; the bottom moves 0.1 per step; H = 2.
    plot = load_script("experiments/plot_subgoals.py")
    trainer = point_agent(offset=(0.3,))
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)
    script(top, explore=0.5, greedy=0.5)
    trace = plot.play(trainer, seed=5000)
    np.testing.assert_allclose(np.concatenate(trace.path), [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-6)
    origins, subgoals = zip(*trace.proposals, strict=True)
    np.testing.assert_allclose(np.concatenate(origins), [0.0, 0.2], atol=1e-6)
    np.testing.assert_allclose(np.concatenate(subgoals), [0.15, 0.35], atol=1e-6)
    np.testing.assert_allclose(trace.goal, [0.8])
    assert trace.success == 0.0


def test_the_figure_has_one_panel_per_episode_with_its_subgoals(tmp_path):
    plot = load_script("experiments/plot_subgoals.py")
    one = plot.Trace(path=[np.zeros(2), np.ones(2)], proposals=[(np.zeros(2), np.ones(2))], goal=np.ones(2))
    two = plot.Trace(path=[np.zeros(2), np.ones(2)], proposals=[(np.zeros(2), np.ones(2))] * 2, goal=np.ones(2))
    fig = plot.figure([one, two], threshold=0.1, title="two episodes")
    panels = episode_panels(fig)
    assert len(panels) == 2
    # Per panel: one marker per subgoal, and the start.
    assert [sum(len(c.get_offsets()) for c in ax.collections) for ax in panels] == [1 + 1, 2 + 1]
    assert plot.draw([one], 0.1, "one episode", tmp_path / "subgoals.png").is_file()


def test_more_episodes_than_a_row_holds_wrap_onto_further_rows():
    plot = load_script("experiments/plot_subgoals.py")
    trace = plot.Trace(path=[np.zeros(2), np.ones(2)], goal=np.ones(2))
    fig = plot.figure([trace] * (plot.PANELS_PER_ROW + 2), threshold=0.1, title="six episodes")
    panels = episode_panels(fig)
    assert len(panels) == plot.PANELS_PER_ROW + 2
    assert len({round(ax.get_position().y0, 3) for ax in panels}) == 2  # two rows
    assert sum(not ax.axison for ax in fig.axes) == plot.PANELS_PER_ROW - 2  # the second row's empty places


def test_the_four_rooms_walls_are_the_arenas_four_and_the_six_pieces_between_its_doorways():
    plot = load_script("experiments/plot_subgoals.py")
    params = ENVS["AntFourRooms"].Parameters()
    found = plot.walls(make_env("AntFourRooms", params))
    assert len(found) == 4 + 6
    inner = [(tuple(c), tuple(h)) for c, h in wall_segments(params.door_width)]
    for centre, half in inner:
        assert any(np.allclose(w.centre, centre) and np.allclose(w.half, half) for w in found)
    outer = [w for w in found if np.abs(w.centre).max() > ARENA]  # the arena's walls stand just outside ±ARENA
    assert len(outer) == 4
    fig = plot.figure([plot.Trace(path=[np.zeros(2), np.ones(2)], goal=np.ones(2))], 0.4, "arena", found)
    (panel,) = fig.axes
    assert sum(type(p).__name__ == "Rectangle" for p in panel.patches) == 10
