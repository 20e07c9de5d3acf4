"""Handlers of the `coart` subcommands: thin layers over the engine's scripting API (Qt-free)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from model.errors import CoartError


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def cmd_new(args, progress_for) -> int:
    from model.labels import Labels
    from model.project import Project
    from model.regions import Template

    target = Path(args.project)
    if target.exists() and not args.force:
        raise CoartError(f"{target}: already exists (use --force to replace it)")
    labels = Labels.load(args.labels) if args.labels else None
    regions = Template.load(args.regions) if args.regions else None
    project = Project.create(target, args.video, labels=labels, regions=regions,
                             copy_video=not args.link_video, overwrite=args.force)
    n = len(project.template.regions)
    _say(f"created {target}: {n} CRs, "
         f"{'labels loaded' if project.labels else 'no labels yet (add them before training)'}")
    return 0


def cmd_train(args, progress_for) -> int:
    from model.project import Project

    # A damaged file is refused (one line naming it) unless the user asks to retrain over it.
    project = Project.open(args.project, strict=not args.retrain_damaged)
    regions = args.region
    if args.retrain_damaged and project.damaged_regions and regions:
        regions = sorted(set(regions) | set(project.damaged_regions))
    # The training service: a CR that cannot be trained is reported, the others are kept.
    outcome = project.train(method=args.method, regions=regions, validate=args.validate,
                            progress=progress_for("train"))
    project.save()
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


def cmd_analyze(args, progress_for) -> int:
    from model.analysis import write_states_csv
    from model.frames import open_source
    from model.project import Project

    project = Project.open(args.project)
    analyzer = project.analyzer()
    source = open_source(args.video, working_size=tuple(project.template.frame_size))
    try:
        results = analyzer.analyze_source(source, progress=progress_for("analyze"))
    finally:
        source.close()
    write_states_csv(args.out, results, project.template)
    lost = sum(r.led_status == "lost" for r in results)
    _say(f"wrote {args.out}: {len(results)} frames"
         + (f", {lost} with LEDs lost (flagged)" if lost else ""))
    return 0


def cmd_populate(args, progress_for) -> int:
    from model.populate import populate_character
    from model.project import Project

    project = Project.open(args.project)
    character = populate_character(project, args.character, progress=progress_for("populate"))
    project.save()
    filled = sum(character.fill_count(r.name)[0] for r in project.template.regions)
    total = sum(character.fill_count(r.name)[1] for r in project.template.regions)
    _say(f"character {character.name!r}: {filled} of {total} states filled from the calibration video")
    for problem in character.problems:
        _say(f"  {problem}")
    return 0


def cmd_render(args, progress_for) -> int:
    from model.project import Project
    from model.render import render_take

    if not args.video and not args.states:
        raise CoartError("render needs a VIDEO to analyse or --states STATES.csv")
    project = Project.open(args.project)
    result = render_take(project, args.character, args.out, video=args.video, states=args.states,
                         side_by_side=args.side_by_side, fps=args.fps,
                         progress=progress_for("render"))
    _say(f"wrote {result.out}: {result.frames} frames ({result.kind}, "
         f"{result.size[0]}x{result.size[1]}, {result.fps:g} fps)")
    return 0


def cmd_propose(args, progress_for) -> int:
    from model.project import Project
    from model.segmentation import propose_labels

    project = Project.open(args.project)
    if args.out is None and project.labels is not None and not args.replace:
        raise CoartError(f"{args.project}: already has labels; write the proposal elsewhere "
                         "with --out labels.json, or --replace them")
    labels = propose_labels(project, progress=progress_for("propose"))
    takes = sum(s.phase == "positive" for s in labels.segments)
    if args.out is not None:
        out = Path(args.out)
        _refuse_project_file(out, project)
        labels.save(out)
        where = str(out)
    else:
        project.set_labels(labels)
        project.save()
        where = f"{args.project} (labels)"
    _say(f"wrote {where}: {len(labels.segments)} segments in {takes} takes, neutral frame "
         f"{labels.neutral_frame}; check them on the Labels page")
    return 0


def _refuse_project_file(out: Path, project) -> None:
    if project.path is not None and out.resolve().is_relative_to(Path(project.path).resolve()):
        raise CoartError(f"{out}: inside the project folder; write the labels elsewhere")


def cmd_bench(args, progress_for) -> int:
    from model.bench import format_report, run_bench

    report = run_bench(n_frames=args.frames, progress=progress_for("bench"))
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(format_report(report))
    return 0
