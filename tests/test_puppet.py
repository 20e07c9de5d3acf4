"""The performance post-processing chain (issue 16), model level: smoothing, response curves,
auto-blink / idle, triggers, confidence, settings validation."""
import math

import numpy as np
import pytest

from model.analysis import FrameResult, RegionState
from model.behaviours import AutoBlink, AutoBlinkSettings, Trigger, Triggers
from model.puppet import (PuppetChain, PuppetSettingsError, check_puppet_settings, confidence_of,
                          training_spread)
from model.response import CurveError, ResponseCurve, ResponseCurves, fit_from_calibration
from model.smoothing import (CrSmoother, OneEuro, added_latency_frames, hold_frames,
                             state_switches_per_minute)

REGIONS = [("CR3", (4, 6)), ("CR5", (9, 11, 13))]


def frame(i, cr3=(-1, 0.0), cr5=(-1, 0.0), status="tracked", distance=0.1):
    regions = {"CR3": RegionState(cr3[0], cr3[1], distance),
               "CR5": RegionState(cr5[0], cr5[1], distance)}
    state = np.zeros(16, np.float32)
    for m, v in (cr3, cr5):
        if m >= 0:
            state[m] = v
    return FrameResult(i, state, status, regions)


# ---- smoothing -----------------------------------------------------------------------------

