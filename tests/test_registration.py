"""One registration path (issue 9): gaps, blackouts, re-acquisition, the technician's seeds
honoured by every caller, and a project created from seeds when an LED is hidden."""
from __future__ import annotations

import numpy as np
import pytest

from model.errors import LedError
from model.frames import write_video
from model.leds import LedParams, LedTracker, detect_leds, learn_bounds, reference_from_clicks
from model.project import LED_SEEDS_KEY, Project, parse_led_seeds
from model.registration import (LOST, FrameRegistration, LedRegistrar, Track, fill_gaps,
                                fill_gaps_stream, is_session_video, registrar_for, track_frames,
                                track_video)
from tests.led_scenes import NEUTRAL_LEDS, scene

SIGMA = 6.0


def leds_at(i: int) -> np.ndarray:
    return NEUTRAL_LEDS + np.array([0.4 * i, 0.2 * np.sin(i / 3)])


def frame(i: int, hidden=()) -> np.ndarray:
    """A scene whose LEDs drift slowly; `hidden` LEDs are off."""
    shown = [k for k in range(4) if k not in hidden]
    img = scene(leds_at(i)[shown] if shown else np.zeros((0, 2)), seed=i % 5, sigma=SIGMA)
    return img


# ---- gaps -----------------------------------------------------------------------------------

def _registered(x: float) -> FrameRegistration:
    return FrameRegistration(np.full((4, 2), x), "tracked", 1.0)


def test_a_short_gap_is_interpolated_a_long_one_and_the_ends_stay_lost():
    regs = [LOST, _registered(0.0), LOST, LOST, LOST, _registered(4.0)] + [LOST] * 5 + [_registered(9.0), LOST]
    statuses = [r.status for _, r in fill_gaps_stream(enumerate(regs), max_gap=3)]
    assert statuses == (["lost", "tracked"] + ["interpolated"] * 3 + ["tracked"] + ["lost"] * 5
                        + ["tracked", "lost"])
    filled = dict(fill_gaps_stream(enumerate(regs), max_gap=3))
    np.testing.assert_allclose(filled[2].points, 1.0)
    np.testing.assert_allclose(filled[4].points, 3.0)
    assert filled[3].confidence < 1.0 and filled[7].points is None


def test_fill_gaps_on_a_track_keeps_its_length_and_order():
    regs = [_registered(0.0), LOST, _registered(2.0)]
    track = track_frames(_Replay(regs), [np.zeros((2, 2), np.uint8)] * 3)
    filled = fill_gaps(track, 10)
    assert filled.statuses == ["tracked", "interpolated", "tracked"]
    np.testing.assert_allclose(filled.points[1], 1.0)
    assert fill_gaps(track, 0).statuses == track.statuses


class _Replay:
    """A registrar that replays given registrations (the protocol, for the gap logic)."""
    method = "replay"

    def __init__(self, regs):
        self.regs = list(regs)

    def update(self, img, frame=None):
        return self.regs[frame]

    def reset(self):
        pass

    @property
    def last_points(self):
        return None


# ---- blackout and re-acquisition --------------------------------------------------------------

def test_a_blackout_is_lost_to_the_frame_and_reacquired_on_the_next_visible_frame():
    dark = range(20, 60)
    frames = [frame(i, hidden=(0, 1, 2, 3) if i in dark else ()) for i in range(75)]
    reference = detect_leds(frames[0])
    registrar = LedRegistrar(learn_bounds(frames[0], reference))
    track = track_frames(registrar, frames)
    lost = [i for i, s in enumerate(track.statuses) if s == "lost"]
    assert lost == list(dark)
    assert track.statuses[60] in ("tracked", "redetected")
    np.testing.assert_allclose(track.points[60], leds_at(60), atol=0.3)


def test_one_led_off_is_lost_not_a_wrong_quad_and_comes_back():
    frames = [frame(i, hidden=(2,) if 10 <= i < 16 else ()) for i in range(22)]
    track = track_frames(LedRegistrar(), frames)
    assert [i for i, s in enumerate(track.statuses) if s == "lost"] == list(range(10, 16))
    np.testing.assert_allclose(track.points[16], leds_at(16), atol=0.3)


def test_lost_before_the_first_lock_is_lost_too():
    frames = [frame(i, hidden=(1,) if i < 5 else ()) for i in range(8)]
    track = track_frames(LedRegistrar(), frames)
    assert track.statuses[:5] == ["lost"] * 5 and track.statuses[5] == "redetected"


def test_learned_bounds_come_from_the_reference_leds():
    img = frame(0)
    params = learn_bounds(img, detect_leds(img))
    assert 200 < params.reference_level < 255
    assert 0.5 * np.pi * SIGMA ** 2 < params.reference_area < 3 * np.pi * SIGMA ** 2
    again = LedParams.from_dict(params.to_dict())  # stored in the project
    assert again.reference_level == params.reference_level


