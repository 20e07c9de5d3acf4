"""Handlers of the `coart` subcommands: thin layers over the engine's scripting API (Qt-free)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from model.errors import CoartError
from model.names import check_name


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def cmd_new(args, progress_for) -> int:
    from model.labels import Labels
    from model.project import Project
    from model.regions import Template

    target = Path(args.project)
    # Project.create builds beside the target and renames at the end (all-or-nothing)
    if target.exists() and not args.force:
        raise CoartError(f"{target}: already exists (use --force to replace it)")
    _check_new_project_place(target)
    labels = Labels.load(args.labels) if args.labels else None
    regions = Template.load(args.regions) if args.regions else None
    project = Project.create(target, args.video, labels=labels, regions=regions,
                             copy_video=not args.link_video, overwrite=args.force,
                             led_seeds=args.seed_leds, registration=args.registration)
    n = len(project.template.regions)
    _say(f"created {target}: {n} CRs, "
         f"{'labels loaded' if project.labels else 'no labels yet (add them before training)'}"
         + (", LEDs seeded by hand" if args.seed_leds else ""))
    return 0


def _check_new_project_place(target: Path) -> None:
    """A new project goes into an existing folder that is not itself inside a project, as
    every other output does (model.outputs): no folders made on the way, no nesting."""
    from model.outputs import project_folder_of
    parent = target.absolute().parent
    if not parent.is_dir():
        raise CoartError(f"{target}: the folder {parent} does not exist" if not parent.exists()
                         else f"{target}: {parent} is not a folder")
    inside = project_folder_of(parent)
    if inside is not None:
        raise CoartError(f"{target}: is inside the project {inside}; create projects outside "
                         "project folders")


def cmd_train(args, progress_for) -> int:
    # OpenCV's threads only spin on the descriptors of small frames (measured, collecting
    # 9,000: CPU 7.7-9.6 → 6.2-6.6 s, wall 4.0-5.1 → 3.9-4.1 s); the fits keep BLAS's threads.
    _one_opencv_thread()
    from model.project import Project

    # A damaged file is refused (one line naming it) unless the user asks to retrain over it.
    for name in args.region or ():
        check_name("region", name)
    # The lock is held from open to save, so no other writer's work can be lost in between.
    project = Project.open(args.project, strict=not args.retrain_damaged, lock=True)
    try:
        regions = args.region
        if args.retrain_damaged and project.damaged_regions and regions:
            regions = sorted(set(regions) | set(project.damaged_regions))
        # The training service: a CR that cannot be trained is reported, the others are kept.
        outcome = project.train(method=args.method, regions=regions, validate=args.validate,
                                progress=progress_for("train"))
        project.save()   # rewrites a damaged file even when the retrained model is identical
    finally:
        project.close()
    for name, summary in sorted(project.training_summary().items()):
        report = outcome.reports.get(name)
        if report is not None:
            summary += (f"; cross-validated accuracy {_figure(report['accuracy'])}, "
                        f"intensity error {_figure(report['intensity_mae'])}")
        _say(f"{name}: {outcome.failures[name] if name in outcome.failures else summary}")
    if outcome.failures:
        raise CoartError(f"{len(outcome.failures)} CR(s) not trained: "
                         + "; ".join(outcome.failure_lines()))
    return 0


def _figure(value) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def _one_compute_thread() -> None:
    """One BLAS and one OpenCV thread for a headless analysis: its matrices are small, so more
    threads only spin (the FFmpeg decoder keeps its own). BLAS reads the variables when numpy
    is first imported, which has not happened yet here; a value the user set is kept."""
    import os
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    _one_opencv_thread()


def _one_opencv_thread() -> None:
    import cv2
    cv2.setNumThreads(1)


def cmd_analyze(args, progress_for) -> int:
    _one_compute_thread()
    from model.analysis import write_states_csv
    from model.frames import open_source
    from model.outputs import check_output_target
    from model.project import Project
    from model.registration import is_session_video
    from model.vmc import parse_osc_target

    if args.realtime and not args.osc:
        raise CoartError("--realtime paces the OSC output: give --osc HOST:PORT too")
    osc = parse_osc_target(args.osc) if args.osc else None
    project = Project.open(args.project)
    # Refused before any work: an input, the session video, a file inside a project, a symlink...
    out = check_output_target(args.out, inputs=[args.video], project=project)
    # The technician's seeds are frames of the session video: only there do they apply.
    analyzer = project.analyzer(session=is_session_video(project, args.video))
    source = open_source(args.video, working_size=tuple(project.template.frame_size))
    fps = source.fps or 30.0
    counts = {"lost": 0, "interpolated": 0}
    sender = None

    def counted(results):
        for result in results:
            if result.led_status in counts:
                counts[result.led_status] += 1
            yield result

    try:
        if osc is not None:
            sender = _vmc_sender(osc, project, args.osc_map)
            results = _analyze_sending(analyzer, source, sender, fps if args.realtime else None,
                                       progress_for("analyze"), _puppet(args, project, fps))
        else:   # streamed: short gaps interpolated offline, rows written as they come
            results = analyzer.iter_source(source, progress=progress_for("analyze"))
            chain = _puppet(args, project, fps)
            if chain is not None:
                results = chain.process_all(results)
        if args.format == "csv":
            frames = write_states_csv(out, counted(results), project.template)   # atomic
        else:
            from model.openface import write_openface
            frames = write_openface(out, counted(results), fps,
                                    "openface" if args.format == "openface" else "json")
    finally:
        source.close()
        if sender is not None:
            sender.close()
    _say(f"wrote {args.out}: {frames} frames"
         + (f", {counts['lost']} with LEDs lost (flagged)" if counts["lost"] else "")
         + (f", {counts['interpolated']} interpolated across short gaps"
            if counts["interpolated"] else "")
         + (f"; sent {sender.frames_sent} VMC frames to {args.osc}" if sender is not None else ""))
    return 0


def _vmc_sender(target: tuple[str, int], project, mapping_file):
    from model.vmc import VmcSender, load_mapping

    return VmcSender(*target, load_mapping(project, mapping_file))


def _puppet(args, project, fps):
    """--smooth: the project's puppet chain (model.puppet), else None."""
    if not getattr(args, "smooth", False):
        return None
    from model.puppet import PuppetChain
    return PuppetChain.from_project(project, fps)


