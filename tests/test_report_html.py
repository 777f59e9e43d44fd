"""report.html: what the page holds, and that it works in a real browser (headless Chromium).

One short real run feeds every test: the thesis robot starts at Experiment 2's
pick-up pose with its hand at the cup, grasps it and lifts it (``reach(grasp)
→ grip(close) → reach(carry)``, 4 s on the kinematic backend). The browser
tests drive Debian's ``/usr/bin/chromium`` through playwright
(``python3 tasks.py test`` installs it when it is missing).
"""

from __future__ import annotations

import base64
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from cbdsl.binding.binder import bind
from cbdsl.report import RunLog, TickRecord, replay, series
from cbdsl.report.html import REPLAY_ID, TIMEPLOTS_ID, build_page, write_report
from cbdsl.report.timeplots import time_figure
from cbdsl.report.view3d import replay_figure
from cbdsl.running import RunSettings, run_bound
from cbdsl.sim.protocol import ObjectPose
from cbdsl.syntax import parse_policy

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: The page embeds ~5 MB of plotly.js; a loaded 2-core machine takes a while to parse it.
LOAD_TIMEOUT_MS = 180_000

_START = (
    "[start]\nbase = [2.6008, 7.4624]\nheading_deg = 1.908\n"
    "joints_deg = [100.08, 108.24, 174.62, 67.55, 50.44]\ngripper = 0.05\n\n"
)


def _policy(tmp: Path, main: str) -> str:
    world = Path("policies/worlds/experiment2.toml").read_text(encoding="utf-8")
    world = re.sub(r"\[start\]\n(?:[^\[\n][^\n]*\n)*", _START, world, count=1)
    (tmp / "at_the_cup.toml").write_text(world, encoding="utf-8")
    text = Path("policies/experiment2.cb").read_text(encoding="utf-8")
    head = text[: text.index("main =")]
    head = head.replace("world experiment2", f'world "{(tmp / "at_the_cup.toml").resolve()}"')
    return head + f"main = {main}\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """(label, bound, log, summary) of the grasp-and-lift run."""
    tmp = tmp_path_factory.mktemp("report")
    bound = bind(parse_policy(_policy(tmp, "reach(grasp) → grip(close) → reach(carry)")))
    r = run_bound(bound, RunSettings(backend="kinematic", max_time=4.0), label="with composition")
    return ("with composition", bound, r.log, r.summary.to_json())


@pytest.fixture(scope="module")
def report(run, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("html") / "report.html"
    return write_report([run], path)


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: `python3 tasks.py test` installs it (apt-get)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


def _load(pg, report: Path) -> None:
    """Open ``report`` and wait until both plotly figures are drawn."""
    pg.goto(report.as_uri(), timeout=LOAD_TIMEOUT_MS)
    pg.wait_for_function(
        f"() => ['{REPLAY_ID}', '{TIMEPLOTS_ID}'].every("
        "id => { const g = document.getElementById(id); return g && g._fullLayout; })",
        timeout=LOAD_TIMEOUT_MS,
    )
    pg.wait_for_timeout(1000)


@pytest.fixture(scope="module")
def page(browser, report):
    """The report opened in Chromium, with every console message and page error it raised."""
    pg = browser.new_page(viewport={"width": 1400, "height": 1000})
    messages: list[tuple[str, str]] = []
    pg.on("console", lambda m: messages.append((m.type, m.text)))
    pg.on("pageerror", lambda e: messages.append(("pageerror", str(e))))
    fetched: list[str] = []

    def offline(route) -> None:  # the page must need nothing but itself
        url = route.request.url
        if url.startswith(("file:", "data:", "blob:")):
            route.continue_()
        else:
            fetched.append(url)
            route.abort()

    pg.route("**/*", offline)
    _load(pg, report)
    pg.messages, pg.fetched = messages, fetched
    yield pg
    pg.close()


def _pixels(png: bytes) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    return np.asarray(Image.open(BytesIO(png)).convert("RGB"), dtype=int)


def _closeup_box(page) -> dict:
    """The close-up scene's box on the page (the second 3-D scene, which follows the base)."""
    return page.evaluate(
        f"""() => {{
        const gd = document.getElementById('{REPLAY_ID}'), r = gd.getBoundingClientRect();
        const s = gd._fullLayout.scene2.domain, m = gd._fullLayout.margin;
        const pw = r.width - m.l - m.r, ph = gd._fullLayout.height - m.t - m.b;
        return {{x: r.left + window.scrollX + m.l + s.x[0] * pw,
                 y: r.top + window.scrollY + m.t + (1 - s.y[1]) * ph,
                 width: (s.x[1] - s.x[0]) * pw, height: (s.y[1] - s.y[0]) * ph}};
    }}"""
    )