def test_strength_zero_is_the_identity():
    s = CrSmoother((9, 11), 0.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        m, v = int(rng.choice([-1, 9, 11])), float(rng.random())
        out = s(m, v if m >= 0 else 0.0)
        assert (out.muscle, out.intensity) == (m, v if m >= 0 else 0.0)


def test_hysteresis_removes_one_frame_flicker_and_delays_onset_by_the_hold():
    s = CrSmoother((9,), 1.0)
    assert hold_frames(1.0) == 4
    seq = [(-1, 0)] * 5 + [(9, 0.8)] + [(-1, 0)] * 5          # a one-frame blip
    assert all(s(m, v).muscle == -1 for m, v in seq)
    outs = [s(9, 0.8).muscle for _ in range(6)]
    assert outs[:3] == [-1, -1, -1] and outs[3:] == [9, 9, 9]


def test_one_euro_steadies_noise_but_follows_a_fast_step():
    rng = np.random.default_rng(1)
    f = OneEuro(min_cutoff=0.5, beta=2.0, fps=30)
    noisy = 0.5 + 0.05 * rng.standard_normal(300)
    out = np.array([f(x) for x in noisy])
    assert out[50:].std() < 0.5 * noisy[50:].std()
    g = OneEuro(min_cutoff=0.5, beta=2.0, fps=30)
    step = [g(0.0) for _ in range(10)] + [g(1.0) for _ in range(15)]
    assert step[-1] > 0.9


def test_latency_grows_with_strength():
    latencies = [added_latency_frames(s) for s in (0.0, 0.5, 1.0)]
    assert latencies[0] == 0
    assert latencies[0] < latencies[1] < latencies[2]


def test_switches_per_minute_counts_changes():
    muscles = np.array([[-1], [9], [9], [-1]] * 15)          # 60 frames at 30 fps = 2 s
    assert state_switches_per_minute(muscles, 30.0) == pytest.approx(30 / (2 / 60))   # -1,9,9,-1: two per four frames


# ---- response curves -----------------------------------------------------------------------

def test_monotone_curve_passes_through_points_and_never_decreases():
    pts = [[0, 0], [0.2, 0.6], [0.3, 0.62], [1, 1]]
    c = ResponseCurve(pts)
    for x, y in pts:
        assert c(x) == pytest.approx(y)
    xs = np.linspace(0, 1, 1001)
    assert np.all(np.diff(c(xs)) >= -1e-12)


@pytest.mark.parametrize("pts", [[[0, 0]], [[0, 0.5], [1, 0.2]], [[0.5, 0], [0.4, 1]],
                                 [[0, 0], [1, 1.5]], "nope"])
def test_bad_curves_are_refused(pts):
    with pytest.raises(CurveError):
        ResponseCurve(pts)


def test_curves_apply_per_muscle_and_unknown_muscle_is_refused():
    curves = ResponseCurves({"zygomatic_left": [[0, 0], [0.5, 0.9], [1, 1]]})
    state = np.zeros(16, np.float32)
    state[9], state[10] = 0.5, 0.5
    out = curves.apply(state)
    assert out[9] == pytest.approx(0.9) and out[10] == pytest.approx(0.5)
    with pytest.raises(CurveError, match="not a muscle"):
        ResponseCurves({"nose_wiggle": [[0, 0], [1, 1]]})


class _Model:
    region = "CR5"

    def __init__(self, early: bool):
        rng = np.random.default_rng(2)
        n = 40
        intensity = np.linspace(0, 1, n)
        look = np.sqrt(intensity) if early else intensity      # how far the look has moved
        base, direction = np.eye(8)[0], np.eye(8)[1]
        sig = base[None] + 0.8 * look[:, None] * direction[None]
        neutral = base[None] + 0.002 * rng.standard_normal((10, 8))
        all_sig = np.vstack([neutral, sig])
        self.signatures = all_sig / np.linalg.norm(all_sig, axis=1, keepdims=True)
        self.muscle = np.r_[np.full(10, -1), np.full(n, 9)]
        self.intensity = np.r_[np.zeros(10), intensity]


def test_fit_from_calibration_rises_early_for_an_early_look():
    early = ResponseCurve(fit_from_calibration(_Model(True), 9))
    linear = ResponseCurve(fit_from_calibration(_Model(False), 9))
    assert early(0.25) > linear(0.25) + 0.1
    assert abs(linear(0.5) - 0.5) < 0.15


# ---- behaviours ----------------------------------------------------------------------------

def test_auto_blink_off_by_default_and_blinks_when_enabled():
    chain = PuppetChain(REGIONS, {}, fps=30)
    assert all(chain.process(frame(i)).state.max() == 0 for i in range(400))
    settings = {"auto_blink": {"enabled": True, "per_minute": 20, "after_s": 1.0}}
    chain = PuppetChain(REGIONS, settings, fps=30)
    blinks = [chain.process(frame(i)).state[6] for i in range(30 * 20)]
    onsets = sum(1 for a, b in zip(blinks, blinks[1:]) if a == 0 and b > 0)
    assert 4 <= onsets <= 10          # ~20 per minute over 19 s
    assert max(blinks) == pytest.approx(1.0)


def test_auto_blink_waits_while_the_actor_blinks():
    s = AutoBlinkSettings(enabled=True, per_minute=60, after_s=1.0)
    blink = AutoBlink(s, {6: "CR3"}, 30)
    for i in range(300):
        own = (6, 0.9) if i % 20 == 0 else (-1, 0.0)
        out = blink({"CR3": own})
        if own[0] < 0:
            assert out["CR3"] == own


def test_idle_only_after_the_hold_when_lost():
    regions = [("CR1", (1, 3))]
    chain = PuppetChain(regions, {"idle": {"enabled": True}}, fps=30, lost_hold_s=0.5)
    lost = FrameResult(0, np.zeros(16, np.float32), "lost", {"CR1": RegionState(-1, 0.0, math.nan)})
    values = [chain.process(lost).state[1] for _ in range(120)]
    assert max(values[:15]) == 0
    assert 0 < max(values) <= 0.13


def test_triggers_hold_and_latch():
    t = Triggers([Trigger("B", "CR3", 6, 1.0, "hold"), Trigger("S", "CR5", 9, 0.7, "latch")])
    states = {"CR3": (-1, 0.0), "CR5": (-1, 0.0)}
    t.press("B")
    assert t.apply(states)["CR3"] == (6, 1.0)
    t.release("B")
    assert t.apply(states) == states
    t.press("S"); t.release("S")
    assert t.apply(states)["CR5"] == (9, 0.7)
    t.press("S")
    assert t.apply(states) == states
    assert not t.press("Q")
    assert Trigger.from_dict({"key": "b", "region": "CR3"}).key == "B"


def test_trigger_forces_over_smoothing_and_curves_shape_the_output():
    settings = {"smoothing": {"CR5": 1.0}, "curves": {"zygomatic_left": [[0, 0], [0.5, 1], [1, 1]]},
                "triggers": [{"key": "1", "region": "CR5", "muscle": "zygomatic_left",
                              "intensity": 0.5, "mode": "hold"}]}
    chain = PuppetChain(REGIONS, settings)
    chain.triggers.press("1")
    out = chain.process(frame(0))
    assert out.regions["CR5"].muscle == 9 and out.state[9] == pytest.approx(1.0)


# ---- confidence ----------------------------------------------------------------------------

def test_confidence_relative_to_the_training_spread():
    assert confidence_of(0.05, 0.1) == 1.0
    assert confidence_of(0.3, 0.1) == pytest.approx(1 / 3)
    assert confidence_of(math.nan, 0.1) == 0.0
    spread = training_spread(_Model(False))
    assert 0 < spread < 0.2
    chain = PuppetChain(REGIONS, {}, spreads={"CR3": 0.1, "CR5": 0.1})
    assert chain.confidence(frame(0, distance=0.05)) == {"CR3": 1.0, "CR5": 1.0}
    assert chain.confidence(frame(0, status="lost")) == {"CR3": 0.0, "CR5": 0.0}


def test_spread_is_measured_across_calibration_takes():
    class Two:
        signatures = np.array([[1, 0, 0], [1, 0, 0], [0.8, 0.6, 0], [0.8, 0.6, 0]], float)
        take = np.array([0, 0, 1, 1])
    # the same take's copies are ignored: the nearest of the other take is 0.632 away
    assert training_spread(Two()) == pytest.approx(math.sqrt(2 - 2 * 0.8))


# ---- settings ------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, words", [
    ({"smoothing": {"CR3": 2}}, "smoothing"),
    ({"curves": {"zygomatic_left": [[0, 1], [1, 0]]}}, "monotone"),
    ({"auto_blink": {"enabled": "yes"}}, "auto_blink"),
    ({"triggers": [{"key": "1", "region": "CR3", "muscle": "x"}]}, "not a muscle"),
    ({"triggers": [{"key": "1", "region": "CR3"}, {"key": "1", "region": "CR5"}]}, "twice"),
    ({"wobble": 1}, "unknown"),
])
def test_bad_puppet_settings_are_refused(bad, words):
    with pytest.raises(PuppetSettingsError, match=words):
        check_puppet_settings(bad)


