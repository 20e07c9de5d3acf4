"""Character page, issue 13 item 7: the artist's canvas at the drawing's own resolution (New ▸
Blank asks for a size, CR rectangles mapped from the analysis frame), the canvas fitted to the
state's rectangle, the live composite you can drive (intensity scrub, pinned combinations),
Reset rectangles from the template, and a tooltip on every control."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (QAbstractButton, QAbstractSlider, QAbstractSpinBox, QComboBox,
                               QDialogButtonBox, QScrollBar, QTabBar)

from model.character import default_drawing_size, scaled_template_rects
from model.compositor import Compositor
from tests.test_page_character import (SMILE_STATE, choose, click_state, page_of,  # noqa: F401
                                       saved_project, stroke_across, window)
from widgets.canvas_size_dialog import CanvasSizeDialog

pytestmark = pytest.mark.gui
BROW_STATE = ("CR0", 0, 3)            # frontalis_left, level 3


def test_new_blank_asks_for_a_size_and_maps_the_crs_onto_it(qtbot, window):
    page = page_of(window)
    template = page.project.template
    page.new_blank()
    assert window.answers.size_defaults == [default_drawing_size(template)]
    w, h = default_drawing_size(template)
    assert h == 1024 and w == round(1024 * template.frame_size[0] / template.frame_size[1])
    character = page.character()
    assert character.size == (w, h)
    assert character.rects == scaled_template_rects(template, w, h)
    assert (character.neutral[:, :, 3] == 0).all()               # transparent surround
    # a chosen size, and a cancelled dialog that adds nothing
    window.answers.sizes = [(600, 900), None]
    window.answers.names = ["tall"]
    page.new_blank()
    assert page.character().size == (600, 900)
    assert page.character().rects == scaled_template_rects(template, 600, 900)
    names = page.library.names()
    page.new_blank()
    assert page.library.names() == names


def test_a_bad_size_is_one_clear_error_and_nothing_is_added(qtbot, window):
    page = page_of(window)
    window.answers.sizes = [(20, 9000)]
    page.new_blank()
    assert page.library.names() == []
    assert any("drawing size 20x9000" in e for e in window.errors)


def test_size_dialog_keeps_the_aspect_and_refuses_bad_sizes(qtbot):
    dialog = CanvasSizeDialog((1365, 1024), 4 / 3)
    qtbot.addWidget(dialog)
    ok = dialog.buttons.button(QDialogButtonBox.StandardButton.Ok)
    assert dialog.drawing_size() == (1365, 1024) and ok.isEnabled()
    dialog.height_spin.setValue(1500)
    assert dialog.drawing_size() == (2000, 1500) and not dialog.width_spin.isEnabled()
    dialog.height_spin.setValue(30)
    assert not ok.isEnabled() and "64" in dialog.problem.text()
    dialog.keep_aspect.setChecked(False)
    dialog.height_spin.setValue(800)
    dialog.width_spin.setValue(500)
    assert dialog.drawing_size() == (500, 800) and ok.isEnabled()


def test_the_canvas_fits_the_states_rectangle_at_the_drawings_resolution(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    character = page.character()
    assert character.size[1] >= 1024
    click_state(qtbot, page, SMILE_STATE)
    x, y, w, h = character.rects[SMILE_STATE[0]]
    assert page.canvas.layer_size() == (w, h) and w >= 150
    canvas = page.canvas
    shown = canvas.layer_to_widget(w, h) - canvas.layer_to_widget(0, 0)
    # fitted: the rectangle fills the canvas along one side, at a modest zoom
    assert max(shown.x() / canvas.width(), shown.y() / canvas.height()) > 0.75
    assert canvas.has_context()                          # the face around it, dimmed
    assert canvas.zoom() < 4
    canvas.set_zoom(canvas.zoom() * 3)
    qtbot.keyClick(page.grid.surface, Qt.Key.Key_F)               # F fits, wherever the focus
    assert abs(canvas.layer_to_widget(w, h).x() - canvas.layer_to_widget(0, 0).x()
               - shown.x()) < 1


def test_the_live_composite_scrubs_the_intensity_and_combines_pinned_states(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    character = page.character()
    panel = page.composite_panel
    reference = Compositor(character)

    def expect(**muscles):
        vector = np.zeros(16, np.float32)
        for m, v in muscles.items():
            vector[int(m[1:])] = v
        np.testing.assert_array_equal(page.preview.image(), reference.composite(vector))

    click_state(qtbot, page, SMILE_STATE)
    assert panel.intensity() == pytest.approx(0.38, abs=0.006)   # level 2's centre
    expect(m9=panel.intensity())
    first = page.preview.image().copy()
    panel.intensity_slider.setValue(95)                           # scrub to level 4
    expect(m9=0.95)
    assert not np.array_equal(page.preview.image(), first)
    assert "level 4" in panel.intensity_label.text()
    panel.intensity_slider.setValue(0)
    np.testing.assert_array_equal(page.preview.image(), character.neutral)

    panel.intensity_slider.setValue(90)
    qtbot.mouseClick(panel.pin_button, Qt.MouseButton.LeftButton)     # smile pinned at 0.9
    click_state(qtbot, page, BROW_STATE)                              # another CR
    expect(m9=0.9, m0=panel.intensity())
    assert "CR5 zygomatic_left 0.90" in panel.pins_label.text()
    qtbot.mouseClick(panel.pin_button, Qt.MouseButton.LeftButton)
    click_state(qtbot, page, ("CR8", 15, 4))
    expect(m9=0.9, m0=0.62, m15=panel.intensity())

    # painting the selected state shows in the composite at once
    page.canvas.set_colour((0, 200, 0))
    page.canvas.set_brush_size(30)
    stroke_across(qtbot, page)
    expect(m9=0.9, m0=0.62, m15=panel.intensity())
    qtbot.mouseClick(panel.clear_pins_button, Qt.MouseButton.LeftButton)
    expect(m15=panel.intensity())
    panel.zoom_box.setChecked(True)
    x, y, w, h = character.rects["CR8"]
    assert page.preview.image().shape[0] < character.size[1] / 2 and \
        page.preview.image().shape[1] >= w


def test_reset_rectangles_from_the_template_is_one_undo_step(qtbot, window):
    page = page_of(window)
    page.new_blank()
    character = page.character()
    wanted = dict(character.rects)
    page.show_view(1)
    x, y, w, h = character.rects["CR5"]
    character.set_rect("CR5", (x + 30, y + 20, w - 10, h))
    character.set_rect("CR0", (0, 0, 50, 50))
    steps = window.undo_stack.count()
    qtbot.mouseClick(page.reset_rects_button, Qt.MouseButton.LeftButton)
    assert character.rects == wanted and window.undo_stack.count() == steps + 1
    assert window.undo_stack.text(steps).startswith("Reset 2 CR rectangles")
    window.undo_stack.undo()
    assert character.rects["CR0"] == (0, 0, 50, 50)


def test_every_control_has_a_tooltip_and_the_paint_keys_are_named(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    controls = [w for kind in (QAbstractButton, QAbstractSlider, QAbstractSpinBox, QComboBox)
                for w in page.findChildren(kind)
                if not isinstance(w, QScrollBar) and not isinstance(w.parent(), QTabBar)]
    assert len(controls) > 25
    missing = [f"{type(w).__name__} {getattr(w, 'text', lambda: '')()!r}" for w in controls
               if not w.toolTip()]
    assert missing == []
    tabs = page.panel_tabs
    assert all(tabs.tabToolTip(i) for i in range(tabs.count()))
    tips = " ".join(w.toolTip() for w in controls)
    for key in ("key B", "key E", "key I", "[ smaller, ] larger", "key F", "Ctrl-click", "Esc"):
        assert key in tips