def _analyze_sending(analyzer, source, sender, realtime_fps, progress, chain=None):
    """Analyse frame by frame, sending each as it is analysed (paced when realtime_fps); yields
    the results."""
    from model.vmc import FramePacer

    pacer = FramePacer(realtime_fps) if realtime_fps else None
    total = len(source)
    for i, img in enumerate(source):
        result = analyzer.analyze_frame(img, i)
        if chain is not None:
            result = chain.process(result)
        if pacer is not None:
            pacer.wait(i)
        sender.send_frame(result.state)
        yield result
        if i % 25 == 0:
            progress(i / max(total, 1), f"frame {i}/{total}")
    progress(1.0, "analysed")


def cmd_track(args, progress_for) -> int:
    import numpy as np

    from model.frames import open_source
    from model.outputs import atomic_file, check_output_target
    from model.project import Project
    from model.registration import is_session_video, track_video

    project = Project.open(args.project)
    # Refused before any work: an input, the session video, a file inside a project, a symlink...
    out = check_output_target(args.out, inputs=[args.video], project=project)
    source = open_source(args.video, working_size=tuple(project.template.frame_size))
    try:
        track = track_video(project, source, seeds=is_session_video(project, args.video),
                            max_gap=None, progress=progress_for("track"))
    finally:
        source.close()
    lines = ["frame,status,confidence," + ",".join(f"x{k},y{k}" for k in range(4))]
    for i in range(len(track)):
        pts = track.points[i].ravel()
        coords = ",".join("" if not np.isfinite(v) else f"{v:.3f}" for v in pts)
        lines.append(f"{i},{track.statuses[i]},{track.confidence[i]:.2f},{coords}")
    with atomic_file(out) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    counts = {s: track.statuses.count(s) for s in dict.fromkeys(track.statuses)}
    _say(f"wrote {args.out}: {len(track)} frames, "
         + ", ".join(f"{n} {s}" for s, n in counts.items()))
    return 0


