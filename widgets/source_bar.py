"""SourceBar: what the Capture page looks at — the project's session video, another video, a
folder of numbered frames or a camera — and the name of the source shown.

Emits ``project_video_requested()``, ``path_chosen(path)`` (a video file or an image folder,
asked for with a file dialog) and ``camera_requested(index)``; ``set_source_text`` names what
is shown.
"""
from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QFileDialog, QHBoxLayout, QLabel, QPushButton, QSizePolicy, QSpinBox, QWidget

VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"

TOOLTIPS = {
    "project_video_button": "Show the project's calibration video",
    "open_video_button": "Look at another video file (the project's video is unchanged)",
    "open_folder_button": "Look at a folder of numbered frames",
    "camera_index": "Which camera to open (0 is the first; ↑/↓ with the box focused)",
    "camera_button": "Show a live camera (to record a guided session)",
}


class SourceBar(QWidget):
    project_video_requested = Signal()
    path_chosen = Signal(str)
    camera_requested = Signal(int)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.project_video_button = QPushButton("Session video")
        self.project_video_button.clicked.connect(self.project_video_requested)
        self.open_video_button = QPushButton("Open video…")
        self.open_video_button.clicked.connect(self.ask_video)
        self.open_folder_button = QPushButton("Open folder…")
        self.open_folder_button.clicked.connect(self.ask_folder)
        self.camera_index = QSpinBox()
        self.camera_index.setRange(0, 9)
        self.camera_index.setPrefix("camera ")
        self.camera_button = QPushButton("Open camera")
        self.camera_button.clicked.connect(
            lambda: self.camera_requested.emit(self.camera_index.value()))
        self.source_label = QLabel("no source")
        self.source_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        row = QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        for w in (self.project_video_button, self.open_video_button, self.open_folder_button,
                  self.camera_index, self.camera_button):
            row.addWidget(w)
        row.addWidget(self.source_label, 1)
        for name, tip in TOOLTIPS.items():
            getattr(self, name).setToolTip(tip)

    def set_source_text(self, text: str) -> None:
        self.source_label.setText(text)
        self.source_label.setToolTip(text)

    def ask_video(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open video", "", VIDEO_FILTER)
        if path:
            self.path_chosen.emit(path)

    def ask_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Open image folder")
        if folder:
            self.path_chosen.emit(folder)
