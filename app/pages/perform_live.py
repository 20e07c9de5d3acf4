"""The Perform page's live path: what the analysis thread hands over (LiveResult), the feeds
(AnalysisFeed: a source analysed live; ReplayFeed: a recorded take) and LiveThread, the
QThread that reads, analyses and composites, leaving the newest result in a one-slot mailbox
(see app/pages/perform.py for the threading rules).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QThread, Signal

from model.catalogue import N_MUSCLES, components
from model.character import Character, level_of
from model.compositor import DEFAULT_FEATHER, Compositor
from model.errors import CancelledError
from model.takes import LED_STATUSES, Take, TakeRecorder


# ---- what the analysis thread hands over ----------------------------------------------------

@dataclass
class LiveResult:
    index: int                       # frame index in the source / take
    frame: np.ndarray | None         # grayscale input (None: a take recorded without frames)
    normalised: np.ndarray | None    # float32 normalised frame, None when LEDs were lost
    state: np.ndarray                # float32 (16,)
    region_levels: list[tuple[int, int]]   # (muscle, level) per CR in template order
    leds: np.ndarray | None
    led_status: str | None
    composite: np.ndarray            # RGBA character
    read_time: float                 # perf_counter() when the frame was read
    confidence: list[float] | None = None   # per CR in template order (None: a replay)
    triggers: tuple[str, ...] = ()          # trigger keys on (live, or as recorded in a take)
    raw_state: np.ndarray | None = None     # the analysis' state before the puppet chain


class AnalysisFeed:
    """Frames of a video or camera, analysed with the project's Analyzer."""

    paced = True                     # False for a live camera: take frames as they come

    def __init__(self, project, spec, loop: bool = True, camera: bool = False):
        """`spec`: a video path, or with `camera` a camera's device (an index; a video path
        stands in for a camera in tests, read as a live device)."""
        self.project, self.spec, self.loop, self.camera = project, spec, loop, camera
        self.source = self.analyzer = None
        self.fps = 30.0
        self.chain = None            # model.puppet.PuppetChain, built in open()
        self.confidence: list[float] | None = None   # the last frame's, per CR
        self.raw_state: np.ndarray | None = None     # ... and its state before the chain
        self.head = None                             # model.head_motion.HeadPose

    def open(self) -> None:
        """In the analysis thread: open the source, build the analyzer (TrainingError when a
        CR is untrained)."""
        from model.frames import CameraSource, open_source
        self.analyzer = self.project.analyzer()
        size = tuple(self.project.template.frame_size)
        self.source = (CameraSource(self.spec, working_size=size) if self.camera
                       else open_source(self.spec, working_size=size))
        self.fps = self.source.fps or 30.0
        self.paced = not isinstance(self.source, CameraSource)
        self.regions = self.project.template.names()
        self.set_puppet(self.project.settings.get("puppet", {}))

    def set_puppet(self, settings: dict) -> None:
        """(Re)build the puppet chain (smoothing, curves, behaviours, triggers) from the
        "puppet" setting; in the analysis thread."""
        from model.puppet import PuppetChain
        old = self.chain
        self.chain = PuppetChain.from_project(self.project, self.fps, settings)
        if old is not None:          # keys still held / latched stay on
            self.chain.triggers.on = {i for i, t in enumerate(self.chain.triggers.bindings)
                                      if any(t.key == o.key for o in old.triggers.active())}

    def frames(self) -> Iterator[tuple[int, np.ndarray]]:
        while True:
            count = 0
            frames = iter(self.source) if self.paced else _newest_frames(self.source)
            for count, img in enumerate(frames, start=1):
                yield count - 1, img
            if not (self.loop and self.paced and count):
                return
            self.analyzer.reset()
            self.chain.reset()

    def process(self, index: int, img: np.ndarray, levels: int):
        result = self.analyzer.analyze_frame(img, index)
        confidence = self.chain.confidence(result)
        self.confidence = [confidence[n] for n in self.regions]
        self.raw_state = result.state
        self.head = self.chain.head_pose(result)
        result = self.chain.process(result)
        # The bars name a combination (pseudo-muscle); takes store its first muscle (below).
        pairs = [(s.combination if s.combination >= 0 else s.muscle,
                  level_of(s.intensity, levels) if s.muscle >= 0 else 0)
                 for s in (result.regions[n] for n in self.regions)]
        normalised = None if result.led_status == "lost" else self.analyzer.last_normalised
        return (result.state, pairs, self.analyzer.last_points, result.led_status,
                normalised)

    def close(self) -> None:
        if self.source is not None:
            self.source.close()