def cmd_populate(args, progress_for) -> int:
    from model.populate import populate_character
    from model.project import Project

    check_name("character", args.character)
    # Like train: a command that saves into the project refuses one with a damaged file (one
    # line naming it) rather than saving over the damage; train --retrain-damaged repairs it.
    project = Project.open(args.project, strict=True, lock=True)
    try:
        character = populate_character(project, args.character, force=args.force,
                                       progress=progress_for("populate"))
        project.save()
    finally:
        project.close()
    filled = sum(character.fill_count(r.name)[0] for r in project.template.regions)
    total = sum(character.fill_count(r.name)[1] for r in project.template.regions)
    _say(f"character {character.name!r}: {filled} of {total} states filled from the calibration video")
    for problem in character.problems:
        _say(f"  {problem}")
    return 0


def cmd_render(args, progress_for) -> int:
    from model.background import parse_background, parse_size
    from model.project import Project
    from model.render import render_take

    take = getattr(args, "take", None)
    if not args.video and not args.states and not take:
        raise CoartError("render needs a VIDEO to analyse, --states STATES.csv or --take TAKE")
    if take and args.states:
        raise CoartError("render: give --states or --take, not both")
    if not Path(args.character).is_dir():
        check_name("character", args.character)
    size, background = parse_size(args.size), parse_background(args.background, default=None)
    project = Project.open(args.project)
    states, fps, swaps = args.states, args.fps, None
    if take:
        states, take_fps, swaps = _take_to_render(project, take)
        fps = fps or take_fps
    # render_take checks --out (model.outputs) before any work and writes it atomically.
    result = render_take(project, args.character, args.out, video=args.video, states=states,
                         side_by_side=args.side_by_side, fps=fps, size=size,
                         background=background, force=args.force, smooth=args.smooth,
                         swaps=swaps, progress=progress_for("render"))
    _say(f"wrote {result.out}: {result.frames} frames ({result.kind}, "
         f"{result.size[0]}x{result.size[1]}, {result.fps:g} fps)")
    return 0


def _take_to_render(project, name_or_id: str):
    """(states, fps, swaps per frame) of the project's take named `name_or_id` (or of that
    id): the states as recorded, the swap sets found again from its trigger keys."""
    from model.puppet import take_swaps
    from model.takes import list_takes, load_take
    infos = list_takes(project)
    info = next((i for i in infos if name_or_id in (i.id, i.name)), None)
    if info is None:
        known = ", ".join(i.name for i in infos) or "none"
        raise CoartError(f"{project.path}: no take {name_or_id!r} (takes: {known})")
    take = load_take(project, info.id)
    return take.states, take.fps, take_swaps(take, project.settings.get("puppet", {}))


def cmd_propose(args, progress_for) -> int:
    from model.outputs import atomic_file, check_output_target
    from model.project import Project
    from model.segmentation import propose_labels

    saving = args.out is None   # into the project: hold its lock from open to save
    project = Project.open(args.project, strict=saving, lock=saving)   # strict: as populate
    try:
        if saving and project.labels is not None and not args.replace:
            raise CoartError(f"{args.project}: already has labels; write the proposal elsewhere "
                             "with --out labels.json, or --replace them")
        labels = propose_labels(project, progress=progress_for("propose"))
        if saving:
            project.set_labels(labels)
            project.save()
            where = f"{args.project} (labels)"
        else:
            out = check_output_target(args.out, project=project)
            with atomic_file(out) as tmp:
                labels.save(tmp)
            where = str(out)
    finally:
        project.close()
    takes = sum(s.phase == "positive" for s in labels.segments)
    _say(f"wrote {where}: {len(labels.segments)} segments in {takes} takes, neutral frame "
         f"{labels.neutral_frame}; check them on the Labels page")
    return 0


def cmd_bench(args, progress_for) -> int:
    from model.bench import format_report, run_bench

    report = run_bench(n_frames=args.frames, progress=progress_for("bench"))
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(format_report(report))
    return 0
