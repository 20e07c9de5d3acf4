"""Character page, driven as an artist would: pick a character, click a state, paint with the
mouse, import a PNG (file drop, clipboard), drag a CR rectangle, populate from the training
video, new/duplicate/rename, save with the project — and undo/redo restore exactly."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
from PySide6.QtGui import QDragEnterEvent, QDragMoveEvent, QDropEvent, QImage
from PySide6.QtWidgets import QApplication

from app.pages import Page
from app.pages.character import CharacterDialogs, CharacterPage
from model.character_editing import place_image
from app.pages.character_commands import NEUTRAL_TARGET, library_for
from app.window import Dialogs, MainWindow
from model.character import Character
from model.labels import Labels
from model.project import Project
from model.regions import Template
from model.settings import AppSettings
from tests.project_helpers import LABELS, write_tiny_session

pytestmark = pytest.mark.gui
SMILE_STATE = ("CR5", 9, 2)          # zygomatic_left, level 2


class Answers(CharacterDialogs):
    def __init__(self):
        self.names: list[str] = []
        self.image = None
        self.confirmations: list[bool] = []
        self.asked: list[str] = []
        self.sizes: list = []
        self.size_defaults: list = []

    def confirm(self, parent, title, question):
        self.asked.append(question)
        return self.confirmations.pop(0) if self.confirmations else False

    def ask_text(self, parent, title, label, default):
        return self.names.pop(0) if self.names else default

    def open_image(self, parent, title):
        return self.image

    def ask_drawing_size(self, parent, default, aspect):
        self.size_defaults.append(default)
        return self.sizes.pop(0) if self.sizes else default


class DiscardOnClose(Dialogs):
    def __init__(self):
        self.errors: list[str] = []

    def ask_save_changes(self, parent, name):
        return "discard"

    def show_error(self, parent, title, message):
        self.errors.append(f"{title}: {message}")


@pytest.fixture(scope="module")
def saved_project(tmp_path_factory):
    folder = tmp_path_factory.mktemp("character_page")
    video, regions = write_tiny_session(folder)
    Project.create(folder / "p.coart", video, labels=Labels.from_dict(LABELS),
                   regions=Template.from_dict(regions))
    return folder / "p.coart"


@pytest.fixture()
def window(qtbot, saved_project, tmp_path):
    project = Project.open(saved_project)
    project.save(tmp_path / "p.coart")
    answers = Answers()
    dialogs = DiscardOnClose()
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=dialogs,
                     page_factory=lambda key: CharacterPage(dialogs=answers)
                     if key == "character" else Page())
    qtbot.addWidget(win)
    win.resize(1300, 820)
    win.show()
    win.set_project(project)
    win.show_page("character")
    win.answers = answers
    win.errors = dialogs.errors
    return win


def page_of(window) -> CharacterPage:
    return window.pages["character"]


def choose(page: CharacterPage, text: str) -> None:
    """Pick a character in the combo box as the user does (the combo's `activated`)."""
    index = page.character_combo.findText(text)
    assert index >= 0, f"{text!r} not offered"
    page.character_combo.setCurrentIndex(index)
    page.character_combo.activated.emit(index)


def click_state(qtbot, page: CharacterPage, state) -> None:
    cell = page.grid.cell_rect(*state)
    page.grid.ensureVisible(cell.center().x(), cell.center().y())
    qtbot.mouseClick(page.grid.surface, Qt.MouseButton.LeftButton, pos=cell.center())
    assert page.target == state


def drag(qtbot, widget, points: list[QPointF]) -> None:
    first, *rest = [p.toPoint() for p in points]
    qtbot.mousePress(widget, Qt.MouseButton.LeftButton, pos=first)
    for p in rest:
        qtbot.mouseMove(widget, pos=p)
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, pos=rest[-1])


def stroke_across(qtbot, page: CharacterPage) -> None:
    """A horizontal brush stroke across the middle of the canvas layer."""
    canvas = page.canvas
    w, h = canvas.layer_size()
    drag(qtbot, canvas, [canvas.layer_to_widget(w * f, h / 2) for f in (0.2, 0.4, 0.6, 0.8)])