class ReplayFeed:
    """A recorded take, frame by frame at its fps (once). The take holds the states after the
    puppet chain (triggers included), so it replays exactly as performed."""

    paced = True
    camera = False
    chain = None
    confidence = raw_state = None

    def set_puppet(self, settings: dict) -> None:
        self.puppet = settings

    def __init__(self, take: Take, puppet: dict | None = None):
        self.take = take
        self.fps = take.fps
        self.head = None
        self.puppet = puppet or {}      # the bindings that find the take's swap sets again

    def swaps_at(self, index: int) -> list[tuple[str, str]]:
        """The swap sets the take's recorded trigger keys showed in frame `index`."""
        from model.behaviours import Trigger, swaps_for_keys
        bindings = [Trigger.from_dict(t) for t in self.puppet.get("triggers", [])]
        return swaps_for_keys(bindings, self.take.triggers_at(index))

    @property
    def moves_head(self) -> bool:
        return self.take.head is not None

    def open(self) -> None:
        pass

    def frames(self) -> Iterator[tuple[int, np.ndarray | None]]:
        frames = self.take.frames
        for i in range(len(self.take)):
            yield i, None if frames is None else frames[i]

    def process(self, index: int, img, levels: int):
        take = self.take
        self.head = take.head_at(index) if take.head is not None else None
        state = take.states[index]
        pairs = [(m, level_of(float(state[m]), levels) if m >= 0 else 0)
                 for m in take.region_muscles[index].tolist()]
        return state, pairs, None, LED_STATUSES[int(take.led_status[index])], None

    def close(self) -> None:
        pass


def _newest_frames(source) -> Iterator[np.ndarray]:
    """A live camera through a grabber thread that keeps only the newest frame: frames that
    arrive while the analysis is busy are dropped instead of queueing in the driver."""
    newest: list[np.ndarray] = []
    arrived = threading.Condition()
    done = threading.Event()

    def grab() -> None:
        try:
            for frame in source:
                with arrived:
                    newest[:] = [frame]
                    arrived.notify()
                if done.is_set():
                    return
        finally:
            done.set()
            with arrived:
                arrived.notify()

    grabber = threading.Thread(target=grab, name="camera grabber", daemon=True)
    grabber.start()
    try:
        while True:
            with arrived:
                while not newest and not done.is_set():
                    arrived.wait()
                if not newest:
                    return
                frame = newest.pop()
            yield frame
    finally:
        done.set()