def test_a_second_light_near_an_led_does_not_steal_it():
    # A lamp reflection of LED size 14 px beside the top-right LED, from frame 3 on.
    frames = []
    for i in range(10):
        img = frame(i)
        if i >= 3:
            from tests.led_scenes import draw_leds
            img = draw_leds(img.astype(np.float32), leds_at(i)[[1]] + [14.0, 4.0], SIGMA)
        frames.append(img)
    track = track_frames(LedRegistrar(learn_bounds(frames[0], detect_leds(frames[0]))), frames)
    assert track.lost() == 0
    np.testing.assert_allclose(track.points, np.stack([leds_at(i) for i in range(10)]), atol=0.3)


# ---- seeds ----------------------------------------------------------------------------------

def test_clicks_snap_one_by_one_and_a_hidden_led_stays_where_clicked():
    img = frame(0, hidden=(1,))
    clicks = leds_at(0) + [2.0, -1.5]
    points, found = reference_from_clicks(img, clicks)
    assert found.tolist() == [True, False, True, True]
    np.testing.assert_allclose(points[[0, 2, 3]], leds_at(0)[[0, 2, 3]], atol=0.3)
    np.testing.assert_allclose(points[1], clicks[1])


def test_seed_text_is_parsed_and_bad_text_is_one_clear_error():
    np.testing.assert_allclose(parse_led_seeds("1,2 3,4 5,6 7,8"), [[1, 2], [3, 4], [5, 6], [7, 8]])
    for bad in ("1,2 3,4 5,6", "a,b c,d e,f g,h", "1,2,3 4,5 6,7 8,9"):
        with pytest.raises(LedError, match="four x,y"):
            parse_led_seeds(bad)


@pytest.fixture
def hidden_led_video(tmp_path):
    """A session whose neutral frame (0) and the next two hide the top-right LED."""
    frames = np.stack([frame(i, hidden=(1,) if i < 3 else ()) for i in range(30)])
    video = tmp_path / "session.mp4"
    write_video(video, frames, 25.0)
    return video


def test_a_hidden_led_on_the_neutral_frame_names_the_nearest_frame_and_seeds_create(tmp_path,
                                                                                    hidden_led_video):
    with pytest.raises(LedError, match=r"neutral frame 0 .*found in frame 3.*--seed-leds"):
        Project.create(tmp_path / "a.coart", hidden_led_video)
    clicks = leds_at(0)
    project = Project.create(tmp_path / "a.coart", hidden_led_video, led_seeds=clicks)
    np.testing.assert_allclose(project.led_reference, leds_at(0), atol=0.5)
    assert project.extra[LED_SEEDS_KEY] == {"0": clicks.tolist()}
    assert project.led_params.reference_level is not None  # learned from the visible three
    reopened = Project.open(tmp_path / "a.coart")
    assert reopened.led_seeds().keys() == {0}
    track = track_video(reopened)
    assert track.statuses[:3] == ["lost"] * 3 and "lost" not in track.statuses[3:]


def test_require_leds_false_creates_a_project_without_a_reference(tmp_path, hidden_led_video):
    project = Project.create(tmp_path / "b.coart", hidden_led_video, require_leds=False)
    assert project.led_reference is None and (tmp_path / "b.coart" / "project.json").is_file()


def test_registrar_for_honours_seeds_on_the_session_video_only(tmp_path, hidden_led_video):
    project = Project.create(tmp_path / "c.coart", hidden_led_video, led_seeds=leds_at(0))
    project.extra[LED_SEEDS_KEY]["20"] = (leds_at(20) + 1.0).tolist()
    seeded = track_video(project)
    assert seeded.statuses[20] == "seeded"
    assert track_video(project, seeds=False).statuses[20] != "seeded"
    assert registrar_for(project, seeds=False).seeds == {}
    assert is_session_video(project, hidden_led_video)
    assert not is_session_video(project, tmp_path / "other.mp4")


# ---- every caller honours the seeds ------------------------------------------------------------

@pytest.fixture
def seeds_only_project(tmp_path):
    """A session whose LEDs (small, sharp) full detection never finds with the paper's area
    window alone: only the technician's seed on the neutral frame starts the track."""
    from dataclasses import replace
    frames = np.stack([scene(leds_at(i), seed=i % 5, sigma=3.0) for i in range(16)])
    video = tmp_path / "small.mp4"
    write_video(video, frames, 25.0)
    paper_only = LedParams(find_area_factor=1.0)
    assert all(detect_leds(f, paper_only) is None for f in frames)
    project = Project.create(tmp_path / "s.coart", video, led_params=paper_only, led_seeds=leds_at(0))
    project.led_params = replace(project.led_params, reference_level=None, reference_area=None)
    return project, video


