"""The PNG figures: legends beside the axes, object paths with their grasps and releases.

The runs here are written by hand as real :class:`TickRecord` rows in
Experiment 2's world: the hand carries the cup from the pick-up to the table.
The object poses are recorded per tick (``TickRecord.objects``) in one log and
left out in another, which reconstructs them from the grasp and release events.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from cbdsl.report import Event, MemberRecord, RunLog, TickRecord
from cbdsl.report.plots import plot_runs, runs_figure
from cbdsl.report.replay import grasp_marks, held_intervals, object_tracks
from cbdsl.sim.protocol import ObjectPose
from cbdsl.world.load import load_world
from cbdsl.world.plot import world_figure


@dataclass(frozen=True)
class _RecordedTick(TickRecord):
    """A tick with the wall time and object poses the scheduler records (when it does)."""

    wall_s: float | None = None
    objects: tuple[ObjectPose, ...] = ()


_FIELDS = {f.name for f in dataclasses.fields(TickRecord)}
Tick = TickRecord if {"wall_s", "objects"} <= _FIELDS else _RecordedTick

GRASP_T, RELEASE_T, PERIOD = 1.0, 2.0, 0.05


@pytest.fixture(scope="module")
def world():
    return load_world("experiment2")


def _log(world, *, record_objects: bool) -> RunLog:
    """The hand goes from the cup (3, 7.5, 0.05) up and across to the table's release point."""
    coords = ("x", "y", "theta", "theta1", "theta2", "theta3", "theta4", "theta5", "opening")
    log = RunLog(coordinates=coords)
    cup = world.objects["cup"].centre
    release = np.array([8.5, 7.5, 0.25])
    times = np.arange(0.0, 3.0 + 1e-9, PERIOD)
    for t in times:
        s = np.clip((t - GRASP_T) / (RELEASE_T - GRASP_T), 0.0, 1.0)
        ee = (1 - s) * cup + s * release + np.array([0.0, 0.0, 0.3 * np.sin(np.pi * s)])
        held = GRASP_T <= t < RELEASE_T
        if t < GRASP_T:
            at = cup
        elif held:
            at = ee
        else:
            at = release - np.array([0.0, 0.0, 0.1])  # dropped onto the table
        extra = {}
        if record_objects:
            extra = {"objects": (ObjectPose("cup", tuple(map(float, at)), held),), "wall_s": 0.004}
        make = Tick if record_objects else TickRecord
        log.ticks.append(
            make(
                time=float(t),
                step=0,
                q=np.array([ee[0] - 0.4, 7.5, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.02]),
                command=np.zeros(9),
                scale=1.0,
                members=(MemberRecord("H^<Manip>φ(release)", 1.0 - s, "running", 0.1),),
                ee=ee,
                **extra,
            )
        )
    log.events += [
        Event(GRASP_T, "grasp", step=0, detail="", data={"subject": "cup"}),
        Event(RELEASE_T, "release", step=0, detail="opened", data={"subject": "cup"}),
    ]
    log.outcome = "converged"
    return log


def test_recorded_object_poses_are_the_track(world) -> None:
    log = _log(world, record_objects=True)
    (track,) = object_tracks(world, log)
    assert track.recorded and track.name == "cup"
    expected = np.array([t.objects[0].position for t in log.ticks])
    np.testing.assert_array_equal(track.positions, expected)
    assert track.held.tolist() == [t.objects[0].held for t in log.ticks]


def test_without_poses_a_held_object_rides_at_the_hand(world) -> None:
    log = _log(world, record_objects=False)
    (track,) = object_tracks(world, log)
    assert not track.recorded
    assert held_intervals(log, "cup") == [(GRASP_T, RELEASE_T)]
    times, ee = log.times(), log.ee_history()
    inside = (times >= GRASP_T) & (times <= RELEASE_T)
    np.testing.assert_array_equal(track.positions[inside], ee[inside])
    np.testing.assert_array_equal(
        track.positions[times < GRASP_T],
        [world.objects["cup"].centre] * int((times < GRASP_T).sum()),
    )
    # let go, it stays where the hand released it
    last = ee[np.flatnonzero(inside)[-1]]
    np.testing.assert_array_equal(
        track.positions[times > RELEASE_T], [last] * int((times > RELEASE_T).sum())
    )


def test_grasp_and_release_marks_sit_on_the_path(world) -> None:
    log = _log(world, record_objects=True)
    (track,) = object_tracks(world, log)
    marks = grasp_marks(log, track)
    assert [(k, t) for k, _, t in marks] == [("grasp", GRASP_T), ("release", RELEASE_T)]
    for _, at, t in marks:
        i = int(np.argmin(np.abs(log.times() - t)))
        np.testing.assert_array_equal(at, track.positions[i])


def _overlaps(a, b) -> bool:
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_the_runs_figure_draws_object_paths_and_keeps_its_legend_off_the_axes(world) -> None:
    log = _log(world, record_objects=True)
    fig = runs_figure(world, {"carry": log}, base_height=0.215, footprint_radius=0.26)
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    (legend,) = fig.legends
    box = legend.get_window_extent(renderer)
    top, side = fig.axes[:2]
    for ax in (top, side):
        assert not _overlaps(box, ax.get_window_extent(renderer))
    labels = [t.get_text() for t in legend.get_texts()]
    assert {"path of cup, carry", "grasp of cup, carry", "release of cup, carry"} <= set(labels)
    (track,) = object_tracks(world, log)
    path = next(line for line in top.lines if line.get_label() == "path of cup, carry")
    np.testing.assert_array_equal(path.get_xydata(), track.positions[:, :2])
    side_path = next(line for line in side.lines if line.get_label() == "path of cup, carry")
    np.testing.assert_array_equal(side_path.get_xydata(), track.positions[:, [0, 2]])
    grasp = next(line for line in top.lines if line.get_label() == "grasp of cup, carry")
    np.testing.assert_array_equal(grasp.get_xydata()[0], world.objects["cup"].centre[:2])


def test_plot_runs_writes_the_png(world, tmp_path) -> None:
    from PIL import Image

    out = plot_runs(
        world, {"carry": _log(world, record_objects=False)}, tmp_path / "f.png", base_height=0.215
    )
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 800 and im.size[1] > 400


def test_the_world_figures_legend_is_beside_the_axes(world) -> None:
    fig = world_figure(world, 0.215, 0.26)
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    (ax,) = fig.axes
    legend = ax.get_legend()
    assert legend is not None
    assert legend.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1