# ------------------------------------------------------------------ the file


def test_the_page_is_one_file_that_fetches_nothing(run, report) -> None:
    text = report.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=", text), "a script is loaded from elsewhere"
    assert not re.search(r"<link[^>]+href=", text), "a stylesheet is loaded from elsewhere"
    assert f'id="{REPLAY_ID}"' in text and f'id="{TIMEPLOTS_ID}"' in text


def test_the_page_states_its_decimation_rule(run) -> None:
    n = len(run[2].ticks)
    page = build_page([run], max_frames=n // 5)
    k = replay.frame_stride(n, n // 5)
    shown = len(replay.frame_ticks(n, n // 5))
    assert k > 1
    assert f"one tick in every {k} ({shown} frames of {n} ticks" in page
    assert f"every tick ({n} frames of {n} ticks" in build_page([run])


@pytest.mark.parametrize("n, most", [(1, 400), (7, 3), (400, 400), (401, 400), (2896, 400)])
def test_frames_are_every_kth_tick_and_the_last(n: int, most: int) -> None:
    idx = replay.frame_ticks(n, most)
    k = replay.frame_stride(n, most)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert len(idx) <= most + 1
    assert set(np.diff(idx[:-1]).tolist()) <= {k}
    if n > 1:
        assert 0 < idx[-1] - idx[-2] <= k


def test_compare_runs_share_the_report(run, tmp_path) -> None:
    bound = run[1]
    short = run_bound(bound, RunSettings(backend="kinematic", max_time=1.0), label="main, 1 s")
    other = ("main, 1 s", bound, short.log, short.summary.to_json())
    text = write_report([run, other], tmp_path / "r.html").read_text(encoding="utf-8")
    assert "base path, main, 1 s" in text and "hand path, main, 1 s" in text
    assert "<th>with composition</th><th>main, 1 s</th>" in text
    assert f"events of main, 1 s ({len(short.events)})" in text


# ------------------------------------------------------------------ in the browser


def test_the_page_loads_offline_without_console_errors(page) -> None:
    errors = [m for m in page.messages if m[0] in ("error", "pageerror")]
    assert errors == []
    assert page.fetched == []


def test_the_3d_view_renders(page) -> None:
    box = _closeup_box(page)
    pixels = _pixels(page.screenshot(clip=box, full_page=True))
    dark = (pixels.sum(axis=2) < 200).sum()  # the arm's links are drawn near-black
    assert pixels.std() > 10, "the 3-D view is blank"
    assert dark > 100, "nothing dark (no arm) in the close-up"


def test_moving_the_slider_moves_the_robot(page, run) -> None:
    box = _closeup_box(page)
    before = _pixels(page.screenshot(clip=box, full_page=True))
    rail = page.locator(f"#{REPLAY_ID} .slider-rail-rect").bounding_box()
    page.mouse.click(rail["x"] + 0.95 * rail["width"], rail["y"] + rail["height"] / 2)
    page.wait_for_function(
        f"() => document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0].active > 0",
        timeout=60_000,
    )
    page.wait_for_timeout(1500)
    after = _pixels(page.screenshot(clip=box, full_page=True))
    changed = np.abs(before - after).sum(axis=2) > 60
    assert changed.mean() > 0.002, "the close-up did not change"
    # the arm moved: near-black (link) pixels appear or vanish
    links_before = before.sum(axis=2) < 200
    links_after = after.sum(axis=2) < 200
    assert (links_before ^ links_after).sum() > 50
    # and the time plots' cursor followed the slider to the frame shown
    active = page.evaluate(
        f"() => {{ const s = document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0];"
        " return parseFloat(s.steps[s.active].value); }"
    )
    cursor = page.evaluate(f"() => document.getElementById('{TIMEPLOTS_ID}').layout.shapes[0].x0")
    assert active > 1.0 and cursor == pytest.approx(active, abs=1e-3)
    title = page.evaluate(f"() => document.getElementById('{REPLAY_ID}').layout.title.text")
    assert f"t = {active:.2f} s" in title


def test_the_timeline_lists_the_runs_events(page, run) -> None:
    log = run[2]
    rows = page.locator("#events tr.event")
    assert rows.count() == len(log.events)
    kinds = [rows.nth(i).get_attribute("data-kind") for i in range(rows.count())]
    assert kinds == [e.kind for e in log.events]
    assert "grasp" in kinds
    names = page.evaluate(f"() => document.getElementById('{TIMEPLOTS_ID}').data.map(t => t.name)")
    for kind in {e.kind for e in log.events}:
        count = sum(e.kind == kind for e in log.events)
        assert f"{kind} ({count})" in names


def test_a_screenshot_shows_robot_world_and_timeline(page, tmp_path) -> None:
    path = tmp_path / "report.png"
    page.evaluate("() => window.scrollTo(0, 0)")
    page.screenshot(path=str(path), full_page=True)
    pixels = _pixels(path.read_bytes())
    replay_box = page.locator(f"#{REPLAY_ID}").bounding_box()
    plots_box = page.locator(f"#{TIMEPLOTS_ID}").bounding_box()
    for box in (replay_box, plots_box):
        y0, y1 = int(box["y"]), int(box["y"] + box["height"])
        x0, x1 = int(box["x"]), int(box["x"] + box["width"])
        assert pixels[y0:y1, x0:x1].std() > 10
    assert pixels.shape[0] >= plots_box["y"] + plots_box["height"] - 1


# ------------------------------------------------------------------ what the plots show


def test_hand_errors_are_distances_to_the_target_within_its_step(run) -> None:
    _, bound, log, _ = run
    errors = {e.target: e for e in series.hand_errors(bound, log)}
    grasp = errors["grasp"]
    steps = np.array([t.step for t in log.ticks])
    point = np.array(bound.world_model.targets["grasp"].point)
    expected = np.linalg.norm(log.ee_history() - point, axis=1)
    np.testing.assert_allclose(grasp.error[steps == 0], expected[steps == 0], atol=1e-12)
    assert np.isnan(grasp.error[steps != 0]).all()
    assert grasp.tolerance == bound.world_model.targets["grasp"].tolerance


def test_joint_fractions_place_each_joint_in_its_limits(run) -> None:
    _, bound, log, _ = run
    joints = series.joint_fractions(bound, log)
    assert [j.name for j in joints] == ["theta1", "theta2", "theta3", "theta4", "theta5"]
    for j in joints:
        np.testing.assert_allclose(j.lower + j.fraction * (j.upper - j.lower), j.angle, atol=1e-12)
        assert ((j.fraction >= -1e-9) & (j.fraction <= 1 + 1e-9)).all()


def test_recorded_wall_times_and_object_poses_reach_the_report(run) -> None:
    """A log whose ticks carry ``wall_s`` and ``objects`` gets a wall-time plot and its poses."""
    label, bound, log, s = run
    fields = {f.name for f in dataclasses.fields(TickRecord)}

    @dataclasses.dataclass(frozen=True)
    class Recorded(TickRecord):
        wall_s: float | None = None
        objects: tuple[ObjectPose, ...] = ()

    make = TickRecord if {"wall_s", "objects"} <= fields else Recorded
    kept = [name for name in fields if name not in ("wall_s", "objects")]
    cup = (9.0, 9.0, 0.05)  # not where the world puts it: the report must take it from the log
    ticks = [
        make(
            **{k: getattr(t, k) for k in kept},
            wall_s=0.001 * (i % 7 + 1),
            objects=(ObjectPose("cup", cup, False),),
        )
        for i, t in enumerate(log.ticks)
    ]
    recorded = RunLog(coordinates=log.coordinates, ticks=ticks, events=log.events)
    times = time_figure([(label, bound, recorded, s)])
    assert "tick wall time [ms]" in [a.text for a in times.layout.annotations]
    wall = next(t for t in times.data if t.name == "wall time")
    np.testing.assert_allclose(np.asarray(wall.y), [1000 * t.wall_s for t in ticks])
    spec = replay_figure([(label, bound, recorded, s)])
    objects = next(d for d in spec["data"] if d.get("name", "").startswith("objects"))
    x = np.frombuffer(base64.b64decode(objects["x"]["bdata"]), dtype="<f4")
    assert x.tolist() == [9.0]


def _active(page) -> int:
    return page.evaluate(
        f"() => document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0].active"
    )


def test_play_advances_the_replay_and_pause_stops_it(page) -> None:
    rail = page.locator(f"#{REPLAY_ID} .slider-rail-rect").bounding_box()
    page.mouse.click(rail["x"] + 2, rail["y"] + rail["height"] / 2)
    # wait for the click to take effect (a loaded machine renders late), not a fixed time
    page.wait_for_function(
        f"() => document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0].active === 0",
        timeout=LOAD_TIMEOUT_MS,
    )
    start = _active(page)
    buttons = page.locator(f"#{REPLAY_ID} .updatemenu-button")
    labels = [buttons.nth(i).text_content() for i in range(buttons.count())]
    assert labels == ["▶ 0.5×", "▶ 1×", "▶ 2×", "▶ 4×", "❚❚ pause"]
    buttons.nth(1).click()
    try:
        page.wait_for_function(
            f"() => document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0].active > {start}",
            timeout=LOAD_TIMEOUT_MS,
        )
    finally:
        buttons.nth(4).click()  # paused whatever happens: the next tests share the page
    page.wait_for_timeout(500)
    paused = _active(page)
    page.wait_for_timeout(1500)
    assert _active(page) == paused > start


def test_clicking_an_event_moves_the_replay_there(page, run) -> None:
    log = run[2]
    (grasp,) = [e for e in log.events if e.kind == "grasp"]
    kinds = sorted({e.kind for e in log.events})
    # the timeline's event markers are the plot's SVG scatter traces, one per kind, sorted
    traces = page.locator(f"#{TIMEPLOTS_ID} .scatterlayer .trace")
    assert traces.count() == len(kinds)
    traces.nth(kinds.index("grasp")).locator("path.point").first.click(force=True)
    page.wait_for_function(
        f"() => {{ const s = document.getElementById('{REPLAY_ID}')._fullLayout.sliders[0];"
        f" return Math.abs(parseFloat(s.steps[s.active].value) - {grasp.time}) < 0.03; }}",
        timeout=LOAD_TIMEOUT_MS,
    )
    title = page.evaluate(f"() => document.getElementById('{REPLAY_ID}').layout.title.text")
    assert f"t = {grasp.time:.2f} s" in title


# ------------------------------------------------------------------ Experiment 2, whole


@pytest.fixture(scope="module")
def experiment2(tmp_path_factory):
    """Experiment 2 as shipped, the whole run (kinematic backend), and its report."""
    path = Path("policies/experiment2.cb")
    bound = bind(parse_policy(path.read_text(encoding="utf-8"), file=str(path)))
    r = run_bound(bound, RunSettings(backend="kinematic", max_time=400.0), label="experiment 2")
    report = tmp_path_factory.mktemp("e2") / "report.html"
    write_report([("experiment 2", bound, r.log, r.summary.to_json())], report)
    return r, report


def test_experiment2s_summary_alone_shows_the_cup_delivered(experiment2) -> None:
    r, _ = experiment2
    s = r.summary.to_json()
    assert s["outcome"] == "converged"
    cup = s["objects"]["cup"]
    assert not cup["held"] and cup["release"] is not None
    assert cup["final_from_release_xy_m"] < 0.05
    assert [step["index"] for step in s["steps"]] == list(range(9))
    assert all(step["outcome"] == "converged" for step in s["steps"])
    starts = [step["start_s"] for step in s["steps"]]
    assert starts == sorted(starts) and s["steps"][-1]["end_s"] == pytest.approx(s["sim_time_s"])


def test_a_screenshot_of_experiment2s_report_shows_robot_world_and_timeline(
    browser, experiment2, tmp_path
) -> None:
    r, report = experiment2
    pg = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    _load(pg, report)
    shot = tmp_path / "experiment2.png"
    pg.screenshot(path=str(shot), full_page=True)
    pixels = _pixels(shot.read_bytes())
    for element in (REPLAY_ID, TIMEPLOTS_ID):
        box = pg.locator(f"#{element}").bounding_box()
        y0, y1 = int(box["y"]), int(box["y"] + box["height"])
        x0, x1 = int(box["x"]), int(box["x"] + box["width"])
        assert pixels[y0:y1, x0:x1].std() > 10  # the robot and world; the timeline's plots
    rows = pg.locator("#events tr.event")
    assert rows.count() == len(r.log.events)
    kinds = {rows.nth(i).get_attribute("data-kind") for i in range(rows.count())}
    assert {"grasp", "release", "advance"} <= kinds
    assert not errors
    pg.close()
