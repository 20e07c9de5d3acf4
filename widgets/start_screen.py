"""The start screen shown while no project is open: recent projects with a thumbnail of their
calibration video, New project, Open, Open the demo, and the two walkthroughs.

It only emits what the user chose; the window does it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import QSize, Qt, Signal
from PySide6.QtGui import QIcon, QImage, QPixmap
from PySide6.QtWidgets import (QGridLayout, QHBoxLayout, QLabel, QListWidget, QListWidgetItem,
                               QPushButton, QVBoxLayout, QWidget)

THUMBNAIL = QSize(160, 120)
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv")
WALKTHROUGHS = (("technician", "Walkthrough: from a fresh video to trained regions",
                 "The technician's day: capture, labels, regions, train"),
                ("artist", "Walkthrough: the puppet",
                 "The artist's day: a character from the actor's video, then perform"))


def first_video_frame(project_path: Path) -> np.ndarray | None:
    """The first frame (RGB) of the project's calibration video, or None."""
    import cv2
    media = Path(project_path) / "media"
    videos = sorted(p for p in media.glob("*") if p.suffix.lower() in VIDEO_SUFFIXES) \
        if media.is_dir() else []
    if not videos:
        return None
    capture = cv2.VideoCapture(str(videos[0]))
    try:
        ok, frame = capture.read()
    finally:
        capture.release()
    return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB) if ok else None


def thumbnail_icon(project_path: Path) -> QIcon:
    frame = first_video_frame(project_path)
    if frame is None:
        pixmap = QPixmap(THUMBNAIL)
        pixmap.fill(Qt.GlobalColor.darkGray)
        return QIcon(pixmap)
    frame = np.ascontiguousarray(frame)
    image = QImage(frame.data, frame.shape[1], frame.shape[0], frame.strides[0],
                   QImage.Format.Format_RGB888).copy()
    return QIcon(QPixmap.fromImage(image).scaled(THUMBNAIL, Qt.AspectRatioMode.KeepAspectRatio,
                                                 Qt.TransformationMode.SmoothTransformation))


class StartScreen(QWidget):
    new_requested = Signal()
    open_requested = Signal()
    demo_requested = Signal()
    recent_chosen = Signal(str)          # a project folder
    walkthrough_requested = Signal(str)  # "technician" or "artist"

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setObjectName("startScreen")
        title = QLabel("CoArt Studio")
        title.setObjectName("startTitle")
        subtitle = QLabel("An actor's face drives a flip-book character. Start a project from a "
                          "calibration video, open one, or try the demo.")
        subtitle.setWordWrap(True)

        self.new_button = self._button("New project…", "Ctrl+N",
                                       "Create a project from a calibration video",
                                       self.new_requested)
        self.open_button = self._button("Open project…", "Ctrl+O", "Open a .coart project folder",
                                        self.open_requested)
        self.demo_button = self._button("Open the demo", None,
                                        "The bundled demo: a trained actor and a cartoon character",
                                        self.demo_requested)
        buttons = QVBoxLayout()
        for button in (self.new_button, self.open_button, self.demo_button):
            buttons.addWidget(button)
        buttons.addSpacing(16)
        self.walkthrough_buttons: dict[str, QPushButton] = {}
        for key, text, tip in WALKTHROUGHS:
            button = QPushButton(text)
            button.setObjectName(f"walkthrough_{key}")
            button.setToolTip(tip + " (Help ▸ Walkthroughs, F1)")
            button.setFlat(True)
            button.clicked.connect(lambda _checked=False, k=key: self.walkthrough_requested.emit(k))
            self.walkthrough_buttons[key] = button
            buttons.addWidget(button)
        buttons.addStretch(1)

        self.recent_list = QListWidget()
        self.recent_list.setObjectName("recentProjects")
        self.recent_list.setIconSize(THUMBNAIL)
        self.recent_list.setToolTip("Click a recent project to open it")
        self.recent_list.itemClicked.connect(
            lambda item: self.recent_chosen.emit(item.data(Qt.ItemDataRole.UserRole)))
        self.no_recent = QLabel("No recent projects yet.")
        recent = QVBoxLayout()
        recent.addWidget(QLabel("Recent projects"))
        recent.addWidget(self.recent_list, 1)
        recent.addWidget(self.no_recent)

        columns = QHBoxLayout()
        columns.addLayout(buttons)
        columns.addSpacing(24)
        columns.addLayout(recent, 1)
        layout = QGridLayout(self)
        layout.setContentsMargins(48, 36, 48, 36)
        layout.addWidget(title, 0, 0)
        layout.addWidget(subtitle, 1, 0)
        layout.addLayout(columns, 2, 0)
        layout.setRowStretch(2, 1)

    def _button(self, text: str, shortcut: str | None, tip: str, signal) -> QPushButton:
        button = QPushButton(text)
        button.setMinimumWidth(240)
        button.setToolTip(f"{tip} ({shortcut})" if shortcut else tip)
        button.clicked.connect(lambda _checked=False: signal.emit())
        return button

    def set_recent(self, paths: list[str]) -> None:
        """List the recent projects that still exist, newest first, with thumbnails."""
        self.recent_list.clear()
        for path in paths:
            folder = Path(path)
            if not folder.is_dir():
                continue
            item = QListWidgetItem(thumbnail_icon(folder), f"{folder.stem}\n{folder.parent}")
            item.setData(Qt.ItemDataRole.UserRole, str(folder))
            item.setToolTip(str(folder))
            self.recent_list.addItem(item)
        self.no_recent.setVisible(self.recent_list.count() == 0)