class LiveThread(QThread):
    """Analysis and compositing off the GUI thread; see the module docstring."""

    resultReady = Signal()
    failed = Signal(object)          # the exception
    ended = Signal()                 # the source ran out (a take, a non-looping video)

    def __init__(self, feed, character: Character, speed: float | None,
                 feather: int = DEFAULT_FEATHER):
        super().__init__()
        self.feed = feed
        self.feather = feather           # the project's feather width (model.compositor)
        self.speed = speed
        self._lock = threading.Lock()
        self._compositor = None
        self._pending_character: Character | None = character
        self._result: LiveResult | None = None
        self._gui_waiting = False        # a resultReady is on its way to the GUI
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._taken = threading.Event()      # the GUI took the newest result
        self._taken.set()
        self._recorder: TakeRecorder | None = None
        self._vmc_sender = None             # model.vmc.VmcSender: OSC out, or None
        self._trigger_events: list[tuple[str, bool]] = []   # (key, pressed), for the thread
        self._pending_puppet: dict | None = None
        self.processed = 0
        self.skipped = 0

    # -- GUI side ---------------------------------------------------------------------------
    def set_character(self, character: Character) -> None:
        """Composite with `character` from the next frame (a snapshot: later edits of the
        original need another call)."""
        with self._lock:
            self._pending_character = character.duplicate(character.name)

    def take_result(self) -> LiveResult | None:
        with self._lock:
            result, self._result = self._result, None
            self._gui_waiting = False
            self._taken.set()
        return result

    @property
    def paused(self) -> bool:
        return self._paused.is_set()

    def set_paused(self, paused: bool) -> None:
        if paused:
            self._paused.set()
        else:
            self._paused.clear()

    def start_recording(self, regions, keep_frames: bool) -> None:
        with self._lock:
            self._recorder = TakeRecorder(regions, self.feed.fps, keep_frames)

    def set_vmc_sender(self, sender) -> None:
        """Send every analysed frame as VMC blendshapes through `sender` (None: stop)."""
        with self._lock:
            self._vmc_sender = sender

    def trigger(self, key: str, pressed: bool) -> None:
        """A trigger key went down / up: applied from the next analysed frame."""
        with self._lock:
            self._trigger_events.append((key, pressed))

    def set_puppet(self, settings: dict) -> None:
        """New puppet settings (smoothing, curves, ...) from the next frame."""
        with self._lock:
            self._pending_puppet = settings

    def stop_recording(self) -> TakeRecorder | None:
        with self._lock:
            recorder, self._recorder = self._recorder, None
        return recorder

    def stop(self) -> None:
        self._stop.set()
        self.wait()

    # -- thread side ------------------------------------------------------------------------
    def run(self) -> None:
        try:
            self.feed.open()
            self._loop()
        except CancelledError:
            pass
        except Exception as err:      # shown by the page: a CoartError as a message
            self.failed.emit(err)
        finally:
            self.feed.close()

    def _loop(self) -> None:
        start, position = time.perf_counter(), 0
        for index, img in self.feed.frames():
            if self._stop.is_set():
                return
            if self._paused.is_set():
                self._wait_while_paused()
                start, position = time.perf_counter(), 0   # resume from here, unhurried
            position += 1
            if self.speed is None:
                # As fast as possible, but no faster than the GUI shows: analysing frames
                # nobody sees would only take the GIL and a core from the GUI thread.
                if not self._wait_for_gui():
                    return
            elif self.feed.paced:
                lateness = (time.perf_counter() - start) * self.feed.fps * self.speed - position
                if lateness > 1.0:          # more than a frame behind: skip, do not queue
                    self.skipped += 1
                    continue
                if lateness < 0 and self._stop.wait(-lateness / (self.feed.fps * self.speed)):
                    return
            self._process(index, img)
        self.ended.emit()

    def _triggers_on(self, index: int, chain) -> tuple[str, ...]:
        if chain is not None:
            return tuple(t.key for t in chain.triggers.active())
        take = getattr(self.feed, "take", None)
        return take.triggers_at(index) if take is not None else ()

    def _swaps_on(self, index: int, chain) -> list[tuple[str, str]]:
        """The swap sets shown in this frame: the live triggers', or a take's as recorded."""
        if chain is not None:
            return chain.swaps()
        swaps_at = getattr(self.feed, "swaps_at", None)
        return swaps_at(index) if swaps_at is not None else []

    def _wait_for_gui(self) -> bool:
        """Until the GUI has taken the last result; False when asked to stop meanwhile."""
        while not self._taken.wait(0.05):
            if self._stop.is_set():
                return False
        return not self._stop.is_set()

    def _wait_while_paused(self) -> None:
        while self._paused.is_set() and not self._stop.wait(0.02):
            pass

    def _process(self, index: int, img) -> None:
        read_time, read_clock = time.perf_counter(), time.monotonic()
        with self._lock:
            character, self._pending_character = self._pending_character, None
            puppet, self._pending_puppet = self._pending_puppet, None
            events, self._trigger_events = self._trigger_events, []
        if puppet is not None and hasattr(self.feed, "set_puppet"):
            self.feed.set_puppet(puppet)
        chain = getattr(self.feed, "chain", None)
        if chain is not None:
            for key, pressed in events:
                chain.triggers.press(key) if pressed else chain.triggers.release(key)
        if character is not None:
            self._compositor = Compositor(character, self.feather)
        state, pairs, leds, status, normalised = self.feed.process(
            index, img, self._compositor.character.levels)
        composite = self._compositor.composite(state, swaps=self._swaps_on(index, chain))
        head = getattr(self.feed, "head", None)
        moving = head is not None and (chain.head.enabled if chain is not None
                                       else getattr(self.feed, "moves_head", False))
        if moving:
            from model.head_motion import apply_to_image
            composite = apply_to_image(composite, head)
        with self._lock:
            sender = self._vmc_sender
        if sender is not None:
            sender.send_frame(state, head if moving else None)
        result = LiveResult(index, img, normalised, state, pairs, leds, status, composite,
                            read_time, confidence=getattr(self.feed, "confidence", None),
                            raw_state=getattr(self.feed, "raw_state", None),
                            triggers=self._triggers_on(index, chain))
        with self._lock:
            if self._recorder is not None:
                self._recorder.append(state, [_single(m) for m, _ in pairs], status or "lost",
                                      img if self._recorder.keep_frames else None,
                                      () if chain is None else
                                      tuple(t.key for t in chain.triggers.active()),
                                      head=head if moving else None,
                                      time=(read_clock if getattr(self.feed, "camera", False)
                                            else index / self.feed.fps))
            self._result = result
            self._taken.clear()
            notify, self._gui_waiting = not self._gui_waiting, True
        self.processed += 1
        if notify:
            self.resultReady.emit()


def _single(muscle: int) -> int:
    """A take's per-CR muscle: a combination is stored as its first muscle (the take's state
    vector carries all of them)."""
    return muscle if muscle < N_MUSCLES else components(muscle)[0]
