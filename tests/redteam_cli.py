"""Red-team sweep of the documented CLI (DESIGN §5) with hostile inputs, as an outside benchmark
runs it: `python -m tests.redteam_cli [--keep] [--only SUBSTRING]`. Not part of `make test`.

Builds one small real project (synthetic calibration session, trained, with a populated
character), then runs every case in a fresh interpreter and checks the contract: bad input is
exit status 2 with exactly one stderr line and no traceback, the project folder is unchanged
(content hash before/after) and no partial output is left in the output folder; good input is
exit 0. Prints one row per case and a summary; exit status 1 when any case breaks the contract.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IGNORED = {".coart-lock"}   # the lock file is left in place by design (model/lock.py)


def coart(*args, timeout=120) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), QT_QPA_PLATFORM="offscreen")
    return subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def tree_hash(folder: Path) -> str:
    digest = hashlib.sha256()
    if not folder.exists():
        return "absent"
    for path in sorted(folder.rglob("*")):
        if path.name in IGNORED:
            continue
        digest.update(str(path.relative_to(folder)).encode())
        if path.is_file() and not path.is_symlink():
            digest.update(path.read_bytes())
    return digest.hexdigest()


def listing(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} if folder.is_dir() else set()


@dataclass
class Case:
    name: str
    args: list
    expect: int = 2
    watch: list = field(default_factory=list)   # project folders that must not change
    out_dir: Path | None = None                 # folder that must gain no file on failure
    setup: object = None                        # callable run before the case
    teardown: object = None


# (command, damage) pairs where the command does not read the damaged file: analysing, tracking
# or rendering another video needs the trained models, not the session video; tracking and
# proposing into a file need the session video, not the models.
NOT_NEEDED = {(c, "missing video asset") for c in ("analyze", "track", "render")} | {
    (c, d) for c in ("track", "propose") for d in ("missing model file", "corrupt model file")}


def build(work: Path) -> dict:
    from model.frames import write_video
    from model.synth import make_calibration_session, make_performance

    s = make_calibration_session(seed=0, reps=2)
    write_video(work / "calib.mp4", s.frames, 30.0)
    (work / "labels.json").write_text(json.dumps(s.labels))
    (work / "regions.json").write_text(json.dumps(s.regions))
    write_video(work / "perf.mp4", make_performance(seed=5, n_frames=40).frames, 30.0)
    p = work / "actor.coart"
    for step in (["new", p, "--video", work / "calib.mp4", "--labels", work / "labels.json",
                  "--regions", work / "regions.json"], ["train", p],
                 ["populate", p, "--character", "face"],
                 ["new", work / "untrained.coart", "--video", work / "calib.mp4",
                  "--labels", work / "labels.json", "--regions", work / "regions.json"]):
        out = coart(*step)
        if out.returncode != 0:
            raise SystemExit(f"building the project failed: {step}: {out.stderr}")
    return {"labels": s.labels, "regions": s.regions, "n_frames": len(s.frames)}


def write(path: Path, content) -> Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def cases(work: Path, info: dict) -> list[Case]:
    P, U, calib, perf = work / "actor.coart", work / "untrained.coart", work / "calib.mp4", work / "perf.mp4"
    outs = work / "outs"
    outs.mkdir(exist_ok=True)
    bad = work / "bad"
    bad.mkdir(exist_ok=True)
    states = outs / "good_states.csv"
    n = info["n_frames"]
    labels, regions = info["labels"], info["regions"]

    # hostile videos
    videos = {
        "missing": bad / "nope.mp4",
        "zero-byte": write(bad / "empty.mp4", b""),
        "truncated": write(bad / "trunc.mp4", calib.read_bytes()[:2000]),
        "non-video": write(bad / "text.mp4", "hello, I am not a video\n"),
        "png-as-video": write(bad / "noise.mp4", b"\x89PNG\r\n\x1a\n" + os.urandom(500)),
        "directory": bad,
        "project": P,
    }
    unreadable = write(bad / "unreadable.mp4", calib.read_bytes())
    os.chmod(unreadable, 0)
    if os.access(unreadable, os.R_OK):   # root reads everything: skip the case
        unreadable = None
    else:
        videos["unreadable"] = unreadable

    def lab(name, content):
        return write(bad / f"labels_{name}.json", content)

    def seg(**change):
        d = json.loads(json.dumps(labels))
        d["segments"][0].update(change)
        return d

    first = labels["segments"][0]
    overlap = json.loads(json.dumps(labels))
    overlap["segments"].append(dict(first, start=first["start"] + 1, end=first["end"] + 1))
    bad_labels = {
        "malformed": "{not json",
        "truncated": json.dumps(labels)[:40],
        "not-object": "[1, 2, 3]",
        "past-end": seg(end=n + 50),
        "start-past-end": seg(start=n + 10, end=n + 20),
        "unknown-gesture": seg(gesture="moonwalk"),
        "unknown-phase": seg(phase="sideways"),
        "overlap": overlap,
        "start-as-string": seg(start="10"),
        "start-float": seg(start=10.5),
        "start-bool": seg(start=True),
        "huge": seg(end=10 ** 30),
        "huge-float": seg(end=1e308),
        "negative": seg(start=-5),
        "end-before-start": seg(start=first["end"], end=first["start"]),
        "neutral-past-end": dict(labels, neutral_frame=n + 100),
        "neutral-string": dict(labels, neutral_frame="zero"),
        "segments-null": dict(labels, segments=None),
        "segment-not-object": dict(labels, segments=[1]),
        "regions-unknown": seg(regions=["CR99"]),
        "regions-string": seg(regions="CR5"),
        "nan": json.dumps(seg()).replace('"start": %d' % first["start"], '"start": NaN'),
        "zero-byte": "",
        "binary": b"\xff\xfe\x00\x01garbage",
    }

    def reg(name, content):
        return write(bad / f"regions_{name}.json", content)

    def region0(**change):
        d = json.loads(json.dumps(regions))
        d["regions"][0].update(change)
        return d

    w, h = regions["frame_size"]
    dup = json.loads(json.dumps(regions))
    dup["regions"].append(dict(dup["regions"][0]))
    bad_regions = {
        "malformed": "{\"frame_size\": [",
        "combination-across-cr": region0(combinations=["zygomatic_left+frontalis_left"]),
        "combination-unknown": region0(combinations=["zygomatic_left+moon"]),
        "combination-not-list": region0(combinations="zygomatic_left+risorius_left"),
        "combination-number": region0(combinations=[7]),
        "polygon-out-of-frame": region0(polygon=[[w + 10, h + 10], [w + 50, h + 10], [w + 50, h + 50]]),
        "polygon-negative": region0(polygon=[[-100, -100], [-50, -100], [-50, -50]]),
        "polygon-two-points": region0(polygon=[[1, 1], [5, 5]]),
        "polygon-strings": region0(polygon=[["a", "b"], [1, 2], [3, 4]]),
        "polygon-nan": json.dumps(region0(polygon=[[1, 1], [5, 5], [9, 1]])).replace("[9, 1]", "[NaN, 1]"),
        "polygon-huge": region0(polygon=[[1, 1], [10 ** 30, 5], [9, 1]]),
        "duplicate-names": dup,
        "bad-name": region0(name="../evil"),
        "unknown-muscle": region0(muscles=[99]),
        "muscles-string": region0(muscles="9"),
        "frame-size-zero": dict(regions, frame_size=[0, 0]),
        # not an error: the template's frame size is the working size the video is scaled to
        "frame-size-wrong": dict(regions, frame_size=[w * 2, h * 2]),
        "frame-size-strings": dict(regions, frame_size=["a", "b"]),
        "no-regions": dict(regions, regions=[]),
        "zero-byte": "",
    }

    out_cases: list[Case] = []
    add = out_cases.append
    add(Case("new: good project (reference)", ["new", work / "ok_new.coart", "--video", calib,
             "--labels", work / "labels.json", "--regions", work / "regions.json"], expect=0))
    for key, video in videos.items():
        add(Case(f"new: VIDEO {key}", ["new", work / f"n_{key}.coart", "--video", video],
                 out_dir=work))
        add(Case(f"analyze: VIDEO {key}", ["analyze", P, video, "--out", outs / "a.csv"],
                 watch=[P], out_dir=outs))
        add(Case(f"track: VIDEO {key}", ["track", P, video, "--out", outs / "t.csv"],
                 watch=[P], out_dir=outs))
        add(Case(f"render: VIDEO {key}", ["render", P, video, "--character", "face",
                                          "--out", outs / "r.mp4"], watch=[P], out_dir=outs))
    for key, content in bad_labels.items():
        add(Case(f"new: labels {key}", ["new", work / f"l_{key}.coart", "--video", calib,
                                        "--labels", lab(key, content)], out_dir=work))
    for key, content in bad_regions.items():
        add(Case(f"new: regions {key}", ["new", work / f"r_{key}.coart", "--video", calib,
                                         "--regions", reg(key, content)], out_dir=work,
                 expect=0 if key == "frame-size-wrong" else 2))

    # project damage: each on its own copy
    def damaged(name, damage):
        copy = work / f"dmg_{name}.coart"

        def setup():
            shutil.rmtree(copy, ignore_errors=True)
            shutil.copytree(P, copy, symlinks=True)
            damage(copy)
        return copy, setup

    def corrupt_manifest(c):
        write(c / "project.json", "{corrupt")

    def truncate_manifest(c):
        data = (c / "project.json").read_bytes()
        write(c / "project.json", data[: len(data) // 2])

    def zero_manifest(c):
        write(c / "project.json", b"")

    def missing_video(c):
        for v in c.rglob("*.mp4"):
            v.unlink()

    def missing_model(c):
        models = [f for f in c.rglob("*.npz")]
        if models:
            models[0].unlink()

    def corrupt_model(c):
        models = [f for f in c.rglob("*.npz")]
        if models:
            write(models[0], b"PK\x03\x04garbage")

    def manifest_wrong_types(c):
        d = json.loads((c / "project.json").read_text())
        for k in list(d):
            if isinstance(d[k], dict):
                d[k] = [1, 2]
        write(c / "project.json", d)

    for name, damage in (("corrupt project.json", corrupt_manifest),
                         ("truncated project.json", truncate_manifest),
                         ("zero-byte project.json", zero_manifest),
                         ("project.json wrong types", manifest_wrong_types),
                         ("missing video asset", missing_video),
                         ("missing model file", missing_model),
                         ("corrupt model file", corrupt_model)):
        copy, setup = damaged(name.replace(" ", "_").replace(".", ""), damage)
        for cmd in (["train", copy], ["analyze", copy, perf, "--out", outs / "d.csv"],
                    ["track", copy, perf, "--out", outs / "d.csv"], ["propose", copy, "--out", outs / "d.json"],
                    ["populate", copy, "--character", "other"],
                    ["render", copy, perf, "--character", "face", "--out", outs / "d.mp4"]):
            # A read-only command that does not need the damaged file still works (and changes
            # nothing); every command that needs it, or saves into the project, refuses.
            works = (cmd[0], name) in NOT_NEEDED
            add(Case(f"{cmd[0]}: {name}" + (" (not needed)" if works else ""), cmd, watch=[copy],
                     out_dir=outs, setup=setup, expect=0 if works else 2))
    add(Case("analyze: PROJECT missing", ["analyze", work / "nope.coart", perf, "--out", outs / "a.csv"],
             out_dir=outs))
    add(Case("analyze: PROJECT is a file", ["analyze", calib, perf, "--out", outs / "a.csv"], out_dir=outs))
    add(Case("train: PROJECT is a plain folder", ["train", bad], watch=[bad]))

    # locked by another writer
    holder: list = []

    def lock_setup():
        code = ("import sys, time; from model import lock; lock.acquire(sys.argv[1], 'a test'); "
                "print('held', flush=True); time.sleep(120)")
        proc = subprocess.Popen([sys.executable, "-c", code, str(P)], cwd=ROOT, stdout=subprocess.PIPE,
                                env=dict(os.environ, PYTHONPATH=str(ROOT)), text=True)
        proc.stdout.readline()
        holder.append(proc)

    def lock_teardown():
        for proc in holder:
            proc.kill()
            proc.wait()
        holder.clear()

    for cmd in (["train", P], ["populate", P, "--character", "other"], ["propose", P, "--replace"]):
        add(Case(f"{cmd[0]}: project locked by another writer", cmd, watch=[P],
                 setup=lock_setup, teardown=lock_teardown))

    # untrained
    add(Case("analyze: untrained project", ["analyze", U, perf, "--out", outs / "u.csv"], watch=[U], out_dir=outs))
    add(Case("render: untrained project", ["render", U, perf, "--character", "face", "--out", outs / "u.mp4"],
             watch=[U], out_dir=outs))
    add(Case("train: unknown --region", ["train", P, "--region", "CR99"], watch=[P]))
    add(Case("train: --region bad name", ["train", P, "--region", "../x"], watch=[P]))

    # option values
    R = ["render", P, perf, "--character", "face", "--out", outs / "o.mp4"]
    for opt in (["--size", "0x0"], ["--size", "abc"], ["--size", "-5x10"], ["--size", "99999999x2"],
                ["--fps", "-1"], ["--fps", "nan"], ["--fps", "inf"], ["--fps", "0"], ["--fps", "1e9"],
                ["--background", "#zzz"], ["--background", ""], ["--take", "nope"],
                ["--states", bad / "nope.csv"], ["--states", write(bad / "bad_states.csv", "frame,m0\nx,y\n")],
                ["--states", write(bad / "empty_states.csv", "")],
                ["--states", write(bad / "nan_states.csv", "frame," + ",".join(f"m{i}" for i in range(16))
                                   + "\n0," + ",".join(["nan"] * 16) + "\n")]):
        add(Case(f"render: {' '.join(map(str, opt))}", R + opt, watch=[P], out_dir=outs))
    add(Case("render: --character missing", ["render", P, perf, "--character", "nobody",
                                              "--out", outs / "o.mp4"], watch=[P], out_dir=outs))
    add(Case("render: --character bad name", ["render", P, perf, "--character", "../../x",
                                               "--out", outs / "o.mp4"], watch=[P], out_dir=outs))
    add(Case("render: --character a non-character folder", ["render", P, perf, "--character", bad,
                                                             "--out", outs / "o.mp4"], watch=[P], out_dir=outs))
    add(Case("render: --out .xyz", ["render", P, perf, "--character", "face", "--out", outs / "o.xyz"],
             watch=[P], out_dir=outs))
    A = ["analyze", P, perf, "--out", outs / "o.csv"]
    for opt in (["--osc", "host:notaport"], ["--osc", "nohostport"], ["--osc", "127.0.0.1:99999"],
                ["--osc", ":9000"], ["--format", "xyz"], ["--realtime"],
                ["--osc", "127.0.0.1:39539", "--osc-map", bad / "nope.json"],
                ["--osc", "127.0.0.1:39539", "--osc-map", write(bad / "bad_map.json", "{bad")],
                ["--osc", "127.0.0.1:39539", "--osc-map", write(bad / "wrong_map.json", "[1,2]")]):
        add(Case(f"analyze: {' '.join(map(str, opt))}", A + opt, watch=[P], out_dir=outs))
    for k, opt in enumerate( (["--registration", "foo"], ["--seed-leds", "1,2 3,4"], ["--seed-leds", "a,b c,d e,f g,h"],
                ["--seed-leds", "1,2 3,4 5,6 7,8 9,10"], ["--seed-leds", "-1,-1 -1,-1 -1,-1 -1,-1"],
                ["--seed-leds", "nan,1 1,1 1,1 1,1"], ["--seed-leds", "99999,1 1,1 1,1 1,1"],
                ["--seed-leds", ""], ["--seed-leds", "1,1 1,1 1,1 1,1"])):
        add(Case(f"new: {' '.join(opt)!r}", ["new", work / f"opt{k}.coart", "--video", calib] + opt,
                 out_dir=work))
    add(Case("train: --method foo", ["train", P, "--method", "foo"], watch=[P]))
    add(Case("bench: --frames 0", ["bench", "--frames", "0"]))
    add(Case("bench: --frames abc", ["bench", "--frames", "abc"]))
    add(Case("new: PROJECT exists", ["new", P, "--video", calib], watch=[P]))
    add(Case("new: PROJECT is a file", ["new", calib, "--video", calib]))
    add(Case("new: PROJECT parent missing", ["new", work / "no" / "such" / "p.coart", "--video", calib]))
    add(Case("new: --force over a non-project folder", ["new", bad, "--video", calib, "--force"], watch=[bad]))

    # output targets
    targets = {"the input video": perf, "inside the project": P / "x.csv", "the project": P,
               "an existing directory": outs, "parent missing": work / "none" / "x.csv",
               "/dev/null": Path("/dev/null"), "the session video": next(P.rglob("*.mp4"), P / "v.mp4"),
               "empty path": ""}
    for key, target in targets.items():
        add(Case(f"analyze: --out {key}", ["analyze", P, perf, "--out", target], watch=[P], out_dir=outs))
        add(Case(f"track: --out {key}", ["track", P, perf, "--out", target], watch=[P], out_dir=outs))
        add(Case(f"render: --out {key}", ["render", P, perf, "--character", "face", "--out", target],
                 watch=[P], out_dir=outs))
        if key != "the input video":   # propose reads no video but the project's own
            add(Case(f"propose: --out {key}", ["propose", P, "--out", target], watch=[P], out_dir=outs))
    deep = "[" * 100_000 + "]" * 100_000
    for key, flag in (("labels", "--labels"), ("regions", "--regions")):
        add(Case(f"new: {key} nested 100000 deep", ["new", work / f"deep_{key}.coart", "--video", calib,
                                                     flag, write(bad / f"deep_{key}.json", deep)], out_dir=work))
        add(Case(f"new: {key} is /dev/zero", ["new", work / f"zero_{key}.coart", "--video", calib,
                                              flag, "/dev/zero"], out_dir=work))
        add(Case(f"new: {key} is a folder", ["new", work / f"dir_{key}.coart", "--video", calib,
                                             flag, bad], out_dir=work))
    add(Case("new: VIDEO is /dev/zero", ["new", work / "zero_video.coart", "--video", "/dev/zero"], out_dir=work))
    add(Case("analyze: VIDEO is /dev/zero", ["analyze", P, "/dev/zero", "--out", outs / "z.csv"],
             watch=[P], out_dir=outs))
    add(Case("render: --states /dev/zero", ["render", P, "--states", "/dev/zero", "--character", "face",
                                            "--out", outs / "z.gif"], watch=[P], out_dir=outs))
    add(Case("analyze: --osc-map nested deep", A + ["--osc", "127.0.0.1:39539", "--osc-map",
                                                    write(bad / "deep_map.json", deep)], watch=[P], out_dir=outs))
    add(Case("analyze: --osc-map muscles not an object", A + ["--osc", "127.0.0.1:39539", "--osc-map",
             write(bad / "map_types.json", '{"muscles": 5}')], watch=[P], out_dir=outs))
    deep_copy, deep_setup = damaged("deep_manifest", lambda c: write(c / "project.json", deep))
    add(Case("analyze: project.json nested deep", ["analyze", deep_copy, perf, "--out", outs / "dd.csv"],
             watch=[deep_copy], out_dir=outs, setup=deep_setup))
    header = "frame," + ",".join(f"m{i}" for i in range(16))
    for key, row in (("negative intensity", "0," + ",".join(["-0.5"] * 16)),
                     ("intensity above 1", "0," + ",".join(["7"] * 16)),
                     ("huge frame number", "99999999999999999999," + ",".join(["0"] * 16)),
                     ("negative frame number", "-3," + ",".join(["0"] * 16)),
                     ("short row", "0,0.5")):
        add(Case(f"render: --states {key}", ["render", P, "--states",
                                             write(bad / f"states_{key.replace(' ', '_')}.csv", header + "\n" + row + "\n"),
                                             "--character", "face", "--out", outs / "s.gif"], watch=[P], out_dir=outs))
    link = outs / "link.csv"
    if not link.exists():
        link.symlink_to(outs / "target.csv")
    for cmd in (["analyze", P, perf, "--out", link], ["track", P, perf, "--out", link],
                ["render", P, perf, "--character", "face", "--out", outs / "link.mp4"]):
        add(Case(f"{cmd[0]}: --out a symlink", cmd, watch=[P], out_dir=outs))
    if not (outs / "link.mp4").exists():
        (outs / "link.mp4").symlink_to(outs / "target.mp4")
    for key, target in (("parent missing", work / "none" / "x.mp4"), ("inside the project", P / "x.mp4"),
                        ("a file as its parent", calib / "x.mp4")):
        add(Case(f"render: --out {key} (.mp4)", ["render", P, perf, "--character", "face", "--out", target],
                 watch=[P], out_dir=outs))
    def corrupt_character_png(c):
        pngs = sorted((c / "characters").rglob("*.png"))
        if pngs:
            write(pngs[0], b"\x89PNG\r\n\x1a\n broken")

    def corrupt_character_manifest(c):
        for f in (c / "characters").rglob("*.json"):
            write(f, "{broken")

    # characters/FOLDER/character.json is derived (the project manifest holds the character), so
    # breaking it is no damage: render works, populate --force rewrites it.
    for name, damage, expect in (("corrupt character image", corrupt_character_png, 2),
                                 ("corrupt derived character.json", corrupt_character_manifest, 0)):
        copy, setup = damaged(name.replace(" ", "_").replace(".", ""), damage)
        add(Case(f"render: {name}", ["render", copy, perf, "--character", "face", "--out", outs / "c.mp4"],
                 watch=[copy], out_dir=outs, setup=setup, expect=expect))
        add(Case(f"populate --force: {name}", ["populate", copy, "--character", "face", "--force"],
                 watch=[] if expect == 0 else [copy], setup=setup, expect=expect))
    from model.frames import write_video
    import numpy as np
    one = work / "one_frame.mp4"
    if not one.exists():
        write_video(one, np.zeros((1, 240, 320, 3), np.uint8), 30.0)
    tiny = work / "tiny.mp4"
    if not tiny.exists():
        write_video(tiny, np.full((10, 8, 8, 3), 128, np.uint8), 30.0)
    nolab = work / "nolabels.coart"
    add(Case("new: one-frame black video (no LEDs)", ["new", work / "one.coart", "--video", one], out_dir=work))
    add(Case("new: no labels (reference)", ["new", nolab, "--video", calib], expect=0))
    add(Case("train: project without labels", ["train", nolab], watch=[nolab]))
    add(Case("propose: project without labels (reference)", ["propose", nolab, "--out", outs / "nl.json"], expect=0))
    # scaled to the working width, an 8x8 video is 320x320: another aspect than the template's
    add(Case("analyze: an 8x8 video", ["analyze", P, tiny, "--out", outs / "tiny.csv"], watch=[P], out_dir=outs))
    add(Case("analyze: --states-like good run (reference)", ["analyze", P, perf, "--out", states], expect=0))
    add(Case("render: --states good (reference)", ["render", P, "--states", states, "--character", "face",
                                                   "--out", outs / "good.gif"], expect=0))
    add(Case("track: good (reference)", ["track", P, perf, "--out", outs / "good_track.csv"], expect=0))
    add(Case("propose: good (reference)", ["propose", P, "--out", outs / "good_labels.json"], expect=0))
    return out_cases


def run_case(case: Case) -> dict:
    if case.setup:
        case.setup()
    try:
        before = [tree_hash(p) for p in case.watch]
        files_before = listing(case.out_dir) if case.out_dir else set()
        started = time.monotonic()
        try:
            out = coart(*case.args)
        except subprocess.TimeoutExpired:
            out = subprocess.CompletedProcess(case.args, -9, "", "hung: killed after 120 s\n")
        seconds = time.monotonic() - started
        changed = [str(p.name) for p, h in zip(case.watch, before) if tree_hash(p) != h]
        leftovers = sorted(listing(case.out_dir) - files_before) if case.out_dir and out.returncode else []
    finally:
        if case.teardown:
            case.teardown()
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    problems = []
    if out.returncode != case.expect:
        problems.append(f"exit {out.returncode}")
    if "Traceback" in out.stderr:
        problems.append("traceback")
    if case.expect == 2 and len(lines) != 1:
        problems.append(f"{len(lines)} stderr lines")
    if changed:
        problems.append("project changed")
    if leftovers:
        problems.append(f"left {leftovers}")
    return {"case": case.name, "exit": out.returncode, "lines": len(lines),
            "traceback": "Traceback" in out.stderr, "changed": bool(changed), "leftovers": leftovers,
            "ok": not problems, "problems": problems, "message": (lines[-1] if lines else "")[:160],
            "seconds": round(seconds, 1)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", action="store_true", help="keep the work folder")
    parser.add_argument("--only", help="run only cases whose name contains this")
    parser.add_argument("--json", help="also write the results to this JSON file")
    opts = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="coart-redteam-"))
    try:
        info = build(work)
        results = []
        for case in cases(work, info):
            if opts.only and opts.only not in case.name:
                continue
            r = run_case(case)
            results.append(r)
            mark = "ok  " if r["ok"] else "FAIL"
            print(f"{mark} {r['case']:<55} exit={r['exit']} lines={r['lines']}"
                  f"{' ' + ', '.join(r['problems']) if r['problems'] else ''} | {r['message']}", flush=True)
        bad = [r for r in results if not r["ok"]]
        print(f"\n{len(results) - len(bad)} of {len(results)} cases keep the contract")
        if opts.json:
            Path(opts.json).write_text(json.dumps(results, indent=1))
        return 1 if bad else 0
    finally:
        for f in work.rglob("*"):
            if f.is_file() and not os.access(f, os.R_OK):
                os.chmod(f, 0o600)
        if opts.keep:
            print(f"work folder: {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