def test_project_validates_puppet_settings_on_set_and_on_load():
    from model.errors import CoartError, ProjectLoadError
    from model.project import Project, _decode_settings
    from model.regions import load_default_template
    project = Project(load_default_template())
    assert project.settings["puppet"] == {}
    project.set_setting("puppet", {"smoothing": {"CR3": 0.5}})
    assert project.settings["puppet"]["smoothing"] == {"CR3": 0.5}
    assert check_puppet_settings(project.settings["puppet"])["auto_blink"] == {"enabled": False}
    with pytest.raises(CoartError, match="smoothing"):
        project.set_setting("puppet", {"smoothing": {"CR3": -1}})
    with pytest.raises(ProjectLoadError, match="puppet"):
        _decode_settings({"puppet": {"curves": {"mentalis": [[0, 0]]}}})
    assert PuppetChain.from_project(project).smoothers["CR3"].strength == 0.5


# ---- head motion ---------------------------------------------------------------------------

REFERENCE = np.array([[100.0, 100.0], [200.0, 100.0], [100.0, 150.0], [200.0, 150.0]])


def moved(roll_deg=0.0, scale=1.0, shift=(0.0, 0.0)):
    c = REFERENCE.mean(axis=0)
    t = math.radians(roll_deg)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    return (REFERENCE - c) @ rot.T * scale + c + np.array(shift)


def test_head_pose_is_measured_from_the_points():
    from model.head_motion import measure_pose
    pose = measure_pose(moved(10.0, 1.2, (20.0, -10.0)), REFERENCE)
    assert pose.roll == pytest.approx(10.0, abs=1e-6)
    assert pose.scale == pytest.approx(0.2, abs=1e-6)
    assert (pose.x, pose.y) == (pytest.approx(0.2), pytest.approx(-0.1))
    assert abs(pose.yaw) < 1e-6 and abs(pose.pitch) < 1e-6
    turned = REFERENCE.copy()
    turned[[1, 3], 1] += [-5.0, 5.0]              # the right edge looks taller: turned
    assert measure_pose(turned, REFERENCE).yaw > 5


