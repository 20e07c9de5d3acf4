"""CoArt Studio engine: Qt-free (see docs/ARCHITECTURE.md)."""
import os

# FFmpeg (inside OpenCV) prints its own lines for unreadable media; the engine reports one clear
# error instead, so keep FFmpeg quiet unless the user asked for its log.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