def test_populate_registers_the_session_through_the_seeds(seeds_only_project):
    from model.populate import _warp_frames
    from model.warp import PoseNormaliser
    project, _ = seeds_only_project
    normaliser = PoseNormaliser(project.led_reference, tuple(project.template.frame_size))
    with project.training_source() as source:
        seeded = _warp_frames(source, {4, 12}, normaliser, registrar_for(project), None, None)
    with project.training_source() as source:
        unseeded = _warp_frames(source, {4, 12}, normaliser, registrar_for(project, seeds=False),
                                None, None)
    assert sorted(seeded) == [4, 12] and unseeded == {}


def test_render_registers_the_session_video_through_the_seeds(seeds_only_project):
    from model.frames import open_source
    from model.render import _recorded_states
    project, video = seeds_only_project
    states = np.zeros((16, 16), np.float32)
    with open_source(video) as source:
        warped = [w for _, _, w in _recorded_states(project, states, source)]
    assert all(w is not None for w in warped)
    other = video.with_name("copy_of_another_take.mp4")
    write_video(other, np.stack([scene(leds_at(i), seed=1 + i % 5, sigma=3.0) for i in range(16)]), 25.0)
    with open_source(other) as source:
        assert all(w is None for _, _, w in _recorded_states(project, states, source))


def test_training_registers_through_the_seeds(seeds_only_project):
    project, _ = seeds_only_project
    registrar = registrar_for(project)
    with project.training_source() as source:
        statuses = [registrar.update(img, i).status for i, img in enumerate(source)]
    assert statuses[0] == "seeded" and "lost" not in statuses


# ---- the analyzer: offline interpolation, live hold then ease --------------------------------

from tests.test_analysis import LEDS, TEMPLATE, models  # noqa: E402,F401  (module fixture)
from tests.test_analysis import render as render_face  # noqa: E402


def test_offline_analysis_interpolates_a_short_gap_and_holds_a_long_one(models):  # noqa: F811
    from model.analysis import Analyzer
    active = render_face({11: 1.0})
    dark = render_face({11: 1.0}, leds=False)
    frames = np.stack([active] * 2 + [dark] * 3 + [active] * 2 + [dark] * 12 + [active])
    results = Analyzer(LEDS, TEMPLATE, models, stabilise=None, max_gap=10).analyze_source(frames)
    statuses = [r.led_status for r in results]
    assert statuses[2:5] == ["interpolated"] * 3 and statuses[7:19] == ["lost"] * 12
    assert all(r.regions["L"].muscle == 11 for r in results[2:5])
    assert all(not np.isnan(r.regions["L"].distance) for r in results[2:5])
    assert results[3].points is not None and results[10].points is None
    assert all(np.isnan(r.regions["L"].distance) for r in results[7:19])
    assert [r.index for r in results] == list(range(len(frames)))


def test_live_analysis_holds_then_eases_to_neutral(models):  # noqa: F811
    from model.analysis import Analyzer
    analyzer = Analyzer(LEDS, TEMPLATE, models, stabilise=None, hold_frames=2, ease_frames=4)
    first = analyzer.analyze_frame(render_face({11: 1.0}), 0)
    level = first.state[11]
    dark = render_face({}, leds=False)
    lost = [analyzer.analyze_frame(dark, i) for i in range(1, 9)]
    assert all(r.led_status == "lost" for r in lost)
    np.testing.assert_allclose([r.state[11] for r in lost],
                               level * np.array([1, 1, 0.75, 0.5, 0.25, 0, 0, 0]), atol=1e-6)
    assert lost[-1].regions["L"].muscle == -1
    back = analyzer.analyze_frame(render_face({11: 1.0}), 9)
    assert back.led_status != "lost" and back.state[11] > 0


def test_a_reacquired_quad_must_have_the_glasses_shape():
    """Two LEDs hidden and two highlights (the teeth) that with the other two make a fine
    parallelogram, but not the glasses' one: lost, not registered there."""
    from tests.led_scenes import draw_leds, face_background
    tracker = LedTracker()
    assert tracker.update(frame(0)).status == "redetected"
    spots = np.array([NEUTRAL_LEDS[0], [150.0, 160.0], NEUTRAL_LEDS[2], [150.0, 205.0]])
    fake = draw_leds(face_background(0), spots, SIGMA)
    assert detect_leds(fake) is not None          # alone it is four LEDs ...
    assert tracker.update(fake).status == "lost"  # ... but not this session's glasses
    assert tracker.update(frame(2)).status in ("tracked", "redetected")
