"""`coart` — the headless command line (DESIGN §5) and the GUI launcher.

Qt-free: the GUI is imported lazily, only when no subcommand is given. Every bad input is one
line on stderr and a non-zero exit; tracebacks are for bugs.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

from model.errors import CoartError

EXIT_BAD_INPUT = 2
# OpenCV's own warnings (e.g. "Failed to write frame" on a full disk) would add lines to the
# one-line errors; our checks report those failures themselves.
os.environ.setdefault("OPENCV_LOG_LEVEL", "OFF")
SUBCOMMANDS = ("new", "train", "analyze", "populate", "render", "track", "propose", "bench")


def has_display() -> bool:
    if os.environ.get("QT_QPA_PLATFORM", "").startswith(("offscreen", "minimal", "vnc")):
        return True
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


NO_DISPLAY_MESSAGE = (
    "coart: no display found (DISPLAY/WAYLAND_DISPLAY unset), so the studio window cannot open.\n"
    "  Headless, try:  coart bench            (timings on the demo session)\n"
    "                  coart new P.coart --video V.mp4 --labels labels.json; coart train P.coart;\n"
    "                  coart analyze P.coart V.mp4 --out states.csv; coart render ...\n"
    "                  make test             (the whole suite, offscreen)\n"
    "  Or run it under a virtual screen: xvfb-run make demo")


def missing_display_libraries() -> list[str]:
    """System libraries Qt's X11 plugin needs but cannot find (Qt would abort with a less direct
    message); empty where another platform plugin is chosen or everything is there."""
    if not sys.platform.startswith("linux") or not os.environ.get("DISPLAY"):
        return []
    if os.environ.get("QT_QPA_PLATFORM", "xcb") != "xcb":
        return []
    import ctypes.util
    return [lib for lib in ("xcb-cursor", "xkbcommon-x11") if ctypes.util.find_library(lib) is None]


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit status 2 (not the usage
    block), like every other bad input."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"coart: error: {self.prog}: {one_line(message)} "
                                  f"(see {self.prog} -h)\n")


def fps_argument(text: str) -> float:
    from model.frames import MAX_FPS
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of frames per second") from None
    if not (math.isfinite(value) and 0 < value <= MAX_FPS):
        raise argparse.ArgumentTypeError(f"{text!r}: the frame rate must be above 0 and at most {MAX_FPS:g}")
    return value


MAX_BENCH_FRAMES = 100_000
MIN_WINDOW, MAX_WINDOW = 320, 8192


def window_size_argument(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a size like 1280x800") from None
    if not (MIN_WINDOW <= width <= MAX_WINDOW and MIN_WINDOW <= height <= MAX_WINDOW):
        raise argparse.ArgumentTypeError(
            f"{text!r}: width and height must be {MIN_WINDOW} to {MAX_WINDOW} pixels")
    return width, height


def frame_count_argument(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of frames") from None
    if not 1 <= value <= MAX_BENCH_FRAMES:
        raise argparse.ArgumentTypeError(f"{text!r}: give 1 to {MAX_BENCH_FRAMES} frames")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="coart", description="CoArt Studio")
    sub = p.add_subparsers(dest="command")

    s = sub.add_parser("new", help="create a project from a calibration video")
    s.add_argument("project")
    s.add_argument("--video", required=True)
    s.add_argument("--labels")
    s.add_argument("--regions")
    s.add_argument("--link-video", action="store_true", help="reference the video instead of copying it")
    s.add_argument("--force", action="store_true", help="replace an existing project folder")
    s.add_argument("--seed-leds", metavar='"x,y x,y x,y x,y"',
                   help="the four LEDs clicked on the neutral frame (TL TR BL BR, video pixels), "
                        "when they are not found there (e.g. one is hidden)")
    s.add_argument("--registration", choices=("leds", "markerless"), default="leds",
                   help="how frames are registered: the glasses' four LEDs, or the face alone")

    s = sub.add_parser("train", help="train every CR of a project")
    s.add_argument("project")
    s.add_argument("--method", choices=("ica", "pca", "pixels"), default="ica")
    s.add_argument("--region", action="append", help="train only this CR (repeatable)")
    s.add_argument("--validate", action="store_true",
                   help="also cross-validate each CR (leave one take out) and print its accuracy")
    s.add_argument("--retrain-damaged", action="store_true",
                   help="open a project with damaged model files anyway and retrain those CRs")

    s = sub.add_parser("analyze", help="analyse a video into a states CSV")
    s.add_argument("project")
    s.add_argument("video")
    s.add_argument("--out", required=True)
    s.add_argument("--format", choices=("csv", "openface", "json"), default="csv",
                   help="states CSV (default), OpenFace 2 action-unit CSV, or JSON lines")
    s.add_argument("--osc", metavar="HOST:PORT",
                   help="also send each frame as VMC blendshapes (OSC over UDP)")
    s.add_argument("--realtime", action="store_true", help="with --osc: pace at the video's frame rate")
    s.add_argument("--osc-map", metavar="MAP.json", help="with --osc: muscle -> blendshape mapping override")
    s.add_argument("--smooth", action="store_true",
                   help="apply the project's puppet settings (smoothing, response curves, behaviours)")

    s = sub.add_parser("populate", help="build a character from the actor's calibration video")
    s.add_argument("project")
    s.add_argument("--character", required=True)
    s.add_argument("--force", action="store_true",
                   help="replace the project's character of that name (else refused)")

    s = sub.add_parser("render", help="render a performance with a character")
    s.add_argument("project")
    s.add_argument("video", nargs="?")
    s.add_argument("--character", required=True)
    s.add_argument("--out", required=True)
    s.add_argument("--states", help="render this states CSV instead of analysing a video")
    s.add_argument("--take", metavar="NAME_OR_ID",
                   help="render this recorded take of the project (its states, and the swap "
                        "sets its trigger keys showed)")
    s.add_argument("--side-by-side", action="store_true")
    s.add_argument("--fps", type=fps_argument)
    s.add_argument("--force", action="store_true",
                   help="replace an earlier PNG sequence in the --out folder (only our frames)")
    s.add_argument("--size", metavar="WxH", help="output frame size (aspect kept, margin = background)")
    s.add_argument("--background", metavar="'#RRGGBB'|transparent",
                   help="fill of the character's transparent surround (transparent: .mov/.webm/PNG)")
    s.add_argument("--smooth", action="store_true",
                   help="apply the project's puppet settings (smoothing, response curves, behaviours)")

    s = sub.add_parser("track", help="registration status of every frame of a video")
    s.add_argument("project")
    s.add_argument("video")
    s.add_argument("--out", required=True, help="CSV: frame,status,confidence,x0,y0,...,x3,y3")

    s = sub.add_parser("propose", help="propose P/A/N segments from the calibration video's "
                                       "motion energy")
    s.add_argument("project")
    s.add_argument("--out", help="write the proposal to this labels.json instead of the project")
    s.add_argument("--replace", action="store_true",
                   help="replace the project's existing labels with the proposal")

    s = sub.add_parser("bench", help="per-stage timings on the demo session")
    s.add_argument("--json", action="store_true")
    s.add_argument("--frames", type=frame_count_argument, default=400)

    p.add_argument("--demo", action="store_true", help="open the GUI on the bundled demo")
    p.add_argument("--page", help="open on this page (capture, regions, labels, train, "
                   "character, perform; start: the start screen)")
    p.add_argument("--screenshot", help="render the window offscreen to this PNG and exit")
    p.add_argument("--size", dest="window_size", type=window_size_argument, metavar="WxH",
                   help="the window's size, e.g. 1280x800 (with --screenshot: the picture's)")
    p.add_argument("--version", action="store_true", help="print the versions and exit")
    return p


def _progress_printer(label: str):
    last = [-1]
    if not sys.stderr.isatty():       # a log or a pipe gets only the result line (or the error)
        return lambda frac, text="": None

    def progress(frac: float, text: str = "") -> None:
        pct = int(frac * 100)
        if pct != last[0] and (pct % 5 == 0 or pct == 100):
            last[0] = pct
            print(f"\r{label}: {pct:3d}% {text[:50]:<50}", end="", file=sys.stderr, flush=True)
            if pct >= 100:
                print(file=sys.stderr)
    return progress


def one_line(err: BaseException) -> str:
    """The error's message on one line: line breaks inside it (a quoted name or path holding
    one) are shown as \\n."""
    return str(err).replace("\r", "\\r").replace("\n", "\\n")


def run_command(args) -> int:
    from app import cli_commands
    handler = getattr(cli_commands, f"cmd_{args.command}")
    return handler(args, _progress_printer) or 0


def run_gui(args) -> int:
    if not has_display() and not args.screenshot:
        print(NO_DISPLAY_MESSAGE, file=sys.stderr)
        return 1
    if args.screenshot and not has_display():
        os.environ["QT_QPA_PLATFORM"] = "offscreen"  # a picture needs no screen
    missing = [] if args.screenshot else missing_display_libraries()
    if missing:
        packages = " ".join(f"lib{lib}0" for lib in missing)
        print(f"coart: the display needs system libraries that are missing: "
              f"{', '.join('lib' + m for m in missing)}\n  Debian/Ubuntu: sudo apt install {packages}"
              f"\n  (the headless commands work without them: coart bench, coart analyze, make test)",
              file=sys.stderr)
        return 1
    from app.main import run_gui as _run_gui  # Qt only from here on
    return _run_gui(project=getattr(args, "gui_project", None), demo=args.demo, page=args.page,
                    screenshot=args.screenshot, size=args.window_size)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # `coart [PROJECT]` opens the GUI: a first positional that is not a subcommand is a project.
    gui_project = None
    if argv and not argv[0].startswith("-") and argv[0] not in SUBCOMMANDS:
        gui_project = argv.pop(0)
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:    # -h, or a usage error already printed on one line
        return done.code if isinstance(done.code, int) else EXIT_BAD_INPUT
    args.gui_project = gui_project
    if args.version:
        from app.version import version_text
        print(version_text())
        return 0
    try:
        if args.command:
            return run_command(args)
        return run_gui(args)
    except CoartError as err:
        print(f"coart: error: {one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:   # the environment (permissions, a full disk) rather than a bug
        where = f"{err.filename}: " if getattr(err, "filename", None) else ""
        print(f"coart: error: {one_line(where + str(err.strerror or err))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("coart: error: out of memory (the input is too large for this machine)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("coart: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