def test_brush_stroke_changes_the_sample_and_one_undo_restores_it(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    character = page.character()
    assert character.name == "pip" and page.library.names() == ["pip"]
    click_state(qtbot, page, SMILE_STATE)
    before = character.samples[SMILE_STATE].copy()
    page.canvas.set_colour((255, 0, 0))
    page.canvas.set_brush_size(6)
    stroke_across(qtbot, page)
    after = character.samples[SMILE_STATE].copy()
    changed = np.any(after != before, axis=2)
    assert changed.sum() > 20
    ys, xs = np.nonzero(changed)
    assert abs(ys.mean() - before.shape[0] / 2) < 4            # along the middle row
    assert after[ys, xs, 0].mean() > before[ys, xs, 0].mean()   # redder
    assert window.undo_stack.count() == 2                       # copy pip, one stroke
    assert np.array_equal(page.canvas.layer(), after)

    window.undo_stack.undo()
    assert np.array_equal(character.samples[SMILE_STATE], before)
    assert np.array_equal(page.canvas.layer(), before)
    window.undo_stack.redo()
    assert np.array_equal(character.samples[SMILE_STATE], after)
    assert np.array_equal(page.canvas.layer(), after)


def test_first_stroke_on_an_empty_state_is_undone_to_empty(qtbot, window):
    page = page_of(window)
    page.new_blank()
    character = page.character()
    assert character.name == "character" and not character.samples
    click_state(qtbot, page, SMILE_STATE)
    assert not page.grid.is_filled(*SMILE_STATE)
    stroke_across(qtbot, page)
    assert SMILE_STATE in character.samples and page.grid.is_filled(*SMILE_STATE)
    assert page.grid.fill_count("CR5") == (1, 12)
    window.undo_stack.undo()
    assert SMILE_STATE not in character.samples and not page.grid.is_filled(*SMILE_STATE)


def test_painting_the_neutral_drawing(qtbot, window):
    page = page_of(window)
    page.new_blank()
    character = page.character()
    before = character.neutral.copy()
    qtbot.mouseClick(page.neutral_button, Qt.MouseButton.LeftButton)
    assert page.target == NEUTRAL_TARGET and page.canvas.layer_size() == character.size
    stroke_across(qtbot, page)
    assert (character.neutral != before).any()
    window.undo_stack.undo()
    assert np.array_equal(character.neutral, before)


def write_png(path, rgba: np.ndarray) -> None:
    Image.fromarray(rgba, "RGBA").save(path)


def drop_file(page: CharacterPage, state, path) -> None:
    """Drop a file from the file manager onto a grid cell."""
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    pos = QPointF(page.grid.cell_rect(*state).center())
    for kind in (QDragEnterEvent, QDragMoveEvent, QDropEvent):
        event = kind(pos, Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton,
                     Qt.KeyboardModifier.NoModifier)
        QApplication.sendEvent(page.grid.surface, event)
        assert event.isAccepted()


def test_importing_a_png_fills_the_state(qtbot, window, tmp_path):
    page = page_of(window)
    page.new_blank()
    character = page.character()
    _, _, w, h = character.rects["CR5"]
    picture = np.zeros((h, w, 4), np.uint8)
    picture[..., 1] = 200
    picture[..., 3] = 255
    write_png(tmp_path / "green.png", picture)
    drop_file(page, SMILE_STATE, tmp_path / "green.png")
    assert page.target == SMILE_STATE
    np.testing.assert_array_equal(character.samples[SMILE_STATE], picture)
    assert page.grid.is_filled(*SMILE_STATE)
    window.undo_stack.undo()
    assert SMILE_STATE not in character.samples and not page.grid.is_filled(*SMILE_STATE)

    # From a file chooser, half size: only the middle is covered.
    window.undo_stack.redo()
    other = ("CR6", 10, 1)
    click_state(qtbot, page, other)
    page.import_scale.setValue(50)
    window.answers.image = tmp_path / "green.png"
    qtbot.mouseClick(page.import_file_button, Qt.MouseButton.LeftButton)
    placed = character.samples[other]
    assert placed[placed.shape[0] // 2, placed.shape[1] // 2, 3] == 255
    assert placed[0, 0, 3] == 0


def test_paste_from_the_clipboard(qtbot, window):
    page = page_of(window)
    page.new_blank()
    character = page.character()
    click_state(qtbot, page, SMILE_STATE)
    image = QImage(40, 30, QImage.Format.Format_RGBA8888)
    image.fill(Qt.GlobalColor.blue)
    QApplication.clipboard().setImage(image)
    qtbot.mouseClick(page.paste_button, Qt.MouseButton.LeftButton)
    sample = character.samples[SMILE_STATE]
    centre = sample[sample.shape[0] // 2, sample.shape[1] // 2]
    assert tuple(centre) == (0, 0, 255, 255)


def test_place_image_keeps_aspect_and_offsets():
    red = np.zeros((10, 20, 3), np.uint8)
    red[..., 0] = 255
    placed = place_image(red, 40, 40, scale=1.0, offset=(0, 5))
    rows = np.nonzero(placed[:, 20, 3] >= 128)[0]
    assert rows.min() == 15 and rows.max() == 34         # 20 px high, centred, 5 px lower
    assert (placed[placed[..., 3] > 0][:, :3] == (255, 0, 0)).all()   # no dark fringe


def test_dragging_a_rectangle_is_one_command_and_undo_restores_the_samples(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    character = page.character()
    page.show_view(1)
    editor = page.rect_editor
    qtbot.waitUntil(lambda: editor.isVisible())
    old_rect = character.rects["CR8"]
    samples_before = {s: img.copy() for s, img in character.samples.items() if s[0] == "CR8"}
    corner = editor.rect_on_screen("CR8").bottomRight()
    drag(qtbot, editor, [corner, corner - QPointF(15, 12), corner - QPointF(30, 24)])
    new_rect = character.rects["CR8"]
    assert new_rect[:2] == old_rect[:2] and new_rect[2] < old_rect[2] and new_rect[3] < old_rect[3]
    assert all(img.shape[:2] == (new_rect[3], new_rect[2])
               for s, img in character.samples.items() if s[0] == "CR8")
    assert window.undo_stack.count() == 2
    window.undo_stack.undo()
    assert character.rects["CR8"] == old_rect and editor.rects()["CR8"] == old_rect
    for state, image in samples_before.items():
        np.testing.assert_array_equal(character.samples[state], image)


def test_populate_fills_the_grid(qtbot, window):
    page = page_of(window)
    window.answers.names = ["me"]
    qtbot.mouseClick(page.populate_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page._populate_worker is None, timeout=15000)
    assert page.library.names() == ["me"] and page.character_name == "me"
    filled, total = page.grid.fill_count("CR5")
    assert filled >= 4 and filled == page.character().fill_count("CR5")[0]   # the smile levels
    window.undo_stack.undo()
    assert page.library.names() == [] and page.needs() == "no character yet"


def test_populate_over_a_painted_character_asks_first_and_is_one_undo_step(qtbot, window):
    page = page_of(window)
    window.answers.names = ["pip", "pip", "pip"]
    page.new_blank()                                   # the artist's painted pip
    painted = page.library.get("pip")
    steps = window.undo_stack.count()
    window.answers.confirmations = [False]
    qtbot.mouseClick(page.populate_button, Qt.MouseButton.LeftButton)   # asked, said no
    assert window.answers.asked and "Replace the character “pip”" in window.answers.asked[0]
    assert page._populate_worker is None and window.undo_stack.count() == steps
    assert page.library.get("pip") is painted
    window.answers.confirmations = [True]
    qtbot.mouseClick(page.populate_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page._populate_worker is None, timeout=15000)
    assert window.undo_stack.count() == steps + 1
    assert page.library.get("pip") is not painted and page.library.names() == ["pip"]
    window.undo_stack.undo()
    assert page.library.get("pip") is painted


def test_characters_are_saved_with_the_project(qtbot, window):
    page = page_of(window)
    project = window.project
    window.answers.names = ["anna", "anna 2", "bob"]
    page.new_blank()
    qtbot.mouseClick(page.duplicate_button, Qt.MouseButton.LeftButton)
    assert page.library.names() == ["anna", "anna 2"]
    assert window.save()
    assert project.characters() == ["anna", "anna 2"]
    assert not page.library.unsaved()
    qtbot.mouseClick(page.rename_button, Qt.MouseButton.LeftButton)      # anna 2 -> bob
    assert page.library.names() == ["anna", "bob"] and window.is_dirty()
    assert window.save()
    assert project.characters() == ["anna", "bob"]
    reopened = Character.load(project.path / "characters" / "bob")
    assert reopened.name == "bob"
    # undo back past the save: dirty again; library names follow
    window.undo_stack.undo()
    assert page.library.names() == ["anna", "anna 2"] and window.is_dirty()
    assert library_for(project) == page.library


def test_a_taken_or_bad_name_is_refused_before_anything_changes(qtbot, window):
    page = page_of(window)
    window.answers.names = ["anna", "anna 2", "anna", "a/b"]
    page.new_blank()
    page.new_blank()
    steps = window.undo_stack.count()
    qtbot.mouseClick(page.rename_button, Qt.MouseButton.LeftButton)     # anna 2 -> anna
    qtbot.mouseClick(page.rename_button, Qt.MouseButton.LeftButton)     # anna 2 -> a/b
    assert window.undo_stack.count() == steps and page.library.names() == ["anna", "anna 2"]
    assert "already has a character 'anna'" in window.errors[0]
    assert "plain folder name" in window.errors[1]


def test_onion_skins_show_the_neutral_the_actor_frame_and_the_neighbour(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    click_state(qtbot, page, SMILE_STATE)
    canvas = page.canvas
    qtbot.waitUntil(lambda: "actor" in canvas.onion_names(), timeout=10000)   # from a worker
    assert {"neutral", "neighbour", "actor"} <= set(canvas.onion_names())
    page.onion_sliders["actor"].setValue(80)
    assert canvas.onion_opacity("actor") == pytest.approx(0.8)
    assert canvas.onion_opacity("neutral") == pytest.approx(page.onion_sliders["neutral"].value() / 100)
