"""The questions the Perform page asks (a seam: tests substitute answers)."""
from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import QDialog, QFileDialog, QMessageBox, QWidget

from app.pages.perform_takes import EXPORT_SUFFIX
from model.take_export import ExportOptions

VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"


class PerformDialogs:
    """The questions the page asks (tests substitute answers)."""

    def open_video(self, parent: QWidget) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(parent, "Performance video", "", VIDEO_FILTER)
        return Path(path) if path else None

    def export_path(self, parent: QWidget, kind: str, suggested: str) -> Path | None:
        if kind == "png":
            folder = QFileDialog.getExistingDirectory(parent, "Folder for the PNG sequence")
            return Path(folder) / suggested if folder else None
        suffix = EXPORT_SUFFIX.get(kind, kind)
        path, _ = QFileDialog.getSaveFileName(parent, f"Export take as {kind}",
                                              f"{suggested}.{suffix}", f"{kind} (*.{suffix})")
        return Path(path) if path else None

    def export_options(self, parent: QWidget, kind: str, options: ExportOptions,
                       character_size: tuple[int, int]) -> ExportOptions | None:
        """Size, frame rate and background of a rendered export (None: cancelled)."""
        from app.pages.perform_export import ExportOptionsDialog
        dialog = ExportOptionsDialog(parent, kind, options, character_size)
        return dialog.options() if dialog.exec() == QDialog.DialogCode.Accepted else None

    def confirm_stale(self, parent: QWidget, stale: dict[str, str]) -> bool:
        """Play although some CRs' models are out of date?"""
        lines = "\n".join(f"• {name}: {why}" for name, why in stale.items())
        answer = QMessageBox.question(
            parent, "Models out of date",
            f"These CRs were trained on something that has changed since:\n{lines}\n\n"
            "They may show the wrong states. Retrain them on Train, or play anyway?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.No)
        return answer == QMessageBox.StandardButton.Yes