def test_head_motion_off_by_default_gain_and_dead_zone():
    from model.head_motion import NEUTRAL_POSE, HeadMotion, apply_to_image
    chain = PuppetChain(REGIONS, {})
    f = frame(0)
    f.points = moved(10.0)
    assert chain.head_pose(f) == NEUTRAL_POSE
    head = HeadMotion({"enabled": True, "gain": {"roll": 0.5}, "dead_zone": {"roll": 2.0}}, REFERENCE)
    assert head(moved(1.5)).roll == 0.0                       # inside the dead zone
    assert head(moved(10.0)).roll == pytest.approx(4.0)       # (10 - 2) * 0.5
    assert head(None).roll == pytest.approx(4.0)              # lost: held
    image = np.zeros((50, 80, 4), np.uint8)
    image[20:30, 30:50] = 255
    assert apply_to_image(image, NEUTRAL_POSE) is image
    shifted = apply_to_image(image, head(moved(0.0, 1.0, (10.0, 0.0))))   # x: 0.1 width - dead zone
    assert shifted[25, 38, 3] == 255 and shifted[25, 36, 3] == 0   # 0.09 x 80 = 7.2 px right
    with pytest.raises(PuppetSettingsError, match="head"):
        check_puppet_settings({"head": {"gain": {"roll": 9}}})


def test_vmc_bundle_carries_the_head_bone():
    pytest.importorskip("pythonosc")
    from pythonosc.osc_bundle import OscBundle
    from model.head_motion import HeadPose
    from model.vmc import BONE_ADDRESS, VmcSender, head_quaternion
    sender = VmcSender("127.0.0.1", 9)
    bundle = OscBundle(sender.bundle(np.zeros(16, np.float32), HeadPose(roll=30.0, x=0.5)).dgram)
    first = next(iter(bundle))
    assert first.address == BONE_ADDRESS and first.params[0] == "Head"
    assert first.params[1] == pytest.approx(0.05)
    q = first.params[4:]
    assert sum(v * v for v in q) == pytest.approx(1.0, abs=1e-5)
    assert q[2] == pytest.approx(-math.sin(math.radians(15)), abs=1e-5)
    assert head_quaternion(HeadPose()) == (0.0, 0.0, 0.0, 1.0)
    no_head = OscBundle(sender.bundle(np.zeros(16, np.float32)).dgram)
    assert all(m.address != BONE_ADDRESS for m in no_head)
    sender.close()


def test_render_smooth_runs_states_through_the_projects_chain():
    from model.project import Project
    from model.regions import load_default_template
    from model.render import _through_puppet
    project = Project(load_default_template())
    project.set_setting("puppet", {"curves": {"mentalis": [[0, 0], [0.5, 1], [1, 1]]}})
    state = np.zeros(16, np.float32)
    state[15], state[9] = 0.5, 0.5
    (img, out, normalised), = list(_through_puppet(project, [(None, state, None)], 30.0))
    assert out[15] == pytest.approx(1.0) and out[9] == pytest.approx(0.5)


def test_auto_blink_is_deterministic_so_takes_replay():
    settings = {"auto_blink": {"enabled": True, "per_minute": 30, "after_s": 0.5, "seed": 3}}
    runs = []
    for _ in range(2):
        chain = PuppetChain(REGIONS, settings)
        runs.append(np.stack([chain.process(frame(i)).state for i in range(600)]))
    np.testing.assert_array_equal(*runs)
    chain.reset()
    np.testing.assert_array_equal(np.stack([chain.process(frame(i)).state for i in range(600)]),
                                  runs[0])


def test_the_empty_puppet_setting_that_project_open_does_not_check_is_valid():
    """Project.open skips model.puppet's check for {} (the default): it must pass it."""
    from model.puppet import DEFAULT_PUPPET
    assert check_puppet_settings({}) == check_puppet_settings(DEFAULT_PUPPET)
